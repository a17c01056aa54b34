"""The README's figures are the committed result files, rendered: no table is typed in by
hand or left behind when a result file changes."""

from conftest import ROOT, load_script

RESULTS = ROOT / "benchmarks" / "results"


def test_the_readmes_classic_control_tables_are_the_result_files_rendered():
    bench = load_script("classic_control")
    files = [RESULTS / name for name in ("ablation.json", "baselines.json", "ours.json")]
    rendered = bench.render(bench.load_rows(files))
    tables = rendered[rendered.index("Machine: ") :]
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert tables in readme, "re-render the README's tables: python benchmarks/classic_control.py --render " + " ".join(
        f"benchmarks/results/{f.name}" for f in files
    )


def test_the_readmes_classic_control_rerun_on_another_cpu_is_its_result_file_rendered():
    bench = load_script("classic_control")
    rendered = bench.render(bench.load_rows([RESULTS / "ours_amd_epyc.json"]))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert rendered[rendered.index("Machine: ") :] in readme, (
        "re-render the table: python benchmarks/classic_control.py --render benchmarks/results/ours_amd_epyc.json"
    )


def test_the_classic_control_render_names_a_machine_once_when_one_run_lacked_the_baselines():
    bench = load_script("classic_control")
    ours = "AMD EPYC, 2 cores, Linux; Python 3.11.7, torch 2.13.0+cpu"
    both = ours + ", stable-baselines3 2.9.2"
    other = "Intel(R) Xeon(R) Processor, 2 cores, Linux; Python 3.11.7, torch 2.13.0+cpu"
    assert bench.distinct_machines({ours, both, other}) == [both, other]


def test_the_readmes_generalisation_table_is_the_result_file_rendered():
    import json

    bench = load_script("new_tasks")
    table = bench.render(json.loads((RESULTS / "new_tasks.json").read_text()))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert table in readme, "re-render the table: python benchmarks/new_tasks.py --render benchmarks/results/new_tasks.json"
    every = bench.render(json.loads((RESULTS / "new_tasks.json").read_text()), every=True)
    docs = (ROOT / "docs" / "generalisation.md").read_text(encoding="utf-8")
    assert f"<!-- generalisation-table -->\n{every}<!-- end generalisation-table -->" in docs, (
        "re-render docs/generalisation.md's table: python benchmarks/new_tasks.py --render benchmarks/results/new_tasks.json --every"
    )
    assert len(every.splitlines()) > len(table.splitlines())  # the settings tried are there, not in the README


def test_the_readmes_example_settings_table_is_the_result_file_rendered():
    import json

    bench = load_script("example_settings")
    table = bench.render(json.loads((RESULTS / "example_settings.json").read_text()))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert table in readme, "re-render the table: python benchmarks/example_settings.py --render benchmarks/results/example_settings.json"


def test_example_settings_reduces_a_block_to_budgets_and_depth():
    import btc

    bench = load_script("example_settings")
    program = btc.load(ROOT / "examples" / "pendulum.bt")
    config = program.synth.replace(**bench.reduced(program, {}))
    assert set(config.overrides()) <= set(bench.KEPT)
    assert config.search == program.synth.search and config.depth == program.synth.depth


def test_example_settings_variants_put_one_or_several_settings_back_at_their_defaults():
    import btc

    bench = load_script("example_settings")
    program = btc.load(ROOT / "examples" / "mountaincar_continuous.bt")
    assert bench.variant_settings(program, "without gamma", {}) == {"gamma": 0.98}
    assert bench.variant_settings(program, "without precondition+normalize", {}) == {"precondition": 1, "normalize": 1}
    assert bench.variant_settings(program, "as written", {}) == {}


