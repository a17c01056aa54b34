"""The mutation fuzz of tests/test_fuzz.py at scale: hypothesis mutates the examples and
the golden error files (examples/*.bt, tests/golden/errors/*.bt) with the test's own
strategy (tests/mutations.py) for ``--examples`` mutants, generate phase only, no example
database, and every mutant is checked with ``btc.loads``; the outcomes are counted instead
of stopping at the first failure:

- error: a ``btc.CompileError`` whose report starts with the file's name and holds ": error: ";
- accepted: a program;
- traceback: any other exception, or a CompileError whose report is not of that form;
- hang: a check that ran past ``--check-timeout`` seconds (SIGALRM; a check stuck in C code,
  where no signal is handled, ends the run through faulthandler, and the mutant it was
  checking is left in ``OUT.current.bt``).

Then ``btc synth FILE -o DIR --search 512`` (the real CLI, a subprocess; fine-tuning,
polishing and the final evaluation capped too, so that a run takes seconds) runs on up to
``--synth`` of the distinct accepted mutants, sampled with a fixed seed, two at a time,
each with a ``--synth-timeout``; exit status 0 is a tree, 1 and 2 a clean refusal when
stderr says ``…: error: …`` (a located report, ``btc: error: …`` or click's ``Error: …``)
and holds no traceback, 3 an internal error; a run past its timeout is a hang.

    python benchmarks/fuzz.py --out benchmarks/results/fuzz.json
    python benchmarks/fuzz.py --examples 2000 --synth 5
    python benchmarks/fuzz.py --render benchmarks/results/fuzz.json
"""

from __future__ import annotations

import argparse
import datetime
import faulthandler
import hashlib
import json
import platform
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
from _machine import cpu  # benchmarks/_machine.py

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from mutations import mutated  # noqa: E402  tests/mutations.py: the fuzz test's strategy

import btc  # noqa: E402

SOURCES = sorted((ROOT / "examples").glob("*.bt")) + sorted((ROOT / "tests" / "golden" / "errors").glob("*.bt"))
NAME = "fuzz.bt"  # the name every mutant is checked under
SYNTH = ["--search", "512", "--finetune", "512", "--polish", "512", "--episodes", "5"]
KEEP = 5  # texts kept of each kind of defect
CLEAN = re.compile(r"^(\S[^\n]*: error: |Error: )", re.M)  # file[:line:col]: error: … / btc: error: … / click's Error: …


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang


def read(path: Path) -> str:
    """The file as text; bytes that are not UTF-8 (tests/golden/errors/not_utf8.bt) kept
    as surrogate escapes, written back as those bytes when the mutant is checked."""
    return path.read_bytes().decode("utf-8", errors="surrogateescape")


def check(text: str, scratch: Path, timeout: float) -> tuple:
    """(outcome, detail) of one mutant: ``btc.loads``, or ``btc.load`` of a file holding
    its bytes when they are not UTF-8."""
    try:
        data = None
        text.encode("utf-8")
    except UnicodeEncodeError:
        data = text.encode("utf-8", errors="surrogateescape")
    name = NAME if data is None else str(scratch)
    if data is not None:
        scratch.write_bytes(data)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        program = btc.loads(text, NAME) if data is None else btc.load(scratch)
        return ("accepted", program)
    except btc.CompileError as e:
        report = e.report()
        if report.startswith(name + ":") and ": error: " in report:
            return ("error", None)
        return ("traceback", f"CompileError with a malformed report:\n{report}")
    except Hang:
        return ("hang", None)
    except Exception as e:  # noqa: BLE001  the point: anything else is a defect
        import traceback

        return ("traceback", "".join(traceback.format_exception(e)))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)


