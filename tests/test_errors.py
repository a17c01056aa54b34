"""Golden tests: one per class of user mistake, with the whole report pinned.

Each ``tests/golden/errors/NAME.bt`` must fail to load with exactly the report in
``NAME.err``; the CLI must print that report and exit 1."""

from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import GOLDEN, golden

from btc.compiler import CompileError, load
from btc.compiler.cli import main

CASES = sorted(p.stem for p in (GOLDEN / "errors").glob("*.bt"))


@pytest.mark.parametrize("name", CASES)
def test_error_report(name, monkeypatch):
    monkeypatch.chdir(GOLDEN / "errors")
    with pytest.raises(CompileError) as info:
        load(f"{name}.bt")
    golden(GOLDEN / "errors" / f"{name}.err", info.value.report() + "\n")


@pytest.mark.parametrize("name", ["unknown_node", "not_utf8", "deep_expression"])
def test_cli_reports_and_exits_1(name, monkeypatch):
    monkeypatch.chdir(GOLDEN / "errors")
    result = CliRunner().invoke(main, ["check", f"{name}.bt"])
    assert result.exit_code == 1
    assert result.output == Path(f"{name}.err").read_text(encoding="utf-8")
    assert "Traceback" not in result.output


def test_every_report_has_position_source_and_caret():
    for name in CASES:
        report = (GOLDEN / "errors" / f"{name}.err").read_text(encoding="utf-8")
        first, source_line, caret = report.rstrip("\n").split("\n")
        assert first.startswith(f"{name}.bt:") and ": error: " in first
        assert caret.strip().startswith("^")


def test_an_uncalled_definition_is_not_held_to_sample_sizes():
    """Only mistakes no argument sizes excuse are reported in a definition nothing calls:
    reading x[5], or a matrix product whose sizes a call decides, is not one."""
    from btc.compiler import load_text

    load_text(
        "condition far(x: vec) { return x[5] - 1 }\naction steer(x: vec, m: mat) { return m @ x }\nfunction pick(v) { return v[3] }\n",
        "library.bt",
    )


def test_a_missing_box2d_names_btcs_extra(tmp_path):
    """gymnasium's own advice for Box2D builds it from source with swig; btc's extra
    installs a wheel.  Run where Box2D cannot be imported (a fresh process, the module
    blocked), the report says both."""
    import subprocess
    import sys

    path = tmp_path / "lander.bt"
    path.write_text('task t {\n    env = gym("LunarLander-v3")\n}\n')
    code = "import sys; sys.modules['Box2D'] = None\nfrom btc.compiler.cli import main\nmain(['check', sys.argv[1]])"
    run = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True)
    assert run.returncode == 1
    first, source, caret = (run.stderr + run.stdout).rstrip("\n").split("\n")
    # gymnasium's own sentence sits between them: its wording is gymnasium's to change
    assert first.startswith(f"{path}:2:11: error: gym.make('LunarLander-v3') failed: Box2D is not installed")
    assert first.endswith("; btc's extra installs it from a wheel, without swig: pip install 'btc[box2d]'")
    assert (source, caret) == ('        env = gym("LunarLander-v3")', "              ^~~~~~~~~~~~~~~~~~~~~")
