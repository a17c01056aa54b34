"""``--set KEY=VALUE`` for the benchmarks that synthesize: a numeric synth setting, its
value of the setting's own type (``search=1e3`` is the int 1000)."""

import btc


def setting(text: str) -> tuple:
    """``KEY=VALUE`` as (key, value); exits with a message where KEY is not a numeric setting."""
    key, _, value = text.partition("=")
    kind = type(getattr(btc.SynthConfig(), key, None))
    if kind not in (int, float):
        raise SystemExit(f"--set {key}: not a numeric synth setting (see `btc settings`)")
    return key, int(float(value)) if kind is int else float(value)
