"""Wall time of the one-command reproduction, serial against parallel in the same run.

    .venv/bin/python benchmarks/reproduce_wall.py            # --quick with 1 and 2 workers
    .venv/bin/python benchmarks/reproduce_wall.py --full     # also the full reproduction, 2 workers

Each invocation runs the real console script into a fresh temporary folder
(nothing reused), so start-up, worker spawn, every study, the figures and the
report are all inside the time. The goal is the full reproduction in under
10 minutes and ``--quick`` in under 2 minutes on a 2-core CPU.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed_reproduce(args: list[str]) -> float:
    """Seconds of one ``deconflict reproduce`` into a new temporary folder."""
    exe = Path(sys.executable).with_name("deconflict")
    out = Path(tempfile.mkdtemp(prefix="deconflict-bench-"))
    try:
        t0 = time.perf_counter()
        subprocess.run(
            [str(exe), "reproduce", "--out", str(out / "report"), *args],
            check=True,
            stdout=subprocess.DEVNULL,
            env={**os.environ, "COLUMNS": "100"},
        )
        wall = time.perf_counter() - t0
        if not (out / "report" / "report.md").is_file():
            raise RuntimeError("reproduce finished without report.md")
        return wall
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="also time the full reproduction")
    opts = parser.parse_args()
    print(f"{'reproduction':<28}{'workers':>8}{'wall s':>10}{'× serial':>10}")
    serial = timed_reproduce(["--quick", "--workers", "1"])
    print(f"{'--quick':<28}{1:>8}{serial:>10.1f}{1.0:>10.2f}")
    parallel = timed_reproduce(["--quick", "--workers", "2"])
    print(f"{'--quick':<28}{2:>8}{parallel:>10.1f}{serial / parallel:>10.2f}")
    if opts.full:
        full = timed_reproduce(["--workers", "2"])
        print(f"{'full (30 runs per config)':<28}{2:>8}{full:>10.1f}{'':>10}")


if __name__ == "__main__":
    main()
