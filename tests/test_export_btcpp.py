"""The BehaviorTree.CPP export: v4 XML that follows BT.CPP's rules, and a C++ header of
node types.  Where BehaviorTree.CPP is installed (BTCPP_PREFIX, or a usual prefix: export_support.btcpp_prefix), the
header is compiled with the library and the tree, ticked by BT.CPP, must act as btc's
tick interpreter does."""

import math
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import export_support as es
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import GOLDEN, golden

from btc.compiler import CompileError
from btc.compiler.backends import export
from btc.compiler.backends._cpp_names import CPP_GLOBAL_NAMES
from btc.compiler.backends.btcpp import BUILTIN_IDS, FACTORY_IDS, RESERVED_PORTS, port_name, type_id
from btc.compiler.cli import main

CONTROLS = {"ReactiveSequence", "ReactiveFallback"}
PREFIX_INCLUDE = es.BTCPP_PREFIX / "include" if es.BTCPP_PREFIX else None
FORBIDDEN = set(" \t\n\r<>&\"'/\\:*?|.")


def check_v4_rules(xml: str, task) -> None:
    root = ET.fromstring(xml)
    assert root.tag == "root" and root.get("BTCPP_format") == "4"
    trees = root.findall("BehaviorTree")
    assert len(trees) == 1 and trees[0].get("ID") == root.get("main_tree_to_execute")
    assert len(list(trees[0])) == 1, "a BehaviorTree has exactly one child"
    models = {m.get("ID"): m for m in root.find("TreeNodesModel")}
    for model_id, model in models.items():
        assert model.tag in ("Condition", "Action")
        assert model_id not in BUILTIN_IDS and model_id[0].isalpha() and not set(model_id) & FORBIDDEN
        for port in model.findall("input_port"):
            name = port.get("name")
            assert name[0].isalpha() and not set(name) & FORBIDDEN and name not in RESERVED_PORTS
    for node in trees[0].iter():
        if node is trees[0]:
            continue
        if node.tag in CONTROLS:
            assert len(list(node)) >= 1
            continue
        assert node.tag in models, f"{node.tag} has no model"
        assert len(list(node)) == 0
        ports = {p.get("name") for p in models[node.tag].findall("input_port")}
        assert set(node.attrib) - {"name"} == ports
        for port in ports:
            numbers = [float(x) for x in node.get(port).split(";")]
            assert all(math.isfinite(x) for x in numbers)


@pytest.mark.parametrize("name", sorted(es.hand_trees()))
def test_hand_trees_follow_the_v4_rules(name):
    prog, tree = es.hand_trees()[name]
    files = export(prog, tree, "btcpp", name)
    assert set(files) == {f"{name}.xml", f"{name}_nodes.hpp"}
    check_v4_rules(files[f"{name}.xml"], prog.task)


def test_random_trees_follow_the_v4_rules():
    for task_name, tree in es.sample_trees(20, seed=1):
        prog = es.program(task_name)
        check_v4_rules(export(prog, tree, "btcpp")[f"{tree.name}.xml"], prog.task)


def test_parameters_as_ports_read_back_exactly():
    text = es.HAND["acrobot_linear"].replace("b = [0, 0.1, 0]", "b = [0.1, 0.3333333333333333, 5e-324]")
    prog, tree = es.load_tree(text, "exact.bt")
    root = ET.fromstring(export(prog, tree, "btcpp")["acrobot_linear.xml"])
    (lin,) = [n for n in root.iter() if n.get("name") == "linear_1"]
    assert np.array([float(x) for x in lin.get("b").split(";")]).tobytes() == np.array([0.1, 1 / 3, 5e-324]).tobytes()
    assert lin.get("W") == "1;0;-2;0.5;0;0;0;0;-1;0.25;2;-0.5"


def test_names_are_made_valid_for_btcpp():
    assert port_name("_k", set()) == "p_k" and port_name("name", set()) == "p_name" and port_name("ID", set()) == "p_ID"
    assert port_name("w", {"w"}) == "w_"
    assert type_id("const_", set()) == "Const" and type_id("sequence", set()) == "SequenceNode"
    assert type_id("affine", {"Affine"}) == "Affine2"


