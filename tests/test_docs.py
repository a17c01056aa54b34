"""Documentation generated from the code stays generated: the settings table in
docs/language.md is SynthConfig's, and `btc settings` prints the same."""

import re

from click.testing import CliRunner
from conftest import ROOT

import btc
from btc.compiler.cli import main


def test_the_settings_table_in_the_language_reference_is_generated_from_the_config():
    text = (ROOT / "docs" / "language.md").read_text()
    match = re.search(r"<!-- settings-table:[^\n]*-->\n(.*?)<!-- end settings-table -->", text, re.S)
    assert match, "docs/language.md lost its settings-table markers"
    assert match.group(1) == btc.settings_table(), "regenerate the table: python -c 'import btc; print(btc.settings_table(), end=\"\")'"


def test_btc_settings_prints_the_table_and_every_setting_has_a_row():
    result = CliRunner().invoke(main, ["settings"])
    assert result.exit_code == 0 and result.output == btc.settings_table()
    names = re.findall(r"^\| `(\w+)` \|", result.output, re.M)
    assert names == list(btc.SynthConfig().as_dict())


def test_check_settings_marks_what_the_file_sets():
    result = CliRunner().invoke(main, ["check", str(ROOT / "examples" / "cartpole.bt"), "--settings"])
    assert result.exit_code == 0
    lines = result.output.splitlines()
    assert " *search                80000  (default 100000)  [≥ 0]  environment steps of architecture search" in lines
    assert "  depth                 3  [≥ 1]  derivation-graph depth bound d (levels of nodes, root = 1)" in lines
