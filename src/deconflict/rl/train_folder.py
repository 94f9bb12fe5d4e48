"""The run folder of ``deconflict train``: its configuration, its logs, its atomic writes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.folders import OwnedFolder, atomic_write_text

TIMING_COLUMNS = ("rollout_s", "wall_s", "episodes_per_s", "decisions_per_s")
"""Log fields that measure the machine, not the run: kept out of ``log.csv`` (in
``timing.csv``), so that a resumed run's log is byte-identical to an uninterrupted one's."""


def config_text(train: dict[str, Any], tables: dict[str, Any] | None = None) -> str:
    """``config.json`` of a run whose :meth:`TrainConfig.to_json` is ``train`` and whose
    :meth:`TrainConfig.table_sets` is ``tables`` (the seed sets, recorded for the reader)."""
    data: dict[str, Any] = {"train": train}
    if tables is not None:
        data["tables"] = tables
    return json.dumps(data, indent=2) + "\n"


class TrainFolder(OwnedFolder):
    """A training run folder: ``config.json`` (the :class:`~deconflict.rl.train.TrainConfig`
    and its table seed sets), ``manifest.json``, ``log.csv`` and ``timing.csv`` (one row per
    update), ``checkpoint.pt``, ``last.pt``, ``best.pt`` and ``heldout.json`` (``best.pt`` on
    the held-out tables). Every file is replaced atomically; the checkpoint is written last in
    an update, so a kill leaves the checkpoint of a finished update and at most one update's
    rows or models ahead of it, which a resume drops or writes again identically."""

    kind = "training run"
    config_name = "config.json"
    run_files = (
        "manifest.json",
        "log.csv",
        "timing.csv",
        "checkpoint.pt",
        "last.pt",
        "best.pt",
        "heldout.json",
        "train.toml",
        "episodes.csv",
        "eval.csv",
    )

    def owns(self, old: str) -> bool:
        """A ``config.json`` with a ``train`` table (``simulate`` writes one of its own)."""
        try:
            return isinstance(json.loads(old).get("train"), dict)
        except (ValueError, AttributeError):
            return False

    def different_hint(self) -> str:
        return f"; `deconflict train --resume {self.path} --episodes N` continues it to N episodes"


class CsvLog:
    """A CSV written whole (atomically) after each added row, so a kill leaves it whole;
    rows already on disk keep their exact bytes."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.lines: list[str] = []

    def load(self, below_update: int) -> None:
        """Keep the header and the rows of updates before ``below_update`` (the rest were
        written past the last checkpoint, and will be written again)."""
        self.lines = []
        if not self.path.is_file():
            return
        text = self.path.read_text(encoding="utf-8").splitlines(keepends=True)
        if not text:
            return
        self.lines = [text[0]]
        for line in text[1:]:
            first = line.split(",", 1)[0]
            if line.endswith("\n") and first.isdigit() and int(first) < below_update:
                self.lines.append(line)
        atomic_write_text(self.path, "".join(self.lines))

    def add(self, row: dict[str, Any]) -> None:
        """Append ``row`` (its keys the columns; the first row sets the header)."""
        self.add_rows([row])

    def add_rows(self, rows: list[dict[str, Any]]) -> None:
        """Append ``rows`` (the same keys each; the first row ever sets the header)."""
        header, *lines = pd.DataFrame(rows).to_csv(index=False).splitlines(keepends=True)
        if not self.lines:
            self.lines = [header]
        self.lines.extend(lines)
        atomic_write_text(self.path, "".join(self.lines))
