"""Any text at all gives a program or a CompileError — never another exception."""

from conftest import EXAMPLES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from btc.compiler import CompileError, load_text

SOURCES = [p.read_text(encoding="utf-8") for p in sorted(EXAMPLES.glob("*.bt"))]
TOKENS = [
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ",",
    "=",
    ":=",
    "|",
    "@",
    "-",
    "1e999",
    "0",
    "x",
    "BT",
    "seq",
    "fallback",
    "integral(",
    "prev(",
    "param w: vec[len(x)]",
    "tree t {",
    "affine(x)",
    "constant()",
    '"',
    "#",
    "\n",
    ":",
]


@st.composite
def mutated(draw):
    text = draw(st.sampled_from(SOURCES))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        insert = draw(st.sampled_from(TOKENS) | st.text(max_size=3))
        text = text[:i] + insert + text[j:]
    return text


@settings(max_examples=int(__import__("os").environ.get("BTC_FUZZ", 300)), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_examples_never_crash(text):
    try:
        load_text(text, "fuzz.bt")
    except CompileError as e:
        report = e.report()
        assert report.startswith("fuzz.bt:") and ": error: " in report