def test_rows_of_two_machines_stand_side_by_side():
    """The same task, method and seed on another kind of CPU trains another tree: a new row
    replaces only its own machine's, and the table shows each machine's rows apart (rows
    from before rows recorded a machine count as the Intel Xeon's)."""
    bench = load_script("new_tasks")
    results = load_script("_results")
    row = dict(task="reacher", method="ours", seed=0, budget=10, mean=-9.0, std=1.0, soft=-8.0, train_s=1.0, returns=[-9.0])
    old = dict(row)  # no machine: an earlier row
    amd = dict(row, machine="AMD EPYC, 2 cores", returns=[-10.0])
    rows = results.with_rows([old], [amd], bench.task_method_seed_machine)
    assert rows == [old, amd]
    again = dict(amd, returns=[-11.0])
    assert results.with_rows(rows, [again], bench.task_method_seed_machine) == [old, again]
    table = bench.render({"rows": rows, "date": "2026-12-18", "episodes": 1})
    assert "| reacher |  | 10 | defaults | Intel(R) Xeon(R) Processor | 1 | -9.00 ± 0.00 |" in table
    assert "| reacher |  | 10 | defaults | AMD EPYC | 1 | -10.00 ± 0.00 |" in table


def test_every_suite_task_is_task_grammar_and_budget_only():
    """The suite's point: no setting tuned for its task — the synth block holds budgets alone."""
    import btc

    for path in sorted((ROOT / "benchmarks" / "new_tasks").glob("*.bt")):
        overrides = btc.load(path).synth.overrides()
        assert set(overrides) <= {"search", "finetune", "polish", "depth"}, (path.name, overrides)


def test_the_readmes_fuzz_figures_are_the_result_file_rendered():
    import json

    bench = load_script("fuzz")
    data = json.loads((RESULTS / "fuzz.json").read_text())
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert bench.render(data) in readme, "re-render the figures: python benchmarks/fuzz.py --render benchmarks/results/fuzz.json"
    assert data["fuzz"]["examples"] >= 100_000 and data["command"] in readme


def test_the_readmes_sweep_table_is_the_result_file_rendered():
    import json

    bench = load_script("sweep")
    data = json.loads((RESULTS / "sweep.json").read_text())
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert bench.render(data) in readme, "re-render the table: python benchmarks/sweep.py --render benchmarks/results/sweep.json"
    assert all(row["same_trees"] for row in data["rows"]) and data["rows"][0]["seeds"] >= 8


def test_the_readmes_cartpole_table_is_the_result_file_rendered():
    import json

    bench = load_script("cartpole_vs_sb3")
    data = json.loads((RESULTS / "cartpole_vs_sb3.json").read_text())
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert bench.render(data) in readme, (
        "re-render the table: python benchmarks/cartpole_vs_sb3.py --render benchmarks/results/cartpole_vs_sb3.json"
    )
    assert {r["method"] for r in data["rows"]} == {"btc", "sb3"} and all(len(r["checks"]) >= 19 for r in data["rows"])


def test_the_readmes_speed_tables_are_the_result_file_rendered():
    import json

    bench = load_script("speed")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in ("speed.json", "speed_ant.json"):
        data = json.loads((RESULTS / name).read_text())
        assert bench.render(data) in readme, f"re-render the tables: python benchmarks/speed.py --render benchmarks/results/{name}"


def test_the_readmes_evaluation_table_is_the_result_file_rendered():
    import json

    bench = load_script("evaluation")
    data = json.loads((RESULTS / "evaluation.json").read_text())
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for table in (bench.render_batching(data), bench.render_cycles(data["cycles"])):
        assert table in readme, "re-render the tables: python benchmarks/evaluation.py --render benchmarks/results/evaluation.json"


def test_mujoco_benchmark_runs_ours_and_ppo_on_pusher_and_renders_them():
    """benchmarks/mujoco.py's functions on a few hundred steps (the real runs are in the README)."""
    import pytest

    pytest.importorskip("stable_baselines3")  # the baselines extra (in dev)
    bench = load_script("mujoco", "mujoco_bench")  # not "mujoco": that is the package gymnasium imports
    ours = bench.run_ours("pusher", 0, 2, {"search": 256})
    ppo = bench.run_ppo("pusher", 0, 2, steps=128)
    sac = bench.run_sb3("pusher", 0, 2, 128, "sac")
    for row in (ours, ppo, sac):
        cell = row["cells"]["pusher"]
        assert len(cell["final_distance"]) == len(cell["returns"]) == 2
        assert all(0 < d < 1.5 for d in cell["final_distance"])
    assert ours["skills"].keys() == {"push_down", "push_left"} and ppo["env_steps"] >= 128
    table = bench.render({"machine": "here", "date": "today", "rows": [ours, ppo, sac]})
    assert "| ours (btc.synthesize) | 1 | 2 |" in table and "| SB3 PPO (defaults) | 1 | 2 |" in table
    assert "| SB3 SAC (defaults) | 1 | 2 | 128 |" in table and sac["params"] > 0