def test_builtin_ids_are_those_of_btcpp_4_10s_factory():
    # BehaviorTreeFactory's constructor (src/bt_factory.cpp, 4.10.0) registers 42 node types
    assert len(FACTORY_IDS) == len(set(FACTORY_IDS)) == 42
    assert {"AsyncSequence", "AsyncFallback", "Sequence", "Fallback", "WaitValueUpdate"} <= set(FACTORY_IDS) <= BUILTIN_IDS
    assert type_id("async_sequence", set()) == "AsyncSequenceNode" and type_id("async_fallback", set()) == "AsyncFallbackNode"
    assert type_id("root", set()) == "RootNode"


ASYNC_NODE = """
action async_sequence() {
    param a: act = 0
    return a
}

tree t {
    async_sequence(a = [0, 1, 0])
}
"""


def test_a_node_named_like_a_builtin_gets_its_own_id():
    prog, tree = es.load_tree(es.HAND["acrobot_linear"].split("\ntree ")[0] + ASYNC_NODE, "async.bt")
    xml = export(prog, tree, "btcpp", "t")["t.xml"]
    check_v4_rules(xml, prog.task)
    assert [m.get("ID") for m in ET.fromstring(xml).find("TreeNodesModel")] == ["AsyncSequenceNode"]


@pytest.mark.parametrize(
    ("name", "why"),
    [
        ("Affine", "the export registers this one (for affine(x))"),
        ("Constant", "the export registers this one (for constant())"),
        ("Sequence", "BT.CPP registers this one itself"),
        ("AsyncFallback", "BT.CPP registers this one itself"),
        ("ReactiveFallback", "BT.CPP registers this one itself"),
    ],
)
def test_a_tree_named_like_a_registered_node_type_is_refused(name, why):
    prog, tree = es.hand_trees()["cartpole_hand"]
    message = f"'{name}' cannot name the BehaviorTree.CPP tree: BT.CPP refuses a tree whose ID is a registered node type, and {why}; pass --name NAME with another name"
    with pytest.raises(CompileError) as info:
        export(prog, tree, "btcpp", name)
    assert info.value.message == message
    assert export(prog, tree, "c", name)  # only BT.CPP minds


@pytest.mark.parametrize(
    ("name", "why"),
    [
        ("Root", "BehaviorTree.CPP reserves 'Root'"),
        ("root", "BehaviorTree.CPP reserves 'root'"),
        ("std", "the header's namespace would reopen namespace std, which C++ forbids"),
    ],
)
def test_a_tree_named_root_or_std_is_refused(name, why):
    prog, tree = es.hand_trees()["cartpole_hand"]
    with pytest.raises(CompileError) as info:
        export(prog, tree, "btcpp", name)
    assert info.value.message == f"'{name}' cannot name the BehaviorTree.CPP tree: {why}; pass --name NAME with another name"


GLOBAL_CLASH = (
    "the header's namespace would clash with a name that the C and C++ standard headers or BehaviorTree.CPP's "
    "declare at global scope (a function, type, variable, macro or namespace)"
)


@pytest.mark.parametrize(
    ("name", "why"),
    [
        *[(n, GLOBAL_CLASH) for n in ("sin", "exp", "abs", "printf", "time", "index", "size_t", "EOF", "NULL", "linux", "nlohmann")],
        ("BT", "the header's namespace would reopen BehaviorTree.CPP's namespace BT"),
    ],
)
def test_a_tree_named_like_a_global_of_the_headers_is_refused(name, why):
    """``namespace sin`` after <cmath> is 'redeclared as different kind of entity': refused
    with the way out, not written as a header that does not compile."""
    prog, tree = es.hand_trees()["cartpole_hand"]
    with pytest.raises(CompileError) as info:
        export(prog, tree, "btcpp", name)
    assert info.value.message == f"'{name}' cannot name the BehaviorTree.CPP tree: {why}; pass --name NAME with another name"
    assert export(prog, tree, "c", name)  # the C export's identifiers are NAME_act, NAME_state, …: no clash


def test_cli_refuses_a_tree_name_that_would_clash_in_cpp(tmp_path):
    hand = Path(__file__).resolve().parent.parent / "examples" / "cartpole_hand.bt"
    result = CliRunner().invoke(main, ["export", str(hand), "-t", "btcpp", "--name", "exp", "-o", str(tmp_path)])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.output == f"btc: error: 'exp' cannot name the BehaviorTree.CPP tree: {GLOBAL_CLASH}; pass --name NAME with another name\n"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["cartpole", "Context", "vector", "string", "assert", "policy"])
