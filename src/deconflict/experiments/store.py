"""``episodes.csv`` of a study: the result store that the grid runner
(:func:`~deconflict.experiments.runner.run_grid`) appends to and resumes from.

One row per (configuration, run), appended through an
:class:`~deconflict.folders.AppendJournal` as each task finishes; a side file records which
policy file flew the MARL rows, so that rows of two different policies are never mixed.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import pandas as pd

from deconflict.errors import InputError
from deconflict.folders import AppendJournal, atomic_write_text


class EpisodeStore:
    """``episodes.csv`` of a study: one row per (configuration, run), appended as tasks finish."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        # Rows go through a journal: a task's rows count once all of them, and the recorded
        # length, are on disk; a kill before that leaves them (whole or torn) to be cut off
        # here and computed again, never read as data nor appended twice.
        self.journal = AppendJournal(self.path)

    def load(self) -> pd.DataFrame:
        """All rows written so far (empty frame before the first)."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            return pd.DataFrame()
        try:
            return pd.read_csv(self.path, keep_default_na=True)
        except (pd.errors.ParserError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read results: {exc}", source=str(self.path)) from exc

    def done(self, seed: int) -> set[tuple[str, int]]:
        """(configuration key, run) of every row written with root seed ``seed``."""
        table = self.load()
        if table.empty:
            return set()
        for col in ("config", "run", "root_seed"):
            if col not in table.columns:
                raise InputError(
                    f"not a results table of `deconflict experiment`: no column '{col}'",
                    source=str(self.path),
                )
        table = table[table["root_seed"] == seed]
        return set(zip(table["config"].astype(str), table["run"].astype(int), strict=True))

    @property
    def models_path(self) -> Path:
        """Side file: SHA-256 of the policy file behind each ``model`` value of the MARL rows."""
        return self.path.with_name(f"{self.path.stem}.models.json")

    def check_models(self, current: dict[str, str]) -> None:
        """Refuse to mix MARL rows flown by different policy files, then record ``current``.

        ``current`` maps each ``model`` value (``default`` for the shipped default) to the
        SHA-256 of the file it names now. Rows are matched by configuration key, which names
        the model but not its contents: a retrained or updated policy under the same name or
        path would otherwise be resumed into the old policy's rows without a word.
        """
        if not current:
            return
        known: dict[str, str] = {}
        if self.models_path.exists():
            try:
                known = dict(json.loads(self.models_path.read_text()))
            except (ValueError, TypeError) as exc:
                raise InputError(f"cannot read: {exc}", source=str(self.models_path)) from exc
        table = self.load()
        flown: set[str] = set()
        if not table.empty and {"tactical", "model"} <= set(table.columns):
            marl = table.loc[table["tactical"] == "marl", "model"]
            flown = {"default" if pd.isna(m) else str(m) for m in marl}
        for ref, sha in current.items():
            if ref in flown and known.get(ref) != sha:
                then = f"sha256 {known[ref][:12]}…" if ref in known else "an unrecorded file"
                raise InputError(
                    f"its MARL rows for model '{ref}' were flown by another policy file "
                    f"({then}; now sha256 {sha[:12]}…), so they cannot be resumed: write to a "
                    "new --out folder, or delete the file to recompute everything",
                    source=str(self.path),
                )
        known.update(current)
        self.models_path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.models_path, json.dumps(known, indent=2, sort_keys=True) + "\n")

    def append(self, rows: pd.DataFrame) -> None:
        """Append a task's rows as one record of the journal (fsynced, then committed)."""
        buffer = io.StringIO()
        rows.to_csv(buffer, header=self.journal.committed() == 0, index=False)
        self.journal.append(buffer.getvalue().encode("utf-8"))