def test_mujoco_set_variants_render_after_their_method_with_the_setting_named():
    bench = load_script("mujoco", "mujoco_bench")
    rows = [{"task": "hurdle", "method": m, "seed": 0} for m in ("ours, log_std = 0.0", "ppo", "ours", "greedy, lr = 0.1", "paper")]
    assert [m for m, _ in bench.groups(rows, "hurdle")] == ["ours", "ours, log_std = 0.0", "greedy, lr = 0.1", "ppo", "paper"]
    head = bench.row_head("ours, log_std = 0.0", [{"budget": 10, "skills": {}}], 5)
    assert head == "| ours (btc.synthesize), log_std = 0.0 | 1 | 5 | 10 | none |"
    settings = load_script("_settings")
    assert settings.setting("log_std=0") == ("log_std", 0.0) and settings.setting("search=1e3") == ("search", 1000)


def test_the_readmes_mujoco_table_is_the_result_file_rendered():
    import json

    bench = load_script("mujoco", "mujoco_bench")
    table = bench.render(json.loads((RESULTS / "mujoco.json").read_text()))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert table in readme, "re-render the table: python benchmarks/mujoco.py --render benchmarks/results/mujoco.json"


def test_the_mujoco_benchmark_runs_the_ant_tasks_and_renders_their_tables():
    import pytest

    pytest.importorskip("stable_baselines3")  # the baselines extra (in dev)
    bench = load_script("mujoco", "mujoco_bench")
    maze = bench.run_ours("ant_maze", 0, 1, {"search": 256, "polish": 0})
    assert list(maze["cells"]) == ["original", "0.8x", "1.2x", "1.5x", "1.8x"]
    for cell in maze["cells"].values():
        assert 0 < cell["normalised_distance"][0] < 3 and cell["success"] in (0.0, 1.0)
    hand = bench.run_hand("ant_goal", 0, 1)
    ppo = bench.run_ppo("ant_goal", 0, 1, steps=128)
    assert hand["params"] == 25 and ppo["params"] > 1000 and ppo["cells"]["ant_goal"]["final_distance"][0] > 0
    assert maze["skills"].keys() == {"up", "down", "left", "right"} and all(s["params"] == 6472 for s in maze["skills"].values())
    table = bench.render({"machine": "here", "date": "today", "rows": [maze, hand, ppo]})
    assert "| ours (btc.synthesize) | 1 | 1 | 256 |" in table and "| hand-written tree (x first, then y) | 1 | 1 | 0 |" in table
    assert "| SB3 PPO (defaults) | 1 | 1 | 128 |" in table and "25 (+ skills' 25,888)" in table


def test_every_benchmark_that_loads_btc_imports_the_real_packages_first():
    """Run as a script, benchmarks/ is first on sys.path and its mujoco.py and minigrid.py
    shadow the packages gymnasium and btc import; benchmarks/_packages.py imports the real
    ones, so it must come before btc, gymnasium or the tests' helpers are imported."""
    import ast

    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        if path.name.startswith("_"):
            continue
        modules = []
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.Import):
                modules += [alias.name.split(".")[0] for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                modules.append(node.module.split(".")[0])
        needs = [m for m in modules if m in ("btc", "gymnasium", "export_support", "mutations", "stable_baselines3")]
        if needs:
            assert "_packages" in modules, f"{path.name}: import _packages before {needs[0]}"
            assert modules.index("_packages") < modules.index(needs[0]), f"{path.name}: import _packages before {needs[0]}"


def test_the_readmes_time_to_score_table_is_the_result_file_rendered():
    import json

    bench = load_script("time_to_score")
    table = bench.render(json.loads((RESULTS / "time_to_score.json").read_text()))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert table in readme, "re-render the table: python benchmarks/time_to_score.py --render benchmarks/results/time_to_score.json"