def test_names_only_std_declares_or_function_like_macros_are_fine(name):
    prog, tree = es.hand_trees()["cartpole_hand"]
    assert f"namespace {name}\n" in export(prog, tree, "btcpp", name)[f"{name}_nodes.hpp"]


@pytest.mark.parametrize(("node", "expected"), [("BT", "BTNode"), ("EOF", "EOFNode"), ("NULL", "NULLNode"), ("exp", "Exp")])
def test_a_node_type_is_never_named_like_a_macro_or_bt(node, expected):
    assert type_id(node, set()) == expected


needs_gxx = es.needs_gxx


@needs_gxx
def test_the_list_of_global_names_holds_every_clash_this_compiler_finds():
    """compiler/backends/_cpp_names.py against this g++: every name that cannot be a global
    namespace after the standard headers BT.CPP includes is refused (with BT.CPP installed,
    after its bt_factory.h too)."""
    import cpp_names

    found = cpp_names.clashes("g++", str(PREFIX_INCLUDE) if PREFIX_INCLUDE else None)
    assert {"sin", "exp", "printf", "abs", "EOF"} <= found
    missing = sorted(found - CPP_GLOBAL_NAMES)
    assert not missing, (
        f"refresh the list: python tests/cpp_names.py{' -I ' + str(PREFIX_INCLUDE) if PREFIX_INCLUDE else ''} ({missing[:20]})"
    )


