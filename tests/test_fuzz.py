"""Any text at all gives a program or a CompileError — never another exception.
benchmarks/fuzz.py runs the same mutations at scale (and synthesizes from the accepted
ones), for the README's figures."""

from conftest import EXAMPLES
from hypothesis import HealthCheck, given, settings
from mutations import mutated

from btc.compiler import CompileError, load_text

SOURCES = [p.read_text(encoding="utf-8") for p in sorted(EXAMPLES.glob("*.bt"))]


@settings(max_examples=int(__import__("os").environ.get("BTC_FUZZ", 300)), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated(SOURCES))
def test_mutated_examples_never_crash(text):
    try:
        load_text(text, "fuzz.bt")
    except CompileError as e:
        report = e.report()
        assert report.startswith("fuzz.bt:") and ": error: " in report
