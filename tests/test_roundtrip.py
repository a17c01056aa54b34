"""Printing a tree and parsing it again gives the same tree, parameters bit for bit."""

from hypothesis import HealthCheck, given, settings
from strategies import TASKS, trees

from btc.compiler import load_text, program_text, tree_text
from btc.runtime.tree import structure


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees())
def test_print_parse_round_trip(case):
    task_name, tree = case
    text = tree_text(tree)
    again = load_text(TASKS[task_name] + text, "roundtrip.bt").trees[0]
    assert structure(again.root) == structure(tree.root)
    assert tree_text(again) == text


def test_program_text_is_self_contained(tmp_path):
    from btc.compiler import load

    src = TASKS["pendulum"] + "action half(s: vec) { return s[2] / 2 }\ntree t { half(s) }\n"
    program = load_text(src, "p.bt")
    out = tmp_path / "p.bt"
    out.write_text(program_text(program.task_text, program.user_node_texts(), program.trees[0]), encoding="utf-8")
    again = load(str(out))
    assert structure(again.trees[0].root) == structure(program.trees[0].root)