@needs_gxx
def test_a_header_namespace_of_every_other_name_compiles(tmp_path):
    """The refusal is no wider than it needs: the example trees' names and a few more open
    a namespace beside the headers without complaint."""
    import cpp_names

    names = ["cartpole", "pendulum", "acrobot", "mountaincar", "Context", "vector", "assert", "policy", "tree"]
    assert not set(names) & CPP_GLOBAL_NAMES
    source = "".join(f"#include <{h}>\n" for h in cpp_names.HEADERS) + "".join(f"namespace {n} {{ int x; }}\n" for n in names)
    (tmp_path / "ok.cpp").write_text(source)
    done = subprocess.run(["g++", "-std=gnu++17", "-fsyntax-only", str(tmp_path / "ok.cpp")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]


def test_cli_refuses_a_tree_name_that_btcpp_refuses(tmp_path):
    hand = Path(__file__).resolve().parent.parent / "examples" / "cartpole_hand.bt"
    result = CliRunner().invoke(main, ["export", str(hand), "-t", "btcpp", "--name", "Affine", "-o", str(tmp_path)])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.output == (
        "btc: error: 'Affine' cannot name the BehaviorTree.CPP tree: BT.CPP refuses a tree whose ID is a registered node type, "
        "and the export registers this one (for affine(x)); pass --name NAME with another name\n"
    )
    assert list(tmp_path.iterdir()) == []
    result = CliRunner().invoke(main, ["export", str(hand), "-t", "btcpp", "--name", "cartpole_bt", "-o", str(tmp_path)])
    assert result.exit_code == 0, result.output


def test_one_node_type_per_call_signature():
    prog, tree = es.hand_trees()["pendulum_pid"]
    root = ET.fromstring(export(prog, tree, "btcpp")["pendulum_pid.xml"])
    assert [m.get("ID") for m in root.find("TreeNodesModel")] == ["Affine", "Pid", "Constant"]


def test_golden_cartpole():
    prog, tree = es.hand_trees()["cartpole_hand"]
    for fname, text in export(prog, tree, "btcpp").items():
        golden(GOLDEN / "export" / fname, text)


# ---- with the real library ---------------------------------------------------------------


PREFIX = es.BTCPP_PREFIX
needs_btcpp = es.needs_btcpp

TICKED = sorted(es.hand_trees())


def _driver(names: list, discrete: dict) -> str:
    lines = [
        "#include <behaviortree_cpp/bt_factory.h>",
        "#include <cstdio>",
        "#include <cstdlib>",
        "#include <cstring>",
        "#include <vector>",
    ]
    lines += [f'#include "{n}_nodes.hpp"' for n in names]
    body = []
    for n in names:
        body.append(f'    if (std::strcmp(argv[1], "{n}") == 0) {{')
        body.append("        BT::BehaviorTreeFactory factory;")
        body.append(f"        {n}::Context ctx;")
        body.append(f"        {n}::registerNodes(factory, ctx);")
        body.append("        auto tree = factory.createTreeFromFile(argv[2]);")
        body.append("        for (long i = 0; i < count; ++i) {")
        body.append("            if (i % every == 0) ctx.reset();")
        body.append(f"            ctx.observe(obs.data() + i * {n}::Context::OBS_DIM);")
        body.append("            tree.tickOnce();")
        if discrete[n]:
            body.append("            int a = ctx.action();")
            body.append("            std::fwrite(&a, sizeof a, 1, out);")
        else:
            body.append(f"            float a[{n}::Context::ACT_DIM];")
            body.append("            ctx.action(a);")
            body.append("            std::fwrite(a, sizeof a, 1, out);")
        body.append("        }")
        body.append("    }")
    lines += [
        "int main(int argc, char** argv) {",
        "    if (argc != 7) return 2;",
        "    long count = std::atol(argv[5]), every = std::atol(argv[6]);",
        "    std::vector<float> obs(static_cast<std::size_t>(count) * 64);",
        '    std::FILE* in = std::fopen(argv[3], "rb");',
        '    std::FILE* out = std::fopen(argv[4], "wb");',
        "    if (!in || !out) return 3;",
        "    if (std::fread(obs.data(), sizeof(float), obs.size(), in) == 0 && count > 0) return 4;",
        *body,
        "    std::fclose(in);",
        "    std::fclose(out);",
        "    return 0;",
        "}",
    ]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def btcpp_driver(tmp_path_factory):
    return _compile(tmp_path_factory.mktemp("btcpp"), {name: es.hand_trees()[name] for name in TICKED})


def _compile(d: Path, trees: dict) -> tuple:
    """The trees (name -> (program, tree)) exported into ``d`` with a driver that ticks
    them, compiled with BT.CPP: (d, the driver)."""
    discrete = {}
    for name, (prog, tree) in trees.items():
        discrete[name] = prog.task.action.discrete
        for fname, text in export(prog, tree, "btcpp", name).items():
            (d / fname).write_text(text)
    (d / "driver.cpp").write_text(_driver(list(trees), discrete))
    exe = d / "driver"
    cmd = [
        "g++",
        "-std=c++17",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-O1",
        f"-I{PREFIX / 'include'}",
        str(d / "driver.cpp"),
        f"-L{PREFIX / 'lib'}",
        "-lbehaviortree_cpp",
        f"-Wl,-rpath,{PREFIX / 'lib'}",
        "-o",
        str(exe),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-4000:]
    return d, exe


@needs_btcpp
@pytest.mark.parametrize("name", TICKED)
def test_btcpp_ticks_the_tree_as_the_interpreter_does(btcpp_driver, name):
    _assert_ticks_as_the_interpreter(*btcpp_driver, name, *es.hand_trees()[name])


def _assert_ticks_as_the_interpreter(d: Path, exe: Path, name: str, prog, tree, rtol: float = 1e-5, n: int = 2000) -> None:
    """BT.CPP ticking tree ``name`` of the driver acts as the interpreter on ``n`` random
    states and a real episode."""
    for states, every in [
        (es.random_states(prog.task, n, seed=4), 100),
        *[(e, len(e)) for e in es.episode_states(prog.task, tree, 1, max_steps=200)],
    ]:
        inp, out = d / f"{name}.in", d / f"{name}.out"
        np.ascontiguousarray(states, dtype=np.float32).tofile(inp)
        done = subprocess.run(
            [str(exe), name, str(d / f"{name}.xml"), str(inp), str(out), str(len(states)), str(every)], capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr[-4000:]
        raw = np.fromfile(out, dtype=np.int32 if prog.task.action.discrete else np.float32)
        got = raw if prog.task.action.discrete else raw.reshape(len(states), -1)
        es.assert_same_actions(prog.task, es.reference_actions(prog.task, tree, states, every), got, rtol)


@pytest.fixture(scope="module")
def skill_trees(tmp_path_factory):
    """The trained and the handmade skill trees, name -> (program, tree)."""
    return {"skilled": es.trained_skill_tree(tmp_path_factory.mktemp("skills")), "skills": es.handmade_skill_tree()}


def test_a_skill_tree_follows_the_v4_rules_and_its_header_holds_each_skill_once(skill_trees):
    prog, tree = skill_trees["skilled"]
    files = export(prog, tree, "btcpp", "skilled")
    check_v4_rules(files["skilled.xml"], prog.task)
    header = files["skilled_nodes.hpp"]
    # swing is called by the context (the input a) and two node types (mix and half), spin
    # by mix and by half's history update
    assert header.count("inline constexpr double SKILL_swing_W0[24] = {") == 1
    assert header.count("inline void btc_skill_swing(const double *x, double *out)") == 1
    assert header.count("btc_skill_swing(") == 1 + 3 and header.count("btc_skill_spin(") == 1 + 2


@pytest.fixture(scope="module")
def skill_driver(tmp_path_factory, skill_trees):
    return _compile(tmp_path_factory.mktemp("btcpp_skills"), skill_trees)


@needs_btcpp
@pytest.mark.parametrize("name", ["skilled", "skills"])
def test_btcpp_ticks_a_tree_that_mixes_skills_as_the_interpreter_does(skill_driver, skill_trees, name):
    _assert_ticks_as_the_interpreter(*skill_driver, name, *skill_trees[name], rtol=es.SKILL_RTOL, n=10_000)


def test_golden_skills():
    prog, tree = es.handmade_skill_tree()
    for fname, text in export(prog, tree, "btcpp").items():
        golden(GOLDEN / "export" / fname, text)


LOADER = r"""
#include <behaviortree_cpp/bt_factory.h>
#include <cstdio>
#include <cstring>
#include "cartpole_nodes.hpp"
#include "acrobot_linear_nodes.hpp"

// load XML: one factory, argv[2] the XML;  two: both trees, own factories;  shared: one factory for both
int main(int argc, char** argv) {
    try {
        if (std::strcmp(argv[1], "load") == 0 && argc == 3) {
            BT::BehaviorTreeFactory factory;
            cartpole::Context ctx;
            cartpole::registerNodes(factory, ctx);
            auto tree = factory.createTreeFromFile(argv[2]);
        } else if (std::strcmp(argv[1], "two") == 0 && argc == 4) {
            BT::BehaviorTreeFactory f1, f2;
            cartpole::Context c1;
            acrobot_linear::Context c2;
            cartpole::registerNodes(f1, c1);
            acrobot_linear::registerNodes(f2, c2);
            auto t1 = f1.createTreeFromFile(argv[2]);
            auto t2 = f2.createTreeFromFile(argv[3]);
        } else if (std::strcmp(argv[1], "shared") == 0) {
            BT::BehaviorTreeFactory factory;
            cartpole::Context c1;
            acrobot_linear::Context c2;
            cartpole::registerNodes(factory, c1);
            acrobot_linear::registerNodes(factory, c2);
        } else {
            return 2;
        }
    } catch (const std::exception& e) {
        std::printf("%s\n", e.what());
        return 1;
    }
    std::printf("ok\n");
    return 0;
}
"""


@needs_btcpp
def test_btcpp_refuses_what_btc_refuses_and_needs_a_factory_per_tree(tmp_path):
    # the names btc refuses are refused by BT.CPP itself when it loads the XML
    cart, tree = es.hand_trees()["cartpole_hand"]
    acro, acro_tree = es.hand_trees()["acrobot_linear"]
    files = {**export(cart, tree, "btcpp", "cartpole"), **export(acro, acro_tree, "btcpp", "acrobot_linear")}
    for fname, text in files.items():
        (tmp_path / fname).write_text(text)
    (tmp_path / "loader.cpp").write_text(LOADER)
    exe = tmp_path / "loader"
    cmd = ["g++", "-std=c++17", "-O0", f"-I{PREFIX / 'include'}", str(tmp_path / "loader.cpp"), f"-L{PREFIX / 'lib'}"]
    done = subprocess.run([*cmd, "-lbehaviortree_cpp", f"-Wl,-rpath,{PREFIX / 'lib'}", "-o", str(exe)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-4000:]

    def load(*args):
        return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)

    assert load("load", tmp_path / "cartpole.xml").stdout == "ok\n"
    xml = files["cartpole.xml"]
    for bad in ["Affine", "Constant", "Sequence", "AsyncSequence", "AsyncFallback", "Root"]:
        path = tmp_path / f"{bad}.xml"
        path.write_text(xml.replace('"cartpole"', f'"{bad}"'))
        done = load("load", path)
        assert done.returncode == 1, (bad, done.stdout)
        with pytest.raises(CompileError):
            export(cart, tree, "btcpp", bad)
    # two trees: two factories work, one factory refuses to register Affine twice
    assert load("two", tmp_path / "cartpole.xml", tmp_path / "acrobot_linear.xml").stdout == "ok\n"
    shared = load("shared")
    assert shared.returncode == 1 and "already registered" in shared.stdout
