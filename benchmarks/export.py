"""Time per tick of a discrete tree, run five ways on the same states: btc's tick
interpreter (``btc.Policy.act``), the Python export (``Policy.act``), the C export in a
compiled driver loop and called through ctypes, and the soft torch model of the same tree
(``btc.soft_model(program, tree=...)``; a batch of one state per tick, and a batch of all
the states at once, per state).  Prints a markdown table with the machine and date.

    python benchmarks/export.py                  # under a minute on one core
    python benchmarks/export.py --states 2000    # quicker

The trees: the example CartPole tree, a Pendulum tree with a PID action (history), and an
Acrobot tree with a linear action; they are the hand trees of the export tests
(tests/export_support.py).  Each column is the median of a few repeats; the last column
is the C driver's speedup over the interpreter, measured in the same run.
"""

from __future__ import annotations

import argparse
import ctypes
import datetime
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import _packages  # noqa: E402, F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import export_support as es  # noqa: E402  (the tests' hand trees and state sampler)
from _machine import cpu  # noqa: E402  (benchmarks/_machine.py)

import btc  # noqa: E402

TREES = ["cartpole_hand", "pendulum_pid", "acrobot_linear"]
RESET_EVERY = 200


def per_tick(fn, n: int, repeats: int) -> float:
    """Median over repeats of seconds per call of ``fn(i)`` for i < n."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for i in range(n):
            fn(i)
        times.append((time.perf_counter() - start) / n)
    return statistics.median(times)


def interpreter(prog, tree, states, repeats):
    policy = btc.Policy(prog, tree.name)

    def step(i):
        if i % RESET_EVERY == 0:
            policy.reset()
        policy.act(states[i])

    return per_tick(step, len(states), repeats)


def python_export(prog, tree, name, states, directory, repeats):
    path = directory / f"{name}.py"
    path.write_text(btc.export(prog, "python", name=name, tree=tree.name)[path.name])
    policy = es.import_module(path).Policy()

    def step(i):
        if i % RESET_EVERY == 0:
            policy.reset()
        policy.act(states[i])

    return per_tick(step, len(states), repeats)


BENCH_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "{name}.h"

int main(int argc, char **argv)
{{
    if (argc != 4) return 2;
    long n = atol(argv[2]), reps = atol(argv[3]);
    float *obs = malloc(sizeof(float) * (size_t)n * {name}_OBS_DIM);
    FILE *in = fopen(argv[1], "rb");
    if (!in || fread(obs, sizeof(float), (size_t)n * {name}_OBS_DIM, in) != (size_t)n * {name}_OBS_DIM) return 1;
    fclose(in);
    {name}_state s;
    double sink = 0.0, best = 1e30;
    for (long r = 0; r < reps; ++r) {{
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (long i = 0; i < n; ++i) {{
            if (i % {every} == 0) {name}_reset(&s);
            {act}
        }}
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double dt = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        if (dt < best) best = dt;
    }}
    printf("%.12g %g\n", best / (double)n, sink);
    free(obs);
    return 0;
}}
"""


def c_export(prog, tree, name, states, directory, repeats):
    files = btc.export(prog, "c", name=name, tree=tree.name)
    for fname, text in files.items():
        (directory / fname).write_text(text)
    discrete = prog.task.action.discrete
    act = (
        f"sink += {name}_act(&s, obs + i * {name}_OBS_DIM);"
        if discrete
        else f"float a[{name}_ACT_DIM]; {name}_act(&s, obs + i * {name}_OBS_DIM, a); sink += a[0];"
    )
    (directory / f"{name}_bench.c").write_text(BENCH_MAIN.format(name=name, every=RESET_EVERY, act=act))
    exe = directory / f"{name}_bench"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    subprocess.run(
        [
            "gcc",
            *flags,
            "-D_POSIX_C_SOURCE=199309L",
            "-o",
            str(exe),
            str(directory / f"{name}_bench.c"),
            str(directory / f"{name}.c"),
            "-lm",
        ],
        check=True,
    )
    inp = directory / f"{name}.states"
    np.ascontiguousarray(states, dtype=np.float32).tofile(inp)
    reps = max(repeats, 2_000_000 // len(states))
    out = subprocess.run([str(exe), str(inp), str(len(states)), str(reps)], check=True, capture_output=True, text=True)
    driver = float(out.stdout.split()[0])

    lib_path = directory / f"lib{name}.so"
    subprocess.run(["gcc", *flags, "-shared", "-fPIC", "-o", str(lib_path), str(directory / f"{name}.c"), "-lm"], check=True)
    lib = ctypes.CDLL(str(lib_path))
    state = ctypes.create_string_buffer(4096)  # larger than any of these trees' state
    act_fn, reset_fn = getattr(lib, f"{name}_act"), getattr(lib, f"{name}_reset")
    flat = np.ascontiguousarray(states, dtype=np.float32)
    stride = flat.strides[0]
    base = flat.ctypes.data
    pointers = [ctypes.c_void_p(base + i * stride) for i in range(len(flat))]
    action = (ctypes.c_float * prog.task.action.n)()
    if discrete:
        act_fn.restype = ctypes.c_int
        act_fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p]

        def step(i):
            if i % RESET_EVERY == 0:
                reset_fn(state)
            act_fn(state, pointers[i])
    else:
        act_fn.restype = None
        act_fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]

        def step(i):
            if i % RESET_EVERY == 0:
                reset_fn(state)
            act_fn(state, pointers[i], action)

    return driver, per_tick(step, len(states), repeats)


