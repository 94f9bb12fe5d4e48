"""Training throughput: episodes/s and agent-decisions/s of PPO updates on icm-paper-v1.

Runs a few updates of the real trainer (32 episodes each, no-DCB tables so it
needs no planner time), sequential and pipelined (the next rollout flown in a
second process during the update) in the same run, and prints episodes/s and
agent-decisions/s against the sequential baseline and the paper's reference of
about 10 episodes/s (150,000 episodes in 4 hours on two RTX 3090 GPUs with Ray).

    .venv/bin/python benchmarks/train_throughput.py [--updates 5] [--threads 1] [--mixture]
        [--separate-critic]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402

from deconflict.rl.mixture import Condition  # noqa: E402
from deconflict.rl.ppo import PPOConfig  # noqa: E402
from deconflict.rl.train import TrainConfig, Trainer  # noqa: E402

PAPER_EPISODES_PER_S = 150_000 / (4 * 3600)


NETWORKS = ("icm-paper-v1", "merges-v1", "crossings-v1")


def measure(
    pipeline: bool, updates: int, mixture: bool = False, separate_critic: bool = False
) -> tuple[float, float, float]:
    """(episodes/s, agent-decisions/s, rollout seconds per update) of ``updates`` updates."""
    mix = tuple(Condition(name, None) for name in NETWORKS) if mixture else None
    cfg = TrainConfig(
        capacity=None,
        episodes=32 * (updates + 1),
        episodes_per_update=32,
        pool_size=32,
        eval_every=10**9,
        pipeline=pipeline,
        mixture=mix,
        ppo=PPOConfig(separate_critic=separate_critic),
    )
    trainer = Trainer(cfg, Path(tempfile.mkdtemp()))
    try:
        trainer.step()  # warm-up: numba cache, torch kernels, the worker's start
        rows, t0 = [], time.perf_counter()
        for _ in range(updates):
            rows.append(trainer.step())
        wall = time.perf_counter() - t0
    finally:
        trainer.close()
    decisions = sum(r["samples"] for r in rows)
    return 32 * updates / wall, decisions / wall, sum(r["rollout_s"] for r in rows) / updates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--mixture", action="store_true", help="also the 3-network mixture")
    parser.add_argument(
        "--separate-critic", action="store_true", help="also --ppo separate_critic=true"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"{args.updates} updates x 32 episodes, torch threads {args.threads}")
    base = None
    runs = [(False, False, False), (True, False, False)]
    runs += [(True, True, False)] if args.mixture else []
    runs += [(True, False, True)] if args.separate_critic else []
    for pipeline, mixture, critic in runs:
        eps, dps, roll = measure(pipeline, args.updates, mixture, critic)
        base = base or eps
        name = "pipelined (2 processes)" if pipeline else "sequential (1 process)"
        name = "mixture of 3, pipelined" if mixture else name
        name = "separate critic, pipelined" if critic else name
        print(
            f"{name:<26} episodes/s {eps:5.1f} (x{eps / base:.2f} sequential, "
            f"x{eps / PAPER_EPISODES_PER_S:.1f} the paper's ~{PAPER_EPISODES_PER_S:.0f})  "
            f"agent-decisions/s {dps:,.0f}  rollout {roll:.2f} s/update"
        )


if __name__ == "__main__":
    main()
