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
from deconflict.experiments.montecarlo import BatchOutput
from deconflict.folders import OwnedFolder, atomic_write_bytes, atomic_write_text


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
    """Write ``data`` as indented JSON (NaN written as null), atomically."""
    text = json.dumps(to_jsonable(data), indent=2, sort_keys=False)
    atomic_write_text(path, text + "\n")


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


TABLES = ("flights", "events", "episodes")
"""The tables of a run folder, one CSV each."""
RUN_FILES = ("experiment.toml", "config.json", "manifest.json", "summary.json") + tuple(
    f"{t}.csv" for t in TABLES
)
"""Files a run folder may hold (besides ``parts/`` and ``trajectories_*.npz``)."""


class RunFolder(OwnedFolder):
    """The ``simulate`` / ``run`` folder (an :class:`~deconflict.folders.OwnedFolder` whose
    configuration is ``experiment.toml``): it writes every finished batch atomically and
    assembles the tables.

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

    kind = "experiment"
    config_name = "experiment.toml"
    run_files = RUN_FILES[1:]
    run_globs = ("trajectories_*.npz",)
    run_dirs = ("parts",)

    def __init__(self, path: Path, experiment_toml: str, overwrite: bool = False) -> None:
        self.parts = Path(path) / "parts"
        super().__init__(path, experiment_toml, overwrite)

    def is_complete(self) -> bool:
        return (self.path / "summary.json").is_file()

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
        write_json(self.path / "summary.json", summary)
        shutil.rmtree(self.parts, ignore_errors=True)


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


def write_table(path: Path, table: pd.DataFrame) -> None:
    """A results table as CSV, atomically (a kill leaves the old table or the new one)."""
    atomic_write_text(Path(path), table.to_csv(index=False))


def save_figure(fig: Any, path: Path, dpi: int = 120) -> None:
    """A matplotlib figure as PNG, atomically."""
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    atomic_write_bytes(Path(path), buffer.getvalue())


STUDY_FILES = (
    "manifest.json",
    "episodes.csv",
    "episodes.csv.journal",
    "episodes.models.json",
    "failures.json",
    "p_mac.json",
    "pmac.json",
    "pmac_paper.json",
    "capacity_sweep.csv",
    "tls.csv",
    "capacity_sweep.png",
    "comparison.csv",
    "comparison_summary.csv",
    "comparison.png",
    "marl_policies.csv",
    "marl_spread.csv",
    "sensitivity.csv",
    "dcb_paper_eta.csv",
    "policies.csv",
    "reproduce.json",
    "report.md",
    "speed_curves.png",
    "study.toml",
)
"""Files that the studies of ``experiment`` and ``reproduce`` write into their folder."""


class StudyFolder(OwnedFolder):
    """The folder of one ``experiment <study>`` or of ``reproduce``: an
    :class:`~deconflict.folders.OwnedFolder` whose configuration is ``<study>.config.json``
    (the options that change results: never ``--workers``, ``--backend`` or ``--chunk``).

    The episodes go to ``episodes.csv``, an append journal
    (:class:`~deconflict.experiments.store.EpisodeStore`), one record per finished task; the
    results tables and figures are rewritten (atomically) from it on every run, so a resumed
    or repeated run gives the same bytes as an uninterrupted one.
    """

    run_files = STUDY_FILES
    # the recordings of ``experiment speed-curves`` are ``rule``, ``rule-paper``, ``marl`` (the
    # names of speed.SPEED_METHODS, which imports this module: a test keeps the two equal)
    run_dirs = ("paper_basis", "figures", "speed", "rule", "rule-paper", "marl")

    def __init__(
        self, path: Path, study: str, params: dict[str, Any], overwrite: bool = False
    ) -> None:
        self.study = study
        self.kind = "reproduction" if study == "reproduce" else f"`experiment {study}` study"
        self.config_name = f"{study}.config.json"
        text = json.dumps(to_jsonable(params), indent=2) + "\n"
        super().__init__(path, text, overwrite)
        if self.state == "new":
            write_json(self.path / "manifest.json", manifest(params.get("seed")))

    def kept_runs(self) -> int:
        """Episode rows committed to ``episodes.csv`` so far."""
        path = self.path / "episodes.csv"
        if not path.is_file():
            return 0
        with path.open("rb") as fh:
            return max(sum(1 for _ in fh) - 1, 0)