def fuzz(examples: int, seed: int, timeout: float, current: Path) -> dict:
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as hypothesis_seed

    texts = [read(p) for p in SOURCES]
    counts = dict(error=0, accepted=0, traceback=0, hang=0)
    defects: dict = {"traceback": [], "hang": []}
    accepted: dict = {}  # sha256 -> text, the distinct accepted mutants
    seen: set = set()
    scratch_dir = tempfile.TemporaryDirectory(prefix="btc-fuzz-")
    scratch = Path(scratch_dir.name) / "fuzz.bt"
    log = current.open("w", encoding="utf-8", errors="surrogateescape")
    signal.signal(signal.SIGALRM, _alarm)
    start = time.perf_counter()

    @hypothesis_seed(seed)
    @settings(
        max_examples=examples,
        database=None,
        phases=[Phase.generate],
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(mutated(texts))
    def one(text):
        n = sum(counts.values())
        if n and n % 10000 == 0:
            print(f"  {n:,} mutants in {time.perf_counter() - start:.0f} s: {counts}", flush=True)
        log.seek(0)
        log.write(text)
        log.truncate()
        log.flush()
        faulthandler.dump_traceback_later(timeout * 6, exit=True)  # a check stuck where SIGALRM cannot reach
        outcome, detail = check(text, scratch, timeout)
        faulthandler.cancel_dump_traceback_later()
        counts[outcome] += 1
        key = hashlib.sha256(text.encode("utf-8", errors="surrogateescape")).hexdigest()
        seen.add(key)
        if outcome == "accepted":
            accepted.setdefault(key, text)
        elif outcome in defects and len(defects[outcome]) < KEEP:
            defects[outcome].append(dict(text=text, detail=detail))

    one()
    log.close()
    current.unlink()
    scratch_dir.cleanup()
    return dict(
        examples=sum(counts.values()),
        distinct=len(seen),
        counts=counts,
        accepted_distinct=len(accepted),
        defects=defects,
        seconds=round(time.perf_counter() - start, 1),
        accepted=accepted,
    )


def synth_one(text: str, index: int, folder: Path, timeout: float) -> dict:
    path = folder / f"mutant{index:04d}.bt"
    path.write_bytes(text.encode("utf-8", errors="surrogateescape"))
    cmd = [sys.executable, "-m", "btc", "synth", str(path), "-o", str(folder / f"out{index:04d}"), *SYNTH]
    start = time.perf_counter()
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, errors="replace", timeout=timeout, cwd=folder)
    except subprocess.TimeoutExpired:
        return dict(outcome="hang", text=text, seconds=round(time.perf_counter() - start, 1))
    err = done.stderr
    if "Traceback" in err:
        outcome = "traceback"
    elif done.returncode == 0:
        outcome = "ok"
    elif done.returncode in (1, 2):
        outcome = "refused" if CLEAN.search(err) else "unclean"
    elif done.returncode == 3:
        outcome = "internal"
    else:
        outcome = f"exit {done.returncode}"
    return dict(outcome=outcome, text=text, stderr=err[-2000:], seconds=round(time.perf_counter() - start, 1))


def synth(accepted: dict, n: int, seed: int, timeout: float, jobs: int) -> dict:
    pool = sorted(accepted.values())
    chosen = random.Random(seed).sample(pool, min(n, len(pool)))
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="btc-fuzz-synth-") as tmp, ThreadPoolExecutor(jobs) as ex:
        runs = list(ex.map(lambda a: synth_one(a[1], a[0], Path(tmp), timeout), enumerate(chosen)))
    counts: dict = {k: 0 for k in ("ok", "refused", "internal", "traceback", "hang", "unclean")}
    defects: list = []
    for r in runs:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
        if r["outcome"] not in ("ok", "refused") and len(defects) < 2 * KEEP:
            defects.append(r)
    return dict(
        runs=len(runs),
        counts=counts,
        defects=defects,
        seconds=round(time.perf_counter() - start, 1),
        slowest_s=max((r["seconds"] for r in runs), default=0),
        refusals=sorted({line for r in runs if r["outcome"] == "refused" for line in CLEAN_LINES(r["stderr"])})[:20],
    )


def CLEAN_LINES(err: str) -> list:  # noqa: N802
    """The refusals' messages, without file names: what kinds of errors the mutants met."""
    return [re.sub(r"^\S*?(:\d+:\d+)?: error: ", "error: ", line) for line in err.splitlines() if CLEAN.match(line)]


