"""The mutation strategy of the fuzz test (tests/test_fuzz.py) and of its run at scale
(benchmarks/fuzz.py): a source file with one to four spans replaced by a token of the
language or a few random characters.  Hypothesis only; no btc."""

from hypothesis import strategies as st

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
def mutated(draw, sources):
    """One of ``sources`` (texts) with 1–4 spans of up to 12 characters replaced."""
    text = draw(st.sampled_from(sources))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        insert = draw(st.sampled_from(TOKENS) | st.text(max_size=3))
        text = text[:i] + insert + text[j:]
    return text
