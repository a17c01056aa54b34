"""The C export: C99 that compiles warning-free under -Werror -pedantic (and clean under
ASan/UBSan) and gives the tick interpreter's actions.  Every exported tree of this module
is compiled into one driver program, once per session."""

import math
import re

import export_support as es
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import EXAMPLES, GOLDEN, golden
from hypothesis import given
from hypothesis import strategies as st

from btc.compiler import CompileError
from btc.compiler._format import c_double
from btc.compiler.backends import export
from btc.compiler.cli import main

pytestmark = es.needs_gcc

N_RANDOM = 30
RANDOM = es.sample_trees(N_RANDOM, seed=0)


def _exports(n_random=N_RANDOM):
    out = {}
    for name, (prog, tree) in es.hand_trees().items():
        out[name] = (prog.task, export(prog, tree, "c", name))
    for k, (task_name, tree) in enumerate(RANDOM[:n_random]):
        prog = es.program(task_name)
        out[f"r{k}"] = (prog.task, export(prog, tree, "c", f"r{k}"))
    return out


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    return es.CDriver(tmp_path_factory.mktemp("c"), _exports())


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory):
    return es.CDriver(tmp_path_factory.mktemp("c_san"), _exports(n_random=6), sanitize=True)


@pytest.mark.parametrize("name", sorted(es.hand_trees()))
def test_hand_trees_match_the_interpreter_on_10k_states_and_episodes(driver, name):
    prog, tree = es.hand_trees()[name]
    es.assert_acts_as_the_interpreter(prog.task, tree, lambda states, every: driver.actions(name, states, every))


@pytest.mark.parametrize("k", range(N_RANDOM))
def test_random_trees_match_the_interpreter(driver, k):
    task_name, tree = RANDOM[k]
    prog = es.program(task_name)
    states = es.random_states(prog.task, 300, seed=k)
    expected = es.reference_actions(prog.task, tree, states, reset_every=50)
    es.assert_same_actions(prog.task, expected, driver.actions(f"r{k}", states, 50))


def test_clean_under_address_and_undefined_behaviour_sanitizers(driver, sanitized):
    for name in sanitized.tasks:
        task = sanitized.tasks[name]
        states = es.random_states(task, 200, seed=3)
        np.testing.assert_array_equal(sanitized.actions(name, states, 30), driver.actions(name, states, 30))


def test_api_of_the_header():
    prog, tree = es.hand_trees()["pendulum_pid"]
    files = export(prog, tree, "c", "swing")
    assert set(files) == {"swing.h", "swing.c"}
    header = files["swing.h"]
    for decl in (
        "#define swing_OBS_DIM 3",
        "#define swing_ACT_DIM 1",
        "typedef struct swing_state {",
        "void swing_reset(swing_state *s);",
        "void swing_act(swing_state *s, const float *obs, float *action);",
    ):
        assert decl in header
    prog, tree = es.hand_trees()["cartpole_hand"]
    header = export(prog, tree, "c")["cartpole.h"]
    assert "#define cartpole_N_ACTIONS 2" in header and "int cartpole_act(cartpole_state *s, const float *obs);" in header
    source = export(prog, tree, "c")["cartpole.c"]
    assert "malloc" not in source
    # no globals but constants
    file_scope = [line for line in source.splitlines() if re.match(r"(static )?(const )?(double|float|int) \w+\s*(\[|=|;)", line)]
    assert file_scope and all(line.startswith("static const double ") for line in file_scope)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_c_literals_round_trip(x):
    text = c_double(x)
    assert re.fullmatch(r"-?(\d+\.\d+|\d+(\.\d+)?e[+-]\d+)", text), text
    assert math.copysign(1, float(text)) == math.copysign(1, x) and float(text) == x


def test_parameters_are_printed_exactly(tmp_path):
    text = es.HAND["acrobot_linear"].replace("b = [0, 0.1, 0]", "b = [0.1, 0.3333333333333333, 5e-324]")
    prog, tree = es.load_tree(text, "exact.bt")
    source = export(prog, tree, "c", "exact")["exact.c"]
    assert "static const double p1_b[3] = {0.1, 0.3333333333333333, 5e-324};" in source


@pytest.mark.parametrize(
    "bad, why",
    [("int", "is a C keyword"), ("my-tree", "is not an identifier"), ("__x", "is reserved"), ("_x", "is reserved"), ("_", "is reserved")],
)
def test_names_that_cannot_prefix_c_identifiers_are_refused(bad, why):
    prog, tree = es.hand_trees()["cartpole_hand"]
    with pytest.raises(CompileError, match=f"'{re.escape(bad)}' cannot name the generated C code: it {why}"):
        export(prog, tree, "c", bad)


