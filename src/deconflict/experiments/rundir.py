"""Run directories: resolved config, manifest, tables written as batches finish."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import deconflict
from deconflict.experiments.montecarlo import BatchOutput


def file_sha256(path: Path) -> str:
    """SHA-256 of a file (a policy evaluated, for the record)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def git_sha() -> str | None:
    """The git commit of the checkout the package runs from (None if not a git checkout)."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
            cwd=Path(deconflict.__file__).resolve().parent,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def new_run_dir(root: str | Path, experiment: str, out: str | Path | None = None) -> Path:
    """Create ``out`` or ``root/experiment/<UTC timestamp>`` (made unique) and return it."""
    if out is not None:
        path = Path(out)
    else:
        stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
        path = Path(root) / experiment / stamp
        k = 1
        while path.exists():
            path = Path(root) / experiment / f"{stamp}-{k}"
            k += 1
    path.mkdir(parents=True, exist_ok=True)
    return path


def manifest(seed: int | None, argv: list[str] | None = None) -> dict[str, Any]:
    """Provenance of a run: package and library versions, git SHA, seed, command line, time."""
    return {
        "package": "deconflict",
        "version": deconflict.__version__,
        "git_sha": git_sha(),
        "seed": seed,
        "command": argv if argv is not None else sys.argv,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pandas": pd.__version__,
        "platform": platform.platform(),
    }


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as indented JSON (NaN written as null)."""
    text = json.dumps(to_jsonable(data), indent=2, sort_keys=False)
    path.write_text(text + "\n", encoding="utf-8")


def append_csv(path: Path, table: pd.DataFrame) -> None:
    """Append rows to a CSV, writing the header only when the file is new."""
    table.to_csv(path, mode="a", header=not path.exists(), index=False)


def save_batch(run_dir: Path, batch: BatchOutput) -> None:
    """Append a batch's flights, events and episodes; write its trajectories if recorded."""
    append_csv(run_dir / "flights.csv", batch.flights)
    append_csv(run_dir / "events.csv", batch.events)
    append_csv(run_dir / "episodes.csv", batch.episodes)
    if batch.result.trajectories is not None:
        tr = batch.result.trajectories
        np.savez_compressed(
            run_dir / f"trajectories_{batch.first_episode:06d}.npz",
            t_s=tr.t_s,
            xy_m=tr.xy_m,
            speed_mps=tr.speed_mps,
            first_episode=batch.first_episode,
        )


def to_jsonable(value: Any) -> Any:
    """Plain JSON types from numpy scalars, paths and tuples; NaN and inf become None."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, float | np.floating):
        return None if not np.isfinite(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, Path):
        return str(value)
    return value
