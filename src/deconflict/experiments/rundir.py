"""Run directories: resolved config, manifest, tables written as batches finish."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import deconflict
from deconflict.errors import InputError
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
    save_trajectories(run_dir, batch)


def save_trajectories(run_dir: Path, batch: BatchOutput) -> None:
    """``trajectories_<first episode>.npz`` of a batch that recorded them (atomically)."""
    if batch.result is None or batch.result.trajectories is None:
        return
    tr = batch.result.trajectories
    path = run_dir / f"trajectories_{batch.first_episode:06d}.npz"
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        np.savez_compressed(
            fh,
            t_s=tr.t_s,
            xy_m=tr.xy_m,
            speed_mps=tr.speed_mps,
            first_episode=batch.first_episode,
        )
    os.replace(tmp, path)


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a kill leaves the old file or the new one, never half."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


TABLES = ("flights", "events", "episodes")
"""The tables of a run folder, one CSV each."""
RUN_FILES = ("experiment.toml", "config.json", "manifest.json", "summary.json") + tuple(
    f"{t}.csv" for t in TABLES
)
"""Files a run folder may hold (besides ``parts/`` and ``trajectories_*.npz``)."""


class RunFolder:
    """The one owner of a ``simulate`` / ``run`` folder: it decides whether a folder is new,
    resumed or complete, writes every finished batch atomically, and assembles the tables.

    - A batch is written as ``parts/<first episode>.{flights,events,episodes}.csv``, each
      renamed into place, then ``parts/<first episode>.json``, the mark that the batch is
      whole. A kill at any moment leaves whole batches and at most one partial one, which is
      ignored.
    - The tables ``flights.csv``, ``events.csv``, ``episodes.csv`` and ``summary.json`` are
      written (atomically) when the run ends, from the parts, which are then removed.
    - Opening a folder that holds ``experiment.toml``: the same experiment resumes (whole
      batches are read back, not simulated again) or, when finished, is reported as complete;
      a different experiment is refused, naming the first difference. ``overwrite`` deletes
      the folder's run files first. A folder with other files and no ``experiment.toml`` is
      refused.
    """

    def __init__(self, path: Path, experiment_toml: str, overwrite: bool = False) -> None:
        self.path = Path(path)
        self.parts = self.path / "parts"
        self.state = self._open(experiment_toml, overwrite)

    def _open(self, toml: str, overwrite: bool) -> str:
        path = self.path
        if path.exists() and not path.is_dir():
            raise InputError(f"--out '{path}' is a file, not a folder")
        path.mkdir(parents=True, exist_ok=True)
        own = path / "experiment.toml"
        for stale in path.glob("*.tmp"):  # a write that a kill interrupted
            stale.unlink()
        entries = [p.name for p in path.iterdir()]
        if overwrite and own.is_file():
            self.clear()
            entries = []
        elif overwrite and entries:
            raise InputError(
                f"--out '{path}' is not a run folder (no experiment.toml): --overwrite deletes "
                "only run folders; choose an empty or new folder"
            )
        if not entries:
            atomic_write_text(own, toml)
            return "new"
        if not own.is_file():
            raise InputError(
                f"--out '{path}' holds other files and no experiment.toml: it is not a run "
                "folder; choose an empty or new folder"
            )
        old = own.read_text(encoding="utf-8")
        if old != toml:
            raise InputError(
                f"--out '{path}' holds a different experiment ({_first_difference(old, toml)}): "
                "run it into another folder, or add --overwrite to replace it"
            )
        return "complete" if (path / "summary.json").is_file() else "resume"

    def clear(self) -> None:
        """Delete the run files (and only those) of the folder."""
        for name in RUN_FILES:
            (self.path / name).unlink(missing_ok=True)
        for old in self.path.glob("trajectories_*.npz"):
            old.unlink()
        shutil.rmtree(self.parts, ignore_errors=True)

    def kept_batches(self) -> list[int]:
        """First episodes of the whole batches kept so far."""
        if not self.parts.is_dir():
            return []
        return sorted(int(p.stem) for p in self.parts.glob("*.json") if p.stem.isdigit())

    def kept_runs(self) -> int:
        """Episodes kept in whole batches."""
        total = 0
        for first in self.kept_batches():
            meta = json.loads((self.parts / f"{first:06d}.json").read_text(encoding="utf-8"))
            total += int(meta["episodes"])
        return total

    def cached(self, first: int, n: int) -> BatchOutput | None:
        """The kept batch starting at episode ``first`` (None if it is not whole)."""
        meta_path = self.parts / f"{first:06d}.json"
        if not meta_path.is_file():
            return None
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
        if int(meta["episodes"]) != n:
            return None
        tables = [
            pd.read_csv(self.parts / f"{first:06d}.{t}.csv", keep_default_na=False, na_values=[""])
            for t in TABLES
        ]
        flights, events, episodes = tables
        return BatchOutput(
            first, None, flights, events, episodes, int(meta["airborne_steps"]), cached=True
        )

    def save(self, batch: BatchOutput) -> None:
        """Write a finished batch (a batch read back is already there)."""
        if batch.cached:
            return
        self.parts.mkdir(exist_ok=True)
        stem = f"{batch.first_episode:06d}"
        for name, table in zip(TABLES, (batch.flights, batch.events, batch.episodes), strict=True):
            atomic_write_text(self.parts / f"{stem}.{name}.csv", table.to_csv(index=False))
        save_trajectories(self.path, batch)
        mark = {"episodes": len(batch.episodes), "airborne_steps": batch.airborne_steps}
        atomic_write_text(self.parts / f"{stem}.json", json.dumps(mark) + "\n")

    def finish(self, summary: dict[str, Any]) -> None:
        """Assemble the tables from the parts, write ``summary.json``, remove the parts."""
        firsts = self.kept_batches()
        for name in TABLES:
            chunks = []
            for k, first in enumerate(firsts):
                text = (self.parts / f"{first:06d}.{name}.csv").read_text(encoding="utf-8")
                chunks.append(text if k == 0 else text.split("\n", 1)[1])
            atomic_write_text(self.path / f"{name}.csv", "".join(chunks))
        tmp = self.path / "summary.json.tmp"
        write_json(tmp, summary)
        os.replace(tmp, self.path / "summary.json")
        shutil.rmtree(self.parts, ignore_errors=True)


def _first_difference(old: str, new: str) -> str:
    """The first line in which two experiment files differ, as 'was X, now Y'."""
    a = [line for line in old.splitlines() if not line.startswith("#")]
    b = [line for line in new.splitlines() if not line.startswith("#")]
    for x, y in zip(a, b, strict=False):
        if x != y:
            return f"it has `{x}`, this run `{y}`"
    return "the files differ in length"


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
