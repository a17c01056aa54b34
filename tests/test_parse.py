"""The front end on well-formed input: parsing, spans, line endings, imports, checks."""

import numpy as np
from conftest import EXAMPLES

from btc.compiler import ast, load, load_text
from btc.compiler._parse import parse_text
from btc.runtime.tick import TreePolicy

TASK = """task t {
    env     = gym("CartPole-v1")
    input x = obs as [cart_pos, cart_vel, pole_angle, pole_vel]
    actions = [left, right]
}
"""


def test_every_example_checks():
    for path in sorted(EXAMPLES.glob("*.bt")):
        program = load(str(path))
        assert program.task is not None
        assert program.grammar is not None or program.trees


def test_spans_point_at_the_source():
    module = parse_text("f.bt", TASK)
    (task,) = module.items
    assert isinstance(task, ast.TaskBlock)
    assert (task.span.line, task.span.col) == (1, 1)
    decl = task.inputs[0]
    assert (decl.name.span.line, decl.name.span.col) == (3, 11)


def test_crlf_line_endings_and_utf8_comments_and_bom():
    text = "\ufeff# Überschrift: 倒立振子 ✓\r\n" + TASK.replace("\n", "\r\n") + "tree t { constant(a = [0, 1]) } # fin ✓\r\n"
    program = load_text(text, "crlf.bt")
    assert program.task.inputs[0].components == ("cart_pos", "cart_vel", "pole_angle", "pole_vel")
    assert len(program.trees) == 1


def test_crlf_error_positions_are_the_same_as_lf():
    from btc.compiler import CompileError

    bad = TASK + "tree t { constant(b = 1) }\n"
    reports = []
    for text in (bad, bad.replace("\n", "\r\n")):
        try:
            load_text(text, "e.bt")
        except CompileError as e:
            reports.append(e.report())
    assert len(reports) == 2 and reports[0] == reports[1]


def test_bare_cr_line_endings_read_as_lf(tmp_path):
    from click.testing import CliRunner

    from btc.compiler import CompileError
    from btc.compiler.cli import main

    good = "# old Mac line endings\n" + TASK + "tree t { constant(a = [0, 1]) }\n"
    program = load_text(good.replace("\n", "\r"), "cr.bt")
    assert program.task.inputs[0].components == ("cart_pos", "cart_vel", "pole_angle", "pole_vel")
    assert len(program.trees) == 1
    outputs = []
    for ending in ("\n", "\r\n", "\r"):
        path = tmp_path / "t.bt"
        path.write_bytes(good.replace("\n", ending).encode())
        result = CliRunner().invoke(main, ["check", str(path)])
        assert result.exit_code == 0, result.output
        outputs.append(result.output)
    assert outputs[0] == outputs[1] == outputs[2] and "cart_pos" in outputs[0]
    # errors from the lexer, the parser and the checker, each on line 3 or later
    for bad in (
        TASK.replace("obs as", "obs $ as"),  # unexpected character
        TASK.replace("actions = [left, right]", "actions = [left right]"),  # unexpected token
        TASK + "tree t { constant(b = 1) }\n",  # a checker's error
        TASK + "tree t { constant(a = [0, 1]\n",  # a bracket never closed
    ):
        reports = []
        for ending in ("\n", "\r\n", "\r"):
            try:
                load_text(bad.replace("\n", ending), "e.bt")
            except CompileError as e:
                reports.append(e.report())
        assert len(reports) == 3 and reports[0] == reports[1] == reports[2], reports
        assert int(reports[0].split(":")[1]) >= 3


def test_source_positions_count_every_line_break():
    from btc.compiler._source import Source

    for ending in ("\n", "\r\n", "\r"):
        source = Source("f.bt", ending.join(["ab", "cd", "ef"]))
        offset = source.text.index("f")
        assert source.position(offset) == (3, 2) and source.line(3) == "ef" and source.line(2) == "cd"


def test_numbers_with_underscores_and_exponents():
    program = load_text(TASK + "synth { search = 100_000\n lr = 3e-4 }\n")
    assert program.synth.search == 100000
    assert program.synth.lr == 3e-4


def test_synth_settings_are_constant_expressions():
    """Found by a probe: ``search = STEPS`` after ``const STEPS = 1000`` said "unknown
    name 'STEPS'"; a setting's value is a constant expression, as a `const`'s."""
    text = "const STEPS = 1000\nconst T = 0.2\n" + TASK + "synth { search = STEPS\n finetune = 2 * STEPS\n lr = exp(-3)\n"
    program = load_text(text + " extract = fallback(threshold = T / 2) }\n")
    assert (program.synth.search, program.synth.finetune, program.synth.lr) == (1000, 2000, np.exp(-3))
    assert program.synth.extract.threshold == 0.1


