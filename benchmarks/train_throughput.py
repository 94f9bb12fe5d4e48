"""Training throughput: episodes/s and agent-decisions/s of PPO updates on icm-paper-v1.

Runs a few updates of the real trainer (32 episodes each, no-DCB tables so it
needs no planner time) and prints rollout and update throughput, against the
paper's reference of about 10 episodes/s (150,000 episodes in 4 hours on two
RTX 3090 GPUs with Ray).

    .venv/bin/python benchmarks/train_throughput.py [--updates 5] [--threads 1]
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

from deconflict.rl.train import TrainConfig, Trainer  # noqa: E402

PAPER_EPISODES_PER_S = 150_000 / (4 * 3600)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cfg = TrainConfig(capacity=None, episodes=32 * (args.updates + 1), episodes_per_update=32,
                      pool_size=32, eval_every=10**9)
    trainer = Trainer(cfg, Path(tempfile.mkdtemp()))
    trainer.step()  # warm-up: numba cache, torch kernels
    rows, t0 = [], time.perf_counter()
    for _ in range(args.updates):
        rows.append(trainer.step())
    wall = time.perf_counter() - t0
    episodes = 32 * args.updates
    decisions = sum(r["samples"] for r in rows)
    roll = sum(r["rollout_s"] for r in rows)
    print(f"{args.updates} updates x 32 episodes, torch threads {args.threads}")
    print(f"episodes/s (rollout + PPO update): {episodes / wall:.1f}  "
          f"(x{episodes / wall / PAPER_EPISODES_PER_S:.1f} the paper's "
          f"~{PAPER_EPISODES_PER_S:.0f})")
    print(f"agent-decisions/s: {decisions / wall:,.0f}  (rollout alone: {decisions / roll:,.0f})")
    print(f"rollout share of the time: {roll / wall:.0%}")


if __name__ == "__main__":
    main()
