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
