"""The BehaviorTree.CPP export: v4 XML that follows BT.CPP's rules, and a C++ header of
node types.  Where BehaviorTree.CPP is installed (BTCPP_PREFIX, or a usual prefix), the
header is compiled with the library and the tree, ticked by BT.CPP, must act as btc's
tick interpreter does."""

import math
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import export_support as es
import numpy as np
import pytest
from conftest import GOLDEN, golden

from btc.compiler.backends import export
from btc.compiler.backends.btcpp import BUILTIN_IDS, RESERVED_PORTS, port_name, type_id

CONTROLS = {"ReactiveSequence", "ReactiveFallback"}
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


def test_one_node_type_per_call_signature():
    prog, tree = es.hand_trees()["pendulum_pid"]
    root = ET.fromstring(export(prog, tree, "btcpp")["pendulum_pid.xml"])
    assert [m.get("ID") for m in root.find("TreeNodesModel")] == ["Affine", "Pid", "Constant"]


def test_golden_cartpole():
    prog, tree = es.hand_trees()["cartpole_hand"]
    for fname, text in export(prog, tree, "btcpp").items():
        golden(GOLDEN / "export" / fname, text)


# ---- with the real library ---------------------------------------------------------------


def _btcpp_prefix():
    candidates = [os.environ.get("BTCPP_PREFIX"), "/tmp/btcpp", "/usr/local", "/usr", *sorted(Path("/opt/ros").glob("*"))]
    for prefix in candidates:
        if prefix and (Path(prefix) / "include/behaviortree_cpp/bt_factory.h").exists():
            return Path(prefix)
    return None


PREFIX = _btcpp_prefix()
needs_btcpp = pytest.mark.skipif(PREFIX is None, reason="BehaviorTree.CPP v4 is not installed (set BTCPP_PREFIX)")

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
    d = tmp_path_factory.mktemp("btcpp")
    discrete = {}
    for name in TICKED:
        prog, tree = es.hand_trees()[name]
        discrete[name] = prog.task.action.discrete
        for fname, text in export(prog, tree, "btcpp", name).items():
            (d / fname).write_text(text)
    (d / "driver.cpp").write_text(_driver(TICKED, discrete))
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
    d, exe = btcpp_driver
    prog, tree = es.hand_trees()[name]
    for states, every in [
        (es.random_states(prog.task, 2000, seed=4), 100),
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
        es.assert_same_actions(prog.task, es.reference_actions(prog.task, tree, states, every), got)