def render(data: dict) -> str:
    f, s = data["fuzz"], data["synth"]
    c, k = f["counts"], s["counts"]
    return (
        "\n".join(
            [
                f"Fuzz, {data['date']}, {data['machine']}, btc {data['btc']}.",
                "",
                "| phase | runs | time | outcomes |",
                "|---|---|---:|---|",
                f"| check (`btc.loads`) | {f['examples']:,} mutants ({f['distinct']:,} distinct) of {data['sources']} files "
                f"| {f['seconds']:,.0f} s | {c['error']:,} errors reported as `fuzz.bt:…: error: …`, {c['accepted']:,} accepted, "
                f"**{c['traceback']} tracebacks, {c['hang']} hangs** (a check past {data['check_timeout']:g} s) |",
                f"| `btc synth --search 512` | {s['runs']} of the {f['accepted_distinct']:,} distinct accepted mutants "
                f"| {s['seconds']:,.0f} s | {k['ok']} trees, {k['refused']} refusals with a `…: error: …` message (exit 1 or 2), "
                f"**{k['internal']} internal errors, {k['traceback']} tracebacks, {k['hang']} hangs** (a run past "
                f"{data['synth_timeout']:g} s), {k['unclean']} exits 1/2 without an error message |",
            ]
        )
        + "\n"
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--examples", type=int, default=100_000, help="mutants to check (default 100,000)")
    ap.add_argument("--synth", type=int, default=200, help="accepted mutants to synthesize from (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="hypothesis's seed and the synth sample's (default 0)")
    ap.add_argument("--check-timeout", type=float, default=10.0, help="seconds a check may take (default 10)")
    ap.add_argument("--synth-timeout", type=float, default=120.0, help="seconds a synth run may take (default 120)")
    ap.add_argument("--jobs", type=int, default=2, help="synth runs at a time (default 2)")
    ap.add_argument("--out", type=Path, default=None, help="result file (JSON)")
    ap.add_argument("--render", type=Path, default=None, help="print the README's paragraph of a result file and exit")
    args = ap.parse_args(argv)
    if args.render:
        print(render(json.loads(args.render.read_text())), end="")
        return
    current = (args.out or Path(tempfile.gettempdir()) / "btc-fuzz").with_suffix(".current.bt")
    print(f"checking {args.examples:,} mutants of {len(SOURCES)} files", flush=True)
    fuzzed = fuzz(args.examples, args.seed, args.check_timeout, current)
    accepted = fuzzed.pop("accepted")
    print(f"  {fuzzed['examples']:,} mutants in {fuzzed['seconds']:.0f} s: {fuzzed['counts']}", flush=True)
    print(f"synthesizing from {min(args.synth, len(accepted))} of {len(accepted):,} distinct accepted mutants", flush=True)
    synthed = synth(accepted, args.synth, args.seed, args.synth_timeout, args.jobs)
    print(f"  {synthed['runs']} runs in {synthed['seconds']:.0f} s: {synthed['counts']}", flush=True)
    data = dict(
        date=datetime.date.today().isoformat(),
        machine=f"{cpu()}, Python {platform.python_version()}",
        command="python benchmarks/fuzz.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        btc=btc.__version__,
        sources=len(SOURCES),
        check_timeout=args.check_timeout,
        synth_timeout=args.synth_timeout,
        synth_command="btc synth MUTANT -o DIR " + " ".join(SYNTH),
        fuzz=fuzzed,
        synth=synthed,
        total_seconds=round(fuzzed["seconds"] + synthed["seconds"], 1),
    )
    if args.out:
        args.out.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(render(data), end="")
    for kind, found in (("check", fuzzed["defects"]), ("synth", {"": synthed["defects"]})):
        for outcome, items in found.items():
            for item in items:
                print(f"--- {kind} {outcome or item['outcome']}:\n{item['text']}\n{item.get('detail') or item.get('stderr', '')}")
    defects = sum(fuzzed["counts"][k] for k in ("traceback", "hang")) + sum(
        v for k, v in synthed["counts"].items() if k not in ("ok", "refused")
    )
    sys.exit(1 if defects else 0)


if __name__ == "__main__":
    main()
