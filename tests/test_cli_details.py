"""Command-line details: no silent overwrites, --set and the budget flags, the output
tree's header (which reproduces the run), gym("module:EnvId"), --video, the learning
curve's stage bands, the progress line before the first episode, and --help's examples.
Every run is a real one, with tiny budgets."""

import hashlib
import io
import math
import re
import shlex
import sys

import pytest
from click.testing import CliRunner
from conftest import EXAMPLES

import btc
from btc.compiler.cli import main

CARTPOLE = str(EXAMPLES / "cartpole.bt")
HAND = str(EXAMPLES / "cartpole_hand.bt")
TINY = ["--search", "2000", "--finetune", "500", "--episodes", "5"]


def invoke(*args):
    return CliRunner().invoke(main, list(args))


def synth(monkeypatch, *args):
    """``btc synth ARGS`` as the shell runs it: the header records sys.argv."""
    monkeypatch.setattr(sys, "argv", ["btc", "synth", *args])
    return invoke("synth", *args)


# ---- 1. never overwrite silently ----------------------------------------------------------


def test_synth_refuses_a_non_empty_directory(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    result = invoke("synth", CARTPOLE, "-o", str(out), *TINY)
    assert result.exit_code == 1
    assert result.stderr == f"btc: error: {out} is not empty: choose another directory, or pass --force to replace btc's files there\n"
    assert result.stdout == ""  # refused before training: no budget line, no progress
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_export_refuses_an_existing_file_unless_force(tmp_path):
    path = tmp_path / "policy.py"
    path.write_text("mine")
    result = invoke("export", HAND, "--target", "python", "-o", str(path))
    assert result.exit_code == 1
    assert result.stderr == f"btc: error: {path} exists: pass --force to overwrite it, or choose another -o\n"
    assert path.read_text() == "mine"
    result = invoke("export", HAND, "--target", "python", "-o", str(path), "--force")
    assert result.exit_code == 0, result.output
    assert result.stdout == f"wrote {path}\n"
    assert path.read_text().startswith('"""') and "def act" in path.read_text()


def test_export_refuses_one_of_several_existing_files(tmp_path):
    assert invoke("export", HAND, "--target", "c", "-o", str(tmp_path)).exit_code == 0
    (tmp_path / "cartpole.c").write_text("mine")
    result = invoke("export", HAND, "--target", "c", "-o", str(tmp_path))
    assert result.exit_code == 1
    assert result.stderr == f"btc: error: {tmp_path / 'cartpole.h'} exists: pass --force to overwrite it, or choose another -o\n"
    assert (tmp_path / "cartpole.c").read_text() == "mine"


def test_export_to_dash_is_standard_output(tmp_path, monkeypatch):
    """Found by a probe: ``-o -`` wrote a file named '-'; it is standard output, as for a
    one-file target without -o, and a two-file target says to give a directory."""
    monkeypatch.chdir(tmp_path)
    result = invoke("export", HAND, "--target", "python", "-o", "-")
    assert result.exit_code == 0 and result.stdout == invoke("export", HAND, "--target", "python").stdout
    assert "def act" in result.stdout and list(tmp_path.iterdir()) == []
    result = invoke("export", HAND, "--target", "c", "-o", "-")
    assert result.exit_code == 2 and list(tmp_path.iterdir()) == []
    assert "'-' (standard output) takes one file, and --target c writes 2 (cartpole.h, cartpole.c): give a directory" in result.stderr


@pytest.mark.parametrize("command", ["synth", "sweep", "skills"])
def test_a_directory_output_refuses_dash(tmp_path, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    result = invoke(command, CARTPOLE, "-o", "-", *(["--seeds", "0"] if command == "sweep" else []))
    assert result.exit_code == 2 and list(tmp_path.iterdir()) == []
    assert "'-' is standard output, but this command writes a directory of files: give the directory's name" in result.stderr


def test_export_c_to_an_existing_file_says_o_is_a_directory(tmp_path):
    """Found by a probe: a file without an extension said "cannot write afile: File exists"."""
    target = tmp_path / "afile"
    target.write_text("")
    result = invoke("export", HAND, "--target", "c", "-o", str(target))
    assert result.exit_code == 1
    assert result.stderr == f"btc: error: -o {target} is a file: this target writes cartpole.h and cartpole.c, so -o names a directory\n"


def test_export_c_to_a_file_name_says_o_is_a_directory(tmp_path):
    target = tmp_path / "x.c"
    result = invoke("export", HAND, "--target", "c", "-o", str(target))
    assert result.exit_code == 1
    assert result.stderr == (
        f"btc: error: -o {target}: this target writes cartpole.h and cartpole.c, so -o names a directory (e.g. -o {tmp_path / 'x'}/)\n"
    )
    assert list(tmp_path.iterdir()) == []


# ---- 2. --set and the budget flags --------------------------------------------------------


def test_set_unknown_key_suggests_the_setting(tmp_path):
    result = invoke("synth", CARTPOLE, "-o", str(tmp_path / "o"), "--set", "gama=0.5")
    assert result.exit_code == 2
    assert result.stderr.endswith("Error: Invalid value for '--set': unknown synth setting 'gama'; did you mean 'gamma'?\n")
    assert not (tmp_path / "o").exists()


def test_set_value_out_of_range(tmp_path):
    result = invoke("synth", CARTPOLE, "-o", str(tmp_path / "o"), "--set", "gamma=1.5")
    assert result.exit_code == 2  # a usage error, as a value that is not a number is
    assert result.stderr.endswith("Error: Invalid value for '--set': synth setting 'gamma' must be between 0 and 1\n")
    assert not (tmp_path / "o").exists()


def test_set_value_that_is_not_a_number(tmp_path):
    result = invoke("synth", CARTPOLE, "-o", str(tmp_path / "o"), "--set", "gamma=high")
    assert result.exit_code == 2
    assert result.stderr.endswith("Error: Invalid value for '--set': synth setting 'gamma' takes a number, not 'high'\n")
    result = invoke("synth", CARTPOLE, "-o", str(tmp_path / "o"), "--set", "gamma")
    assert result.exit_code == 2
    assert result.stderr.endswith("Error: Invalid value for '--set': expected KEY=VALUE, got 'gamma'\n")


def test_set_seed_works_like_the_seed_flag(tmp_path, monkeypatch):
    result = synth(monkeypatch, CARTPOLE, "-o", str(tmp_path / "o"), *TINY, "--set", "seed=1")
    assert result.exit_code == 0, result.output
    assert "seed = 1" in HEADER.match((tmp_path / "o" / "cartpole.bt").read_text())["settings"].split(", ")


def test_synth_help_says_which_budget_each_flag_sets():
    text = " ".join(invoke("synth", "--help").output.split())
    assert "--search INTEGER RANGE Budget of the search stage, in environment steps." in text
    assert "--finetune INTEGER RANGE Budget of fine-tuning, in environment steps; 0 skips it." in text
    assert "--polish INTEGER RANGE Budget of polishing, in environment steps; 0 skips it." in text
    assert "The training budget is the sum of three stages' budgets, each in environment steps: --search, --finetune and --polish" in text
    assert "--set KEY=VALUE Any synth setting (repeatable)" in text


# ---- 2 and 3: a run, its header, and the header's command run again ------------------------


HEADER = re.compile(
    r"# Synthesized by `(?P<command>[^`]+)` with btc (?P<version>\S+)\.\n# Input (?P<name>\S+), sha256 (?P<sha>[0-9a-f]{64})\.\n# Settings: (?P<settings>.*)\.\n"
)


def test_header_records_the_run_and_its_command_reproduces_the_tree(tmp_path, monkeypatch):
    first = tmp_path / "first"
    args = [CARTPOLE, "-o", str(first), *TINY, "--set", "gamma=0.9", "--set", "extract=greedy"]
    result = synth(monkeypatch, *args)
    assert result.exit_code == 0, result.output
    assert result.stderr.startswith("training budget 2,500 environment steps: search 2,000, fine-tuning 500, polishing 0\n")
    text = (first / "cartpole.bt").read_text()
    header = HEADER.match(text)
    assert header, text[:400]
    command = shlex.split(header["command"])
    assert command == ["btc", "synth", CARTPOLE, *TINY, "--set", "gamma=0.9", "--set", "extract=greedy", "-o", "OUT"]
    assert header["version"] == btc.__version__
    assert header["name"] == "cartpole.bt"
    assert header["sha"] == hashlib.sha256((EXAMPLES / "cartpole.bt").read_bytes()).hexdigest()
    settings = header["settings"].split(", ")
    for shown in (
        "search = 2000",
        "finetune = 500",
        "polish = 0",
        "seed = 0",
        "depth = 3",
        "eval_episodes = 5",
        "gamma = 0.9",
        "extract = greedy()",
    ):
        assert shown in settings, header["settings"]

    # The recorded command (plus an output directory) gives the same file, byte for byte;
    # --force is an output option too, so the header does not change with it.
    again = tmp_path / "again"
    again.mkdir()
    (again / "stale.txt").write_text("x")
    result = synth(monkeypatch, *command[2:], "-o", str(again), "--force")
    assert result.exit_code == 0, result.output
    assert (again / "cartpole.bt").read_text() == text
    assert (again / "extracted.bt").read_text() == (first / "extracted.bt").read_text()


def test_a_good_set_changes_the_run(tmp_path, monkeypatch):
    """--set lr=0 --set arch_lr=0 --set finetune_lr=0: nothing learns, so the tree keeps its
    initial parameters, unlike the default run."""
    frozen = ["--set", "lr=0", "--set", "arch_lr=0", "--set", "finetune_lr=0"]
    texts = {}
    for name, extra in (("default", []), ("frozen", frozen)):
        result = synth(
            monkeypatch, CARTPOLE, "-o", str(tmp_path / name), "--search", "1000", "--finetune", "300", "--episodes", "2", *extra
        )
        assert result.exit_code == 0, result.output
        texts[name] = (tmp_path / name / "cartpole.bt").read_text()
    assert "lr = 0.0, arch_lr = 0.0" in texts["frozen"].splitlines()[2]
    body = {k: v.split("\ntree ", 1)[1] for k, v in texts.items()}
    assert body["default"] != body["frozen"]


# ---- 4. gym("module:EnvId") -----------------------------------------------------------------


THIRD_PARTY = """
import gymnasium

gymnasium.register(
    id="ThirdPartyCartPole-v0",
    entry_point="gymnasium.envs.classic_control.cartpole:CartPoleEnv",
    max_episode_steps=500,
)
"""


def test_gym_module_colon_env_id_imports_the_module(tmp_path, monkeypatch):
    (tmp_path / "thirdparty_mod.py").write_text(THIRD_PARTY)
    monkeypatch.syspath_prepend(str(tmp_path))
    source = (EXAMPLES / "cartpole_hand.bt").read_text()
    assert 'gym("CartPole-v1")' in source
    path = tmp_path / "third.bt"
    path.write_text(source.replace('gym("CartPole-v1")', 'gym("thirdparty_mod:ThirdPartyCartPole-v0")'))
    result = invoke("check", str(path))
    assert result.exit_code == 0, result.output
    assert "thirdparty_mod:ThirdPartyCartPole-v0" in result.stdout
    result = invoke("eval", str(path), "-n", "2")
    assert result.exit_code == 0, result.output
    assert result.stdout == (
        "cartpole on thirdparty_mod:ThirdPartyCartPole-v0: 500.00 ± 0.00 over 2 episodes, mean length 500.0, success rate 100.0%\n"
    )
    result = invoke("eval", HAND, "-n", "2", "--env", "thirdparty_mod:ThirdPartyCartPole-v0")
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("cartpole on thirdparty_mod:ThirdPartyCartPole-v0: 500.00 ± 0.00 over 2 episodes")


def test_gym_module_that_does_not_import_is_a_located_error(tmp_path):
    source = (EXAMPLES / "cartpole_hand.bt").read_text()
    path = tmp_path / "bad.bt"
    path.write_text(source.replace('gym("CartPole-v1")', 'gym("no_such_btc_module:X-v0")'))
    result = invoke("check", str(path))
    assert result.exit_code == 1
    line = next(i for i, text in enumerate(source.splitlines(), 1) if "gym(" in text)
    col = source.splitlines()[line - 1].index('"') + 1
    assert result.stderr.startswith(
        f"{path}:{line}:{col}: error: cannot import module 'no_such_btc_module' for environment "
        "'no_such_btc_module:X-v0': No module named 'no_such_btc_module'\n"
    )
    assert "^~~~" in result.stderr


# ---- 5. --video ----------------------------------------------------------------------------------


def test_eval_video_records_every_episode_and_scores_the_same(tmp_path):
    pytest.importorskip("moviepy")
    plain = invoke("eval", HAND, "-n", "2")
    assert plain.exit_code == 0, plain.output
    videos = tmp_path / "videos"
    recorded = invoke("eval", HAND, "-n", "2", "--video", str(videos))
    assert recorded.exit_code == 0, recorded.output
    assert recorded.stdout == plain.stdout
    files = sorted(p.name for p in videos.iterdir())
    assert files == ["cartpole-episode-0.mp4", "cartpole-episode-1.mp4"]
    for name in files:
        data = (videos / name).read_bytes()
        assert len(data) > 1000 and data[4:8] == b"ftyp", name  # an MP4 container


def test_eval_video_without_moviepy_is_a_clean_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "moviepy", None)  # import moviepy raises ImportError
    result = invoke("eval", HAND, "-n", "1", "--video", str(tmp_path / "v"))
    assert result.exit_code == 1
    assert result.stderr == "btc: error: --video needs moviepy: pip install 'btc[video]'\n"
    assert not (tmp_path / "v").exists()


# ---- 7. the learning curve's bands, and the progress line ---------------------------------------


def _steps_within(rows, bands):
    for row in rows:
        lo, hi = bands[row["stage"]]
        assert lo < row["step"] <= hi, (row["stage"], row["step"], bands)


def test_stage_bands_and_kept_from_on_a_short_synthesis():
    from btc.compiler._outputs import kept_from, learning_curve_png, stage_bands

    synthesis = btc.synthesize(CARTPOLE, search=2000, finetune=3000, polish=1500, eval_episodes=3, select_extraction=1)
    run = synthesis.run
    bands = stage_bands(run)
    s, e, f, p = run.search.env_steps, run.extraction.env_steps, run.finetuned.env_steps, run.polished.env_steps
    assert s > 0 and e > 0 and f > 0 and p > 0
    assert bands == {"search": (0, s), "extract": (s, s + e), "finetune": (s + e, s + e + f), "polish": (s + e + f, s + e + f + p)}
    assert bands["polish"][1] == run.env_steps
    _steps_within(synthesis.metrics, bands)
    kept = kept_from(run)
    changed_by_polish = run.polished.root is not run.finetuned.root
    assert kept == ("polishing" if changed_by_polish else "fine-tuning" if run.finetuned.root is not run.extracted.root else "extraction")
    png = learning_curve_png(synthesis, synthesis.metrics)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"

    only_search = btc.synthesize(CARTPOLE, search=1000, finetune=0, polish=0, eval_episodes=2).run
    assert only_search.finetuned is None and only_search.polished is None
    assert stage_bands(only_search) == {"search": (0, only_search.search.env_steps)}
    assert kept_from(only_search) == "extraction"


def test_progress_line_shows_a_dash_before_the_first_episode():
    from btc.compiler._report import ProgressLine, number

    program = btc.load(CARTPOLE)
    config = btc.configure(program, search=1000, finetune=500, polish=300)
    stream = io.StringIO()
    line = ProgressLine(config, stream=stream)
    line("search", {"step": 256, "mean_return": math.nan, "arch_entropy": 1.0986, "seconds": 0.4})
    line("search", {"step": 512, "mean_return": 11.5, "arch_entropy": 1.09, "seconds": 0.8})
    line("finetune", {"step": 100, "mean_return": float("nan"), "temperature": 1.0, "seconds": 0.1})
    line("polish", {"step": 100, "mean_return": math.nan, "best_return": math.nan, "seconds": 0.1})
    line.close()
    lines = stream.getvalue().splitlines()
    assert lines == [
        "  search [#####---------------]      256/1,000 steps  mean return        —  ω entropy 1.099      0s",
        "  search [##########----------]      512/1,000 steps  mean return    11.50  ω entropy 1.090      1s",
        "finetune [####----------------]      100/500 steps  mean return        —  temperature 1.000      0s",
        "  polish [######--------------]      100/300 steps  mean return        —  best —      0s",
    ]
    assert "nan" not in stream.getvalue()
    assert number(None) == "       —" and number(2.5) == "    2.50"


# ---- 8. --help's examples run -------------------------------------------------------------------


def _examples(command):
    """The ``btc …`` lines of a command's --help Examples block."""
    text = invoke(*([command] if command else []), "--help").output
    block = text.split("Example", 1)[1].split("\n\n", 1)[0]
    return [shlex.split(line.strip()) for line in block.splitlines()[1:] if line.strip().startswith("btc ")]


def _runnable():
    """Every example of every command's --help that needs no earlier `btc synth` (those
    read out/) and trains nothing."""
    out = []
    for command in (None, "check", "settings", "synth", "eval", "show", "export"):
        for words in _examples(command):
            if words[1] == "synth" or any(w.startswith("out/") for w in words):
                continue
            slow = "1000" in words
            out.append(pytest.param(words, id=" ".join(words[1:]), marks=[pytest.mark.slow] if slow else []))
    return out


@pytest.mark.parametrize("words", _runnable())
def test_help_examples_run(words, tmp_path, monkeypatch):
    import shutil

    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(EXAMPLES)
    if ">" in words:  # btc show … --format svg > tree.svg
        words = words[: words.index(">")]
    if "svg" in words and shutil.which("dot") is None:
        pytest.skip("--format svg needs graphviz's dot")
    if "--video" in words:
        pytest.importorskip("moviepy")
    result = invoke(*words[1:])
    assert result.exit_code == 0, result.output


def test_every_eval_example_is_run():
    ids = [p.id for p in _runnable()]
    eval_examples = [" ".join(w[1:]) for w in _examples("eval")]
    assert eval_examples and all(e in ids for e in eval_examples)


def test_btcpp_header_loads_the_xml_by_a_path_btcpp_accepts(tmp_path):
    """BT.CPP 4.10's createTreeFromFile("cartpole.xml") aborts ("cannot make absolute
    path"); the usage comment says "./cartpole.xml"."""
    result = invoke("export", HAND, "--target", "btcpp", "-o", str(tmp_path))
    assert result.exit_code == 0, result.output
    header = (tmp_path / "cartpole_nodes.hpp").read_text()
    assert '//     auto tree = factory.createTreeFromFile("./cartpole.xml");' in header
    assert 'createTreeFromFile("cartpole.xml")' not in header
    assert (tmp_path / "cartpole.xml").exists()


@pytest.mark.parametrize(("rule", "rate"), [(">= 500", "100.0%"), ("> 500", "0.0%"), ("> 499.5", "100.0%")])
def test_success_threshold_reached_or_passed(tmp_path, rule, rate):
    """``success = episode_return >= N`` counts a return of N, ``> N`` does not (the hand
    tree holds the pole for all 500 steps)."""
    source = (EXAMPLES / "cartpole_hand.bt").read_text()
    assert "success = episode_return >= 475" in source
    path = tmp_path / "hand.bt"
    path.write_text(source.replace("episode_return >= 475", f"episode_return {rule}"))
    result = invoke("eval", str(path), "-n", "2")
    assert result.exit_code == 0, result.output
    assert result.stdout.endswith(f"success rate {rate}\n")
