"""Cost of the derivation graph's soft semantics (``btc.soft_model``) for the paper's grammar
(CartPole: ``BT := seq(Cond, BT) | fallback(Cond, BT, BT) | Act``, affine conditions,
constant actions), against the cost of stepping the environments for the same batch.

For each depth and batch: forward + backward time (median of repeats, one thread), the
forward alone (what a rollout pays), the peak of torch's CPU allocations during forward +
backward (from the profiler's memory events), the graph's size — positions (nodes) with
node sharing beside (m·n)^d, the count without it — and the time per position.  With node
sharing the positions grow like O(n^d) (here 2^d: each BT position has two BT children);
time per position staying flat is what says the cost follows the graph, not (m·n)^d.
The last columns time one step of a gymnasium SyncVectorEnv of as many CartPole envs.

    python benchmarks/graph.py              # depths 1-6, batches 1k and 4k: about 2 minutes
    python benchmarks/graph.py --quick
"""

from __future__ import annotations

import argparse
import datetime
import statistics
import time

import _packages  # noqa: F401  (benchmarks/_packages.py: the real mujoco and minigrid packages)
import numpy as np
import torch
from _machine import cpu  # benchmarks/_machine.py

import btc

PAPER = """task cartpole {
    env     = gym("CartPole-v1")
    input x = obs as [cart_pos, cart_vel, pole_angle, pole_vel]
    actions = [left, right]
}
grammar {
    BT   := seq(Cond, BT) | fallback(Cond, BT, BT) | Act
    Cond := affine(x)
    Act  := constant()
}
"""
M, N = 3, 3  # most productions of a rule; most nonterminals in a production (fallback(Cond, BT, BT))


def timed(fn, repeats: int) -> float:
    for _ in range(2):
        fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def peak_bytes(fn) -> int:
    """Peak of live torch CPU allocations made inside ``fn``."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU], profile_memory=True) as prof:
        fn()
    live = peak = 0
    for e in sorted(prof.events(), key=lambda e: e.time_range.start):  # each op's own allocations net of frees
        live += e.self_cpu_memory_usage
        peak = max(peak, live)
    return peak


def env_step_seconds(batch: int, repeats: int) -> float:
    import gymnasium as gym

    envs = gym.vector.SyncVectorEnv([lambda: gym.make("CartPole-v1") for _ in range(batch)])
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    t = timed(lambda: envs.step(rng.integers(0, 2, size=batch)), repeats)
    envs.close()
    return t


def machine() -> str:
    return cpu()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--depths", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--batches", type=int, nargs="+", default=[1000, 4000])
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--quick", action="store_true", help="depths 3 and 6, batch 1k, 3 repeats")
    args = ap.parse_args()
    if args.quick:
        args.depths, args.batches, args.repeats = [3, 6], [1000], 3
    torch.set_num_threads(1)
    program = btc.loads(PAPER, "paper.bt")
    task = program.task
    env_cost = {b: env_step_seconds(b, args.repeats) for b in args.batches}
    rows = []
    for d in args.depths:
        model = btc.soft_model(program, d)
        graph = model.graph
        for b in args.batches:
            obs = torch.randn(b, *task.obs_shape)
            inputs = btc.soft_inputs(program, obs)

            def step():
                model.zero_grad(set_to_none=True)
                model(inputs).square().sum().backward()

            def forward():
                with torch.no_grad():
                    model(inputs)

            fb, fw = timed(step, args.repeats), timed(forward, args.repeats)
            rows.append((d, b, len(graph.positions), graph.n_params(), fb, fw, peak_bytes(step), env_cost[b]))
    print(
        f"Derivation graph of the paper's grammar (CartPole), torch {torch.__version__}, 1 thread; {machine()}; {datetime.date.today()}\n"
    )
    print(
        "| depth | batch | positions | (m·n)^d | ω+θ params | fwd+bwd ms | fwd ms | µs per position (fwd+bwd) | peak MiB | env step ms | fwd+bwd / env step |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for d, b, npos, npar, fb, fw, peak, env in rows:
        print(
            f"| {d} | {b:,} | {npos} | {(M * N) ** d:,} | {npar} | {1e3 * fb:.2f} | {1e3 * fw:.2f} | "
            f"{1e6 * fb / npos:.0f} | {peak / 2**20:.1f} | {1e3 * env:.2f} | {fb / env:.2f} |"
        )


if __name__ == "__main__":
    main()
