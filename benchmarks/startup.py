"""Start-up time of the console script, beside ``python -c pass`` as the floor.

    .venv/bin/python benchmarks/startup.py              # 5 repeats per case
    .venv/bin/python benchmarks/startup.py --repeats 9 --csv startup.csv

Cases (each a fresh process, wall time, median and min over the repeats):

- ``python -c pass``: the interpreter alone;
- ``deconflict --help`` and an argument error (``simulate --runs 0``);
- ``simulate --runs 1`` on ``icm-paper-v1`` (no DCB, no tactical method), numba cache warm;
- 30 demand files: 30 single-file ``simulate --demand F --runs 1`` calls against one
  ``simulate --demand 'dir/*.csv'`` call (one run per file, one batch), timed once each.

The numba cache is warmed by one untimed ``simulate`` first, so "fresh process" means a new
interpreter that loads compiled kernels from disk. Goals (issue 14): ``--help`` and errors
under 0.3 s, ``simulate --runs 1`` under 0.8 s, the 30-file call under 3 s.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXE = str(Path(sys.executable).with_name("deconflict"))
ENV = {**os.environ, "COLUMNS": "100", "OMP_NUM_THREADS": "1"}


def wall(cmd: list[str], ok: tuple[int, ...] = (0,)) -> float:
    """Seconds of one process running ``cmd`` to its end."""
    t0 = time.perf_counter()
    res = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV)
    dt = time.perf_counter() - t0
    if res.returncode not in ok:
        raise RuntimeError(f"{' '.join(cmd)} exited {res.returncode}: {res.stderr[-500:]!r}")
    return dt


def repeat(cmd: list[str], n: int, ok: tuple[int, ...] = (0,)) -> list[float]:
    return [wall(cmd, ok) for _ in range(n)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per case")
    parser.add_argument("--files", type=int, default=30, help="demand files of the batch case")
    parser.add_argument("--csv", type=Path, help="also write the table here")
    opts = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="deconflict-startup-"))
    rows: list[dict[str, object]] = []
    try:
        wall([EXE, "simulate", "--runs", "1", "--out", str(tmp / "warm")])  # numba cache warm

        def case(name: str, times: list[float]) -> None:
            rows.append(
                {
                    "case": name,
                    "runs": len(times),
                    "median_s": statistics.median(times),
                    "min_s": min(times),
                }
            )

        case("python -c pass", repeat([sys.executable, "-c", "pass"], opts.repeats))
        case("deconflict --help", repeat([EXE, "--help"], opts.repeats))
        case("deconflict simulate --help", repeat([EXE, "simulate", "--help"], opts.repeats))
        case(
            "argument error (simulate --runs 0)",
            repeat([EXE, "simulate", "--runs", "0"], opts.repeats, ok=(2,)),
        )
        sims = [
            wall([EXE, "simulate", "--runs", "1", "--out", str(tmp / f"s{k}")])
            for k in range(opts.repeats)
        ]
        case("simulate --runs 1", sims)

        demand = tmp / "demand"
        demand.mkdir()
        for k in range(opts.files):
            wall([EXE, "demand", "--seed", str(k), "--out", str(demand / f"d{k:03d}.csv")])
        t0 = time.perf_counter()
        for k in range(opts.files):
            wall(
                [
                    EXE,
                    "simulate",
                    "--demand",
                    str(demand / f"d{k:03d}.csv"),
                    "--runs",
                    "1",
                    "--out",
                    str(tmp / f"one{k}"),
                ]
            )
        single = time.perf_counter() - t0
        case(f"{opts.files} single-file calls (total)", [single])
        batch = wall(
            [EXE, "simulate", "--demand", str(demand / "*.csv"), "--out", str(tmp / "batch")]
        )
        case(f"one {opts.files}-file call", [batch])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    floor = rows[0]["median_s"]
    print(f"{'case':<40}{'median s':>10}{'min s':>10}{'− floor':>10}")
    for r in rows:
        print(
            f"{r['case']:<40}{r['median_s']:>10.3f}{r['min_s']:>10.3f}"
            f"{float(r['median_s']) - float(floor):>10.3f}"
        )
    print(
        f"the {opts.files}-file call is {single / batch:.1f}× faster than {opts.files} single calls"
    )
    if opts.csv:
        with opts.csv.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)


if __name__ == "__main__":
    main()
