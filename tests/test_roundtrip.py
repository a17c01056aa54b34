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


def test_a_leaf_with_thousands_of_parameters_prints_in_lines_the_parser_takes():
    """Found synthesizing Humanoid-v5 with `linear(x)`: its 17 × 348 matrix printed on one
    line of 128,086 characters, which the parser (10,000 at most) refused, so `btc eval`
    and `btc export` could not read the file `btc synth` wrote.  A call over LONG
    characters prints one parameter a line, its numbers wrapped at WIDTH."""
    import numpy as np

    from btc.compiler._print import LONG, WIDTH
    from btc.runtime.tree import Fallback, Leaf, Tree

    task = 'task h {\n    env     = gym("Humanoid-v5")\n    input x = obs\n}\n'
    zeros = ",\n".join(["[" + ",\n".join(["0"] * 348) + "]"] * 17)  # written by hand in lines the parser takes
    program = load_text(task + f"tree h {{ linear(x, W = [{zeros}], b = [{', '.join(['0'] * 17)}]) }}\n", "h.bt")
    leaf = program.trees[0].root
    rng = np.random.default_rng(0)
    params = {"W": rng.standard_normal((17, 348)), "b": rng.standard_normal(17)}
    small = Leaf(leaf.node, leaf.args, {"W": np.zeros((17, 348)), "b": np.ones(17)})
    tree = Tree("h", Fallback([Leaf(leaf.node, leaf.args, params), small]))
    text = tree_text(tree)
    assert max(len(line) for line in text.splitlines()) <= WIDTH
    again = load_text(task + text, "h.bt").trees[0]
    for before, after in zip(tree.root.children, again.root.children):
        assert all(np.array_equal(before.params[k], after.params[k]) for k in before.params)
    assert tree_text(again) == text
    short = tree_text(Tree("h", Leaf(leaf.node, leaf.args, {"W": np.zeros((1, 2)), "b": np.ones(1)})))
    assert len(short.splitlines()) == 3 and len(short) < LONG  # a short call keeps its one line
