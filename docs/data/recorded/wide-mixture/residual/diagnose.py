"""What each aircraft of an NMAC was doing when the pair came within 150 m, with DCB.

    python diagnose.py OUT.csv NAME=MODEL [NAME=MODEL ...] [--tables N] [--root R]

Every model flies the same ``N`` tables (default 30) of icm-paper-v1 with MILP DCB at C = 3
(medium demand) and C = 7 (high demand), from root seed ``R`` (default 40100: no training,
selection, held-out or eval.sh root), with trajectories recorded, on the reported basis (a
collision ends both flights). One row per NMAC encounter: the model, the condition, the
pair's routes (same route: one follows the other), and for each aircraft its speed at the
step the pair came inside, as one of ``min`` (at the advisory floor), ``slow`` (below its
cruise speed), ``cruise`` (within 0.5 m/s of it) or ``fast`` (above it), and the closest
distance; whether the pair was inside at one of the decision instants during the encounter
(where the reward measures distance) and its closest distance at those instants.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from deconflict.airspace import load_scenario
from deconflict.metrics import event_table
from deconflict.metrics.basis import get_basis
from deconflict.rl.inference import resolve_model
from deconflict.rl.mixture import Condition, condition_tables
from deconflict.rl.model import MarlPolicy, load_model
from deconflict.sim import SimConfig, Simulator
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import PolicyHook

SCENARIO = "icm-paper-v1"
CONDITIONS = [Condition(SCENARIO, 3, "medium"), Condition(SCENARIO, 7, "high")]
BATCH = 10


def speed_class(v: float, cruise: float, floor: float) -> str:
    if v <= floor + 0.1:
        return "min"
    if v < cruise - 0.5:
        return "slow"
    if v <= cruise + 0.5:
        return "cruise"
    return "fast"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("models", nargs="+")
    parser.add_argument("--tables", type=int, default=30)
    parser.add_argument("--root", type=int, default=40100)
    args = parser.parse_args()
    torch.set_num_threads(1)
    network = load_scenario(SCENARIO)
    floor = network.aircraft.min_speed_mps
    seqs = np.random.SeedSequence(args.root).spawn(len(CONDITIONS))
    tables = {
        c: condition_tables(network, c, "milp", s, args.tables)
        for c, s in zip(CONDITIONS, seqs, strict=True)
    }
    sim = dataclasses.replace(
        SimConfig(), on_mac=get_basis("default").on_mac, record_trajectories=True
    )
    simulator = Simulator(network, sim)
    rows = []
    for spec_text in args.models:
        name, model = spec_text.split("=", 1)
        net, spec, _ = load_model(resolve_model(model))  # a shipped name or a file
        net.eval()
        detector = IntruderDetector(network, spec.detection, spec.range_m, spec.k_max)
        hook = PolicyHook(MarlPolicy(net, spec), detector, network.aircraft, "max")
        for cond in CONDITIONS:
            for start in range(0, args.tables, BATCH):
                episodes = tables[cond][start : start + BATCH]
                result = simulator.run(episodes, [hook])
                ev = event_table(result)
                ev = ev[ev["level"] == "nmac"]
                traj, st = result.trajectories, result.state
                assert traj is not None
                for e in ev.itertuples():
                    b, i, j, s = int(e.episode), int(e.index_a), int(e.index_b), int(e.first_step)
                    va, vb = float(traj.speed_mps[s, b, i]), float(traj.speed_mps[s, b, j])
                    # the pair's distance at the decision instants of the encounter (what the
                    # reward sees: its nearest-neighbour distance at each decision)
                    instants = [
                        k for k in range(s, int(e.last_step) + 2) if k % sim.steps_per_decision == 0
                    ]
                    gap = traj.xy_m[instants, b, i] - traj.xy_m[instants, b, j]
                    at_decisions = np.hypot(gap[:, 0], gap[:, 1]) if instants else np.zeros(0)
                    rows.append(
                        {
                            "model": name,
                            "condition": cond.name,
                            "table": start + b,
                            "flight_a": i,
                            "flight_b": j,
                            "start_s": float(e.start_s),
                            "same_route": bool(st.route[b, i] == st.route[b, j]),
                            "a": speed_class(va, float(st.cruise_mps[b, i]), floor),
                            "b": speed_class(vb, float(st.cruise_mps[b, j]), floor),
                            "speed_a_mps": va,
                            "speed_b_mps": vb,
                            "min_distance_m": float(e.min_distance_m),
                            "steps_inside": int(e.last_step - e.first_step + 1),
                            "inside_at_a_decision": bool((at_decisions < sim.nmac_m).any()),
                            "closest_at_decisions_m": float(at_decisions.min())
                            if at_decisions.size
                            else float("nan"),
                        }
                    )
        print(f"{name}: {sum(r['model'] == name for r in rows)} NMACs", file=sys.stderr)
    pd.DataFrame(rows).to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
