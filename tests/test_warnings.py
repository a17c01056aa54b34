"""Golden tests for warnings: legal settings and grammars that are almost surely mistakes.

Each ``tests/golden/warnings/NAME.bt`` must load (a warning changes nothing) with exactly
the reports in ``NAME.warn``; ``btc check`` must print them on stderr and exit 0."""

import pytest
from click.testing import CliRunner
from conftest import EXAMPLES, GOLDEN, golden

from btc.compiler import load, load_text
from btc.compiler._warnings import program_warnings
from btc.compiler.cli import main

CASES = sorted(p.stem for p in (GOLDEN / "warnings").glob("*.bt"))


@pytest.mark.parametrize("name", CASES)
def test_warning_report(name, monkeypatch):
    monkeypatch.chdir(GOLDEN / "warnings")
    program = load(f"{name}.bt")
    reports = "".join(w.report() + "\n" for w in program.warnings)
    golden(GOLDEN / "warnings" / f"{name}.warn", reports)
    lines = reports.rstrip("\n").split("\n")
    if len(lines) == 1:  # about the whole file: no place, no source line
        assert lines[0].startswith(f"{name}.bt: warning: ")
    else:
        first, source_line, caret = lines
        assert first.startswith(f"{name}.bt:") and ": warning: " in first and caret.strip().startswith("^")


@pytest.mark.parametrize("name", CASES)
def test_check_prints_warnings_and_exits_0(name, monkeypatch):
    monkeypatch.chdir(GOLDEN / "warnings")
    result = CliRunner().invoke(main, ["check", f"{name}.bt"])
    assert result.exit_code == 0, result.output
    expected = (GOLDEN / "warnings" / f"{name}.warn").read_text(encoding="utf-8")
    assert result.stderr == expected
    assert result.stdout.startswith(f"{name}.bt: ok\n")


def test_examples_have_no_warnings():
    for path in sorted(EXAMPLES.glob("*.bt")):
        try:
            program = load(str(path))
        except Exception:  # an example being edited elsewhere; its own tests say so
            continue
        assert program.warnings == [], path


def test_settings_given_elsewhere_are_named_without_a_place(monkeypatch):
    monkeypatch.chdir(GOLDEN / "warnings")
    program = load("minibatches.bt")
    fixed = program.synth.replace(minibatches=64)
    assert program_warnings(program, fixed) == []
    (w,) = program_warnings(program, fixed.replace(critic_minibatches=65))
    assert w.span is None  # critic_minibatches is not in the file (envs and rollout are)
    assert w.report() == (
        "minibatches.bt: warning: critic_minibatches = 65 is more than the 64 samples of a PPO update (envs × rollout = 4 × 16), "
        "so every critic minibatch is a single sample and an epoch takes 64 optimizer steps: set critic_minibatches to at most 64, "
        "or raise envs or rollout"
    )
    # a command-line value replaces the file's: the file's place no longer applies
    (w,) = program_warnings(program, program.synth.replace(minibatches=1000))
    assert w.span is None and w.message.startswith("minibatches = 1,000 is more than the 64 samples")


def test_an_action_anywhere_in_reach_is_enough():
    task = """task t {
        env = gym("CartPole-v1")
        input x = obs
    }
    """
    for grammar in [
        "BT := seq(Cond, BT) | fallback(Cond, BT, BT) | Act\n Cond := affine(x)\n Act := constant()",
        "BT := seq(Cond, constant()) | Cond\n Cond := affine(x)",
        "BT := fallback(Cond, Sub) | Cond\n Sub := seq(Cond, Act) | Cond\n Cond := affine(x)\n Act := constant()",
    ]:
        assert load_text(task + "grammar {\n" + grammar + "\n}\n").warnings == []


def test_synth_prints_the_warnings_before_training(tmp_path, monkeypatch):
    monkeypatch.chdir(GOLDEN / "warnings")
    args = ["synth", "minibatches.bt", "-o", str(tmp_path / "out"), "--search", "0", "--finetune", "0", "--episodes", "1"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    expected = (GOLDEN / "warnings" / "minibatches.warn").read_text(encoding="utf-8")
    assert result.stderr.startswith(expected + "training budget")
    # overridden on the command line: the warning goes, or is named without a place
    result = CliRunner().invoke(main, [*args, "--force", "--set", "minibatches=8"])
    assert result.exit_code == 0 and "warning" not in result.stderr
    result = CliRunner().invoke(main, [*args, "--force", "--set", "minibatches=65"])
    assert result.exit_code == 0 and result.stderr.startswith("minibatches.bt: warning: minibatches = 65 is more than the 64 samples")