# Names that the C library declares (functions, variables, types) or defines as macros,
# and `linux`, a macro in GNU mode: the export's identifiers are NAME_act, NAME_state,
# NAME_OBS_DIM, …, so none of them clashes.
LIBC_NAMES = {
    "exp": "pendulum_pid",
    "sin": "acrobot_linear",
    "printf": "cartpole_hand",
    "time": "pendulum_every",
    "index": "mountaincar_pump",
    "abs": "cartpole_every",
    "errno": "condition_only",
    "stdin": "cartpole_hand",
    "EOF": "pendulum_pid",
    "NULL": "acrobot_linear",
    "linux": "cartpole_hand",
    "size_t": "mountaincar_pump",
}


@pytest.mark.parametrize("std", ["-std=c99", "-std=gnu11"])
def test_a_tree_named_like_a_c_library_name_compiles_and_acts_the_same(tmp_path, std):
    exports = {}
    for name, tree_name in LIBC_NAMES.items():
        prog, tree = es.hand_trees()[tree_name]
        exports[name] = (prog.task, export(prog, tree, "c", name))
    driver = es.CDriver(tmp_path, exports, flags=[std])
    for name, tree_name in LIBC_NAMES.items():
        prog, tree = es.hand_trees()[tree_name]
        states = es.random_states(prog.task, 200, seed=1)
        expected = es.reference_actions(prog.task, tree, states, reset_every=50)
        es.assert_same_actions(prog.task, expected, driver.actions(name, states, 50))


def test_golden_cartpole():
    prog, tree = es.hand_trees()["cartpole_hand"]
    for fname, text in export(prog, tree, "c").items():
        golden(GOLDEN / "export" / fname, text)


def test_golden_pendulum_pid_with_history():
    prog, tree = es.hand_trees()["pendulum_pid"]
    for fname, text in export(prog, tree, "c").items():
        golden(GOLDEN / "export" / fname, text)


@pytest.fixture(scope="module")
def skill_drivers(tmp_path_factory):
    """The trained and the handmade skill trees: (name -> (program, tree), name -> export,
    a driver, the same built with ASan and UBSan)."""
    trees = {"skilled": es.trained_skill_tree(tmp_path_factory.mktemp("skills")), "skills": es.handmade_skill_tree()}
    exports = {name: (prog.task, export(prog, tree, "c", name)) for name, (prog, tree) in trees.items()}
    directory = tmp_path_factory.mktemp("c_skills")
    return trees, exports, es.CDriver(directory, exports), es.CDriver(directory, exports, sanitize=True)


@pytest.mark.parametrize("name", ["skilled", "skills"])
def test_trees_that_mix_skills_match_the_interpreter_and_run_clean_under_sanitizers(skill_drivers, name):
    trees, _, driver, sanitized = skill_drivers
    prog, tree = trees[name]
    es.assert_acts_as_the_interpreter(prog.task, tree, lambda states, every: driver.actions(name, states, every), rtol=es.SKILL_RTOL)
    states = es.random_states(prog.task, 500, seed=3)
    np.testing.assert_array_equal(sanitized.actions(name, states, 50), driver.actions(name, states, 50))


def test_a_skill_is_written_once_as_constant_arrays_and_a_function(skill_drivers):
    _, exports, _, _ = skill_drivers
    source = exports["skilled"][1]["skilled.c"]
    # swing is called by the input a, the mix and half; spin by the mix and half's integral
    assert source.count("static const double SKILL_swing_W0[24] = {") == 1 and source.count("SKILL_swing_W1[64]") == 1
    assert source.count("static void btc_skill_swing(const double *x, double *out)") == 1
    assert source.count("btc_skill_swing(") == 1 + 3 and source.count("btc_skill_spin(") == 1 + 2
    assert "malloc" not in source
    file_scope = [line for line in source.splitlines() if re.match(r"(static )?(const )?(double|float|int) \w+\s*(\[|=|;)", line)]
    assert all(line.startswith("static const double ") for line in file_scope)


def test_golden_skills():
    prog, tree = es.handmade_skill_tree()
    for fname, text in export(prog, tree, "c").items():
        golden(GOLDEN / "export" / fname, text)


def test_cli_writes_header_and_source(tmp_path):
    result = CliRunner().invoke(main, ["export", str(EXAMPLES / "cartpole_hand.bt"), "-t", "c", "-o", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["cartpole.c", "cartpole.h"]