def test_env_arguments_and_the_success_threshold_read_the_programs_constants():
    """Found by a probe: ``gym("CartPole-v1", max_episode_steps = 2 * N)`` said "unknown
    name 'N'"; whole-number expressions stay ints (gymnasium tests for int), others are floats."""
    text = """const N = 100
    const G = 9.81 / 2
    task t {
        env     = gym("Pendulum-v1", max_episode_steps = 2 * N, g = G)
        input s = obs
        success = episode_return >= -N
    }"""
    task = load_text(text).task
    assert task.env_kwargs == {"max_episode_steps": 200, "g": 4.905} and isinstance(task.env_kwargs["max_episode_steps"], int)
    assert task.success.threshold == -100


def test_input_expressions():
    text = """task p {
        env     = gym("Pendulum-v1")
        input s = obs
        input angle = atan2(obs[1], obs[0])
        input both = [angle, obs[2] * 2]
        input head = obs[0:2]
    }"""
    task = load_text(text).task
    values = task.input_values(np.array([0.0, 1.0, 3.0]))
    assert values["angle"] == np.pi / 2
    assert values["both"].tolist() == [np.pi / 2, 6.0]
    assert values["head"].tolist() == [0.0, 1.0]


def test_user_node_works_exactly_like_the_stdlib_one():
    mine = """
    condition my_affine(x: vec) {
        param w: vec[len(x)] ~ normal(0, 0.1)
        param b: real = 0
        return dot(w, x) + b
    }
    """
    tree = "tree t {{ fallback {{ seq {{ {}(x, w = [0.3, -1, 4, 0.5], b = 0.01) constant(a = [0, 1]) }} constant(a = [1, 0]) }} }}"
    std = load_text(TASK + tree.format("affine"))
    own = load_text(TASK + mine + tree.format("my_affine"))
    p, q = (TreePolicy(prog.task, prog.trees[0].root) for prog in (std, own))
    rng = np.random.default_rng(1)
    for obs in rng.normal(size=(500, 4)):
        assert p.act(obs) == q.act(obs)


def test_import_brings_node_definitions(tmp_path):
    (tmp_path / "mynodes.bt").write_text(
        "action bang(x: vec) {\n  param k: real = 1\n  return [k * x[0], -k * x[0]]\n}\n", encoding="utf-8"
    )
    (tmp_path / "task.bt").write_text('import "mynodes.bt"\n' + TASK + "tree t { bang(x, k = 2) }\n", encoding="utf-8")
    program = load(str(tmp_path / "task.bt"))
    p = TreePolicy(program.task, program.trees[0].root)
    assert p.act(np.array([1.0, 0, 0, 0])) == 0
    assert p.act(np.array([-1.0, 0, 0, 0])) == 1
    assert [t.strip().split("(")[0] for t in program.user_node_texts()] == ["action bang"]


def test_real_body_is_a_one_component_action():
    text = 'task p { env = gym("Pendulum-v1")\n input s = obs }\naction half(s: vec) { return s[2] / 2 }\ntree t { half(s) }'
    program = load_text(text)
    p = TreePolicy(program.task, program.trees[0].root)
    assert p.value(np.array([0, 0, 3.0])).tolist() == [1.5]


def test_grammar_alternatives_between_node_kinds():
    program = load(str(EXAMPLES / "pendulum.bt"))
    names = [p.node.name for p in program.grammar.rules["Act"]]
    assert names == ["constant", "pid"]


def test_parameter_values_are_constant_expressions():
    """Found by a probe: ``constant(a = [exp(1), 0])`` in a tree said "unknown function
    'exp'; did you mean 'exp'?"; a parameter's value (in a tree, a grammar or its `=`
    initialiser) is a constant expression, as a `const`'s."""
    text = (
        TASK
        + "const g = 2\nfunction sq(v) { return v * v }\n"
        + "action k() { param a: act = [exp(0), g]  param b: real ~ normal(0, 1 / sqrt(4))  return a + b }\n"
        + "grammar { BT := constant(a = [sq(g), 0]) | k() }\n"
        + "tree t { constant(a = [exp(1), sq(g) - g]) }\n"
    )
    program = load_text(text)
    assert program.trees[0].root.params["a"].tolist() == [np.exp(1), 2.0]
    first, second = program.grammar.rules["BT"]
    assert first.init["a"].tolist() == [4.0, 0.0]
    second = second.node
    assert second.param("a").init.value.tolist() == [1.0, 2.0] and second.param("b").init.std == 0.5
