"""The decision hook's inputs from array operations and from the compiled pass, in the same run.

A training batch costs what its longest day costs: the hook runs at every decision instant
(every 5 s) for as long as one of its days flies, and most of a ``marl-wide`` batch's 1,200
instants have only a handful of aircraft airborne. This flies one batch of ``marl-wide``'s
mixture with the shipped policy sampling actions (as training does), twice per way: the
policy inputs from their definitions in array operations (``NumpyInputs``, what the hook
computed before) and from ``InputBuilder``'s compiled pass. It prints seconds per batch and
per decision instant, the ratio, and whether the two rollouts are identical.

    .venv/bin/python benchmarks/decision_inputs.py [--per 2] [--episodes 32] [--seed 5]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from deconflict.airspace import load_scenario  # noqa: E402
from deconflict.rl.inference import shipped_model_path  # noqa: E402
from deconflict.rl.inputs import InputBuilder, NumpyInputs  # noqa: E402
from deconflict.rl.mdp import DecisionProcess, nominal_time_s  # noqa: E402
from deconflict.rl.mixture import load_mixture, mixture_tables  # noqa: E402
from deconflict.rl.model import load_model  # noqa: E402
from deconflict.rl.rollout import Rollout, TrainingHook  # noqa: E402
from deconflict.rl.rollout_worker import RolloutRunner  # noqa: E402
from deconflict.rl.train_config import TrainConfig  # noqa: E402

WIDE = Path(__file__).parents[1] / "docs/data/recorded/wide-mixture/wide.toml"
FIELDS = ("own", "intruders", "mask", "actions", "logprobs", "valid", "values", "rewards", "dones")


def fly(
    runner: RolloutRunner, episodes: list, inputs: type, seed: int
) -> tuple[Rollout, float, int]:
    """(rollout, seconds, decision instants) of ``episodes`` flown with ``inputs``' builder."""
    net, _, _ = load_model(shipped_model_path())
    batch = runner.simulator.start(episodes)
    process = DecisionProcess(
        runner.detector,
        runner.spec.scales,
        runner.network.aircraft,
        runner.cfg.reward,
        nominal_time_s(runner.simulator.routes, batch.state),
    )
    process.inputs = inputs(runner.detector, runner.spec.scales)
    hook = TrainingHook(net, process, torch.Generator().manual_seed(seed))
    instants, t0 = 0, time.perf_counter()
    while not batch.done:
        if batch.at_decision:
            batch.apply(hook(batch.t_s, batch.state))
            instants += 1
        batch.step()
    roll = hook.finish(batch.state)
    return roll, time.perf_counter() - t0, instants


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per", type=int, default=2, help="tables per condition to draw from")
    ap.add_argument("--episodes", type=int, default=32, help="episodes in the batch (training's)")
    ap.add_argument("--seed", type=int, default=5, help="draws the batch and its actions")
    args = ap.parse_args()
    torch.set_num_threads(1)
    conditions = load_mixture(WIDE, load_scenario)
    runner = RolloutRunner(TrainConfig(mixture=conditions, dcb_method="milp"))
    pool = mixture_tables(runner.union, conditions, "milp", args.seed, args.per)
    picks = np.random.default_rng(args.seed).integers(0, len(pool), args.episodes)
    episodes = [pool[k] for k in picks]
    print(f"one batch of {args.episodes} episodes of marl-wide's mixture, shipped policy sampling")
    fly(runner, episodes[:2], InputBuilder, args.seed)  # compiles (or loads) the kernels
    runs: dict[str, list[tuple[Rollout, float, int]]] = {"array operations": [], "compiled": []}
    for _ in range(2):  # alternate, so that neither way runs on a warmer machine
        runs["array operations"].append(fly(runner, episodes, NumpyInputs, args.seed))
        runs["compiled"].append(fly(runner, episodes, InputBuilder, args.seed))
    best = {name: min(r[1] for r in rows) for name, rows in runs.items()}
    instants = runs["compiled"][0][2]
    base = best["array operations"]
    for name, seconds in best.items():
        print(
            f"{name:17s} {seconds:6.2f} s per batch, {1e3 * seconds / instants:5.2f} ms per "
            f"instant ({instants} instants), x{base / seconds:.2f}"
        )
    a, b = runs["array operations"][0][0], runs["compiled"][0][0]
    same = all(np.array_equal(getattr(a, f), getattr(b, f)) for f in FIELDS) and a.terms == b.terms
    print(f"identical rollouts: {same}")
    if not same:
        raise SystemExit("the two ways flew different rollouts")


if __name__ == "__main__":
    main()
