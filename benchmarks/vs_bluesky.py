"""Our engine against BlueSky itself: the same Monte Carlo, side by side, in one process run.

Every row flies the same episodes (``icm-paper-v1``, high demand, the seed's children) and
reports wall time and airborne aircraft-steps per second; the ratios are against BlueSky
rows measured in this same run. Rows:

* **ours, batch 1 / batch 64** — ``run_monte_carlo`` (1 s step, exact in-step separation,
  the event log and metric tables); numba compiled in a warm-up episode before timing;
* **BlueSky replay** — BlueSky 1.1.1 alone: each episode exported as a ``.scn`` file,
  loaded with ``IC`` and stepped until empty, conflict detection on (``ASAS ON``, state-based,
  no resolution), at BlueSky's default 0.05 s step and at 1 s. Nothing of ours runs in the
  loop: this is BlueSky's own speed on this traffic, the baseline of the speed claim;
* **BlueSky driver** — the same episodes flown by :mod:`deconflict.bluesky.driver` (our
  separation monitor and metrics on BlueSky's samples), at 1 s, and with the rule-based
  policy deciding inside BlueSky, against ours with the same policy.

BlueSky's start-up (about 10-25 s: navigation data and OpenAP tables) is excluded and
printed apart. The 200-run figure of the issue is extrapolated from per-run times when
``--runs`` is smaller, and the output says so.

    .venv/bin/python benchmarks/vs_bluesky.py --runs 5
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from deconflict.bluesky.driver import BlueSkyOptions  # noqa: E402
from deconflict.bluesky.export import export_episode  # noqa: E402
from deconflict.bluesky.geo import geo_frame  # noqa: E402
from deconflict.bluesky.runner import run_in_bluesky  # noqa: E402
from deconflict.bluesky.scn import ScnSettings  # noqa: E402
from deconflict.bluesky.session import Session  # noqa: E402
from deconflict.experiments.experiment import ExperimentConfig  # noqa: E402
from deconflict.experiments.montecarlo import run_monte_carlo  # noqa: E402
from deconflict.sim.config import SimConfig  # noqa: E402


def replay(session: Session, cfg: ExperimentConfig, frame, dt_s: float, folder: Path) -> tuple:
    """(wall s, aircraft-steps) of BlueSky alone replaying every run of ``cfg``."""
    settings = ScnSettings(conflict_detection=True, dt_s=dt_s)
    files = []
    for run in range(int(cfg.runs)):
        path = folder / f"run{run}-dt{dt_s:g}.scn"
        path.write_text(export_episode(cfg, frame, settings, run).text)
        files.append(path)
    bs, wall, steps = session.bs, 0.0, 0
    for path in files:
        session.command(f"IC {path}")
        t0 = time.perf_counter()
        seen = False
        while bs.sim.simt < 4 * 3600:
            bs.sim.step()
            n = bs.traf.ntraf
            steps += n
            seen = seen or n > 0
            if seen and n == 0 and not bs.stack.get_scendata()[0]:
                break
        wall += time.perf_counter() - t0
        session.check(f"the replay of {path.name}")
    return wall, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-default-step", action="store_true", help="no 0.05 s replay")
    ap.add_argument("--our-runs", type=int, default=200, help="runs of our engine's rows")
    args = ap.parse_args()
    t0 = time.perf_counter()
    session = Session()
    print(f"BlueSky start-up: {time.perf_counter() - t0:.1f} s (not counted below)")
    rows: list[tuple[str, float, int, int]] = []  # (name, wall s, aircraft-steps, runs)
    for tactical in ("none", "rule"):
        cfg = ExperimentConfig(
            tactical_method=tactical, runs=args.runs, seed=args.seed, sim=SimConfig()
        )
        net = cfg.load_network()
        frame = geo_frame(net)
        warm = ExperimentConfig(tactical_method=tactical, runs=1, seed=args.seed + 1)
        run_monte_carlo(warm.build(net))  # numba's compilation, out of the timing
        for batch in (1, 64):
            spec = ExperimentConfig(
                tactical_method=tactical, runs=args.our_runs, seed=args.seed, batch_size=batch
            ).build(net)
            t = time.perf_counter()
            res = run_monte_carlo(spec)
            rows.append(
                (
                    f"{tactical}: ours, batch {batch}",
                    time.perf_counter() - t,
                    res.airborne_steps,
                    args.our_runs,
                )
            )
        if tactical == "none":
            with tempfile.TemporaryDirectory() as tmp:
                for dt in (() if args.skip_default_step else (0.05,)) + (1.0,):
                    wall, steps = replay(session, cfg, frame, dt, Path(tmp))
                    rows.append((f"none: BlueSky replay, CD on, {dt:g} s", wall, steps, args.runs))
        t = time.perf_counter()
        opts = BlueSkyOptions(dt_s=1.0, conflict_detection=tactical == "none")
        res = run_in_bluesky(cfg.build(net), frame, opts, session)
        what = "CD on" if tactical == "none" else "rule inside BlueSky"
        rows.append(
            (
                f"{tactical}: BlueSky driver, {what}, 1 s",
                time.perf_counter() - t,
                res.airborne_steps,
                args.runs,
            )
        )
    show(rows, args.runs)


def show(rows: list[tuple[str, float, int, int]], runs: int) -> None:
    base = {
        "none": [r for r in rows if "BlueSky replay" in r[0]],
        "rule": [r for r in rows if r[0].startswith("rule: BlueSky driver")],
    }
    print("\nicm-paper-v1, high demand (30 flights per run); runs 0.. of the same seed")
    print(f"{'row':46s} {'runs':>5s} {'wall s':>8s} {'aircraft-steps/s':>17s} {'200 runs s':>11s}")
    for name, wall, steps, n in rows:
        print(f"{name:46s} {n:5d} {wall:8.2f} {steps / wall:17,.0f} {wall / n * 200:11.1f}")
    for case, baselines in base.items():
        ours = [r for r in rows if r[0].startswith(f"{case}: ours")]
        for b in baselines:
            for o in ours:
                per_run = (b[1] / b[3]) / (o[1] / o[3])
                print(
                    f"{o[0]:>24s} vs {b[0]:40s}: wall time per run {per_run:7.1f}x less, "
                    f"aircraft-steps/s {o[2] / o[1] / (b[2] / b[1]):7.1f}x"
                )
    if runs < 200:
        print(
            f"(BlueSky rows flew {runs} runs: their 200-run column and the wall-time ratios "
            "are per run, extrapolated to 200 runs; our rows are measured as they stand)"
        )


if __name__ == "__main__":
    main()