def soft_model(prog, tree, states, repeats):
    """(seconds per tick at batch 1, seconds per state at batch len(states)), or None
    where torch is not installed."""
    try:
        import torch
    except ImportError:
        return None
    task = prog.task
    torch.set_num_threads(1)
    model = btc.soft_model(prog, tree=tree)
    dtype = next(model.parameters()).dtype
    features = btc.history_features(model)

    def step(i):
        if i % RESET_EVERY == 0:
            features.reset()
        obs = states[i : i + 1]
        history = {k: torch.as_tensor(v, dtype=dtype) for k, v in features.step(task.input_values(obs)).items()}
        model(btc.soft_inputs(prog, obs), history)

    with torch.no_grad():
        single = per_tick(step, len(states), repeats)
        features.reset()
        values = []
        for i in range(len(states)):  # batched: history features computed beforehand, as in training
            if i % RESET_EVERY == 0:
                features.reset()
            values.append(features.step(task.input_values(states[i])))
        history = {k: torch.as_tensor(np.stack([v[k] for v in values]), dtype=dtype) for k in (values[0] if values else {})}
        inputs = btc.soft_inputs(prog, states)
        batched = per_tick(lambda _: model(inputs, history), 1, repeats) / len(states)
    return single, batched


def machine() -> str:
    return f"{cpu()}, Python {platform.python_version()}, numpy {np.__version__}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=int, default=5000, help="states per tree (the same for every column)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    us = 1e6
    rows = []
    soft_note = None
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        for name in TREES:
            prog, tree = es.hand_trees()[name]
            states = es.random_states(prog.task, args.states, seed=0)
            with np.errstate(all="ignore"):
                t_interp = interpreter(prog, tree, states, args.repeats)
                t_py = python_export(prog, tree, name, states, directory, args.repeats)
                t_c, t_ctypes = c_export(prog, tree, name, states, directory, args.repeats)
                soft = soft_model(prog, tree, states, args.repeats)
            if soft is None:
                soft_note = "torch is not installed: the soft columns are skipped"
                soft_cols = ["–", "–"]
            else:
                soft_cols = [f"{soft[0] * us:.1f}", f"{soft[1] * us:.3f}"]
            rows.append(
                [
                    f"{name} ({prog.task.env_id})",
                    f"{t_interp * us:.1f}",
                    f"{t_py * us:.1f}",
                    f"{t_c * 1e9:.1f} ns",
                    f"{t_ctypes * us:.2f}",
                    *soft_cols,
                    f"{t_interp / t_c:,.0f}×",
                ]
            )
    print(
        f"Export benchmark, {datetime.date.today().isoformat()}, {machine()}; {args.states} random states per tree, reset every {RESET_EVERY}.\n"
    )
    head = [
        "tree",
        "interpreter µs/tick",
        "python export µs/tick",
        "C driver /tick",
        "C ctypes µs/tick",
        "soft torch µs/tick (batch 1)",
        f"soft torch µs/state (batch {args.states})",
        "C vs interpreter",
    ]
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    if soft_note:
        print(f"\n{soft_note}")


if __name__ == "__main__":
    main()
