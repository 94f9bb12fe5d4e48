"""Run folders: the one owner of every folder a command writes (``simulate``/``run``,
``experiment``, ``reproduce``, ``train``).

An :class:`OwnedFolder` is a folder named by ``--out`` that holds one *configuration file*
(the options that change results, never worker counts or batch sizes) and the files the
command derives from it. Opening one decides, before any work:

- an empty or new folder: the configuration file is written, the run starts (``new``);
- a folder holding the same configuration file, byte for byte: the run resumes from what
  was kept (``resume``, or ``complete`` when the kind knows the run finished);
- a folder holding another configuration of the same kind: refused, naming the first line
  that differs, unless ``--overwrite``, which deletes the kind's own files first;
- a folder holding other files and no configuration of this kind: refused, even with
  ``--overwrite`` (it is not a run folder of this kind, so nothing in it is ours to delete).

Every write is atomic (:func:`atomic_write_bytes`: temporary file, fsync, rename), so a kill
at any moment leaves each file old or new, never half. Tables that grow as work finishes are
an :class:`AppendJournal`: rows are appended and fsynced, then the new length is recorded
atomically; a reader cuts the file back to the recorded length, so rows whose record did not
land (a torn line, or whole rows of a task cut short) are never read as data.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from deconflict.errors import InputError

TMP_SUFFIX = ".tmp"
"""Suffix of a file being written (removed when a folder is opened)."""


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a kill leaves the old file or the new one, never half:
    a temporary file beside it, flushed to disk, renamed over it."""
    path = Path(path)
    tmp = path.with_name(path.name + TMP_SUFFIX)
    with tmp.open("wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def first_difference(old: str, new: str) -> str:
    """The first place where two configuration files differ: 'it has X, this run Y' for a
    changed line, 'it has X, this run has not' / 'this run has X in addition' for a line only
    one of them has (comment lines, starting with ``#``, are skipped)."""
    import difflib

    a = [line.strip() for line in old.splitlines() if not line.lstrip().startswith("#")]
    b = [line.strip() for line in new.splitlines() if not line.lstrip().startswith("#")]
    for tag, i1, _i2, j1, _j2 in difflib.SequenceMatcher(a=a, b=b, autojunk=False).get_opcodes():
        if tag == "replace":
            return f"it has `{a[i1]}`, this run `{b[j1]}`"
        if tag == "delete":
            return f"it has `{a[i1]}`, this run has not"
        if tag == "insert":
            return f"this run has `{b[j1]}` in addition"
    return "they differ in spacing only"


def resume_command(argv: Sequence[str] | None = None) -> str:
    """The command line that runs this command again (``deconflict ...``, shell-quoted)."""
    args = list(sys.argv[1:] if argv is None else argv)
    return shlex.join(["deconflict", *args])


class OwnedFolder:
    """A run folder of one kind; subclasses name the kind and its files.

    Attributes:
        path: The folder.
        state: ``new``, ``resume`` or ``complete``.
    """

    kind = "run"
    """What messages call a run of this kind (``simulate experiment``, ``training run``)."""
    config_name = "config.json"
    """The configuration file: its presence makes the folder a run folder of this kind."""
    run_files: tuple[str, ...] = ()
    """Files (besides the configuration) that ``--overwrite`` deletes."""
    run_globs: tuple[str, ...] = ()
    """Glob patterns of further files that ``--overwrite`` deletes."""
    run_dirs: tuple[str, ...] = ()
    """Sub-folders that ``--overwrite`` deletes."""
    option = "--out"
    """The option that named the folder (for messages)."""

    def __init__(self, path: Path, config_text: str, overwrite: bool = False) -> None:
        self.path = Path(path)
        self.config_text = config_text
        self.state = self._open(config_text, overwrite)

    # ---- opening ----------------------------------------------------------------------------
    def owns(self, old: str) -> bool:
        """Whether an existing configuration file is one of this kind (names can be shared)."""
        return True

    def is_complete(self) -> bool:
        """Whether the run in the folder finished (kinds that know; others resume)."""
        return False

    def different_hint(self) -> str:
        """Words added to the refusal of a different configuration (kinds that can extend)."""
        return ""

    def _open(self, text: str, overwrite: bool) -> str:
        path = self.path
        if path.exists() and not path.is_dir():
            raise InputError(f"{self.option} '{path}' is a file, not a folder")
        path.mkdir(parents=True, exist_ok=True)
        own = path / self.config_name
        first_write = own.with_name(own.name + TMP_SUFFIX)
        if [p.name for p in path.iterdir()] == [first_write.name]:
            first_write.unlink()  # a kill while the configuration was first written
        old = own.read_text(encoding="utf-8", errors="replace") if own.is_file() else None
        ours = old is not None and self.owns(old)
        if ours:
            for stale in path.rglob(f"*{TMP_SUFFIX}"):  # writes that a kill interrupted
                if stale.is_file():
                    stale.unlink()
        entries = [p.name for p in path.iterdir()]
        if overwrite and ours:
            self.clear()
            entries, old = [], None
        elif overwrite and entries:
            raise InputError(
                f"{self.option} '{path}' is not a run folder of a {self.kind} (no "
                f"{self.config_name} of one): --overwrite deletes only such run folders; choose "
                "an empty or new folder"
            )
        if not entries:
            atomic_write_text(own, text)
            return "new"
        if not ours:
            raise InputError(
                f"{self.option} '{path}' holds other files and no {self.config_name} of a "
                f"{self.kind}: it is not a run folder of one; choose an empty or new folder"
            )
        assert old is not None
        if old != text:
            raise InputError(
                f"{self.option} '{path}' holds a different {self.kind} "
                f"({first_difference(old, text)}): run it into another folder, or add "
                f"--overwrite to replace it{self.different_hint()}"
            )
        return "complete" if self.is_complete() else "resume"

    def clear(self) -> None:
        """Delete the files of this kind (and only those) from the folder."""
        for name in (self.config_name, *self.run_files):
            target = self.path / name
            if target.is_dir():
                shutil.rmtree(target)
            else:
                target.unlink(missing_ok=True)
        for pattern in self.run_globs:
            for old in self.path.glob(pattern):
                if old.is_file():
                    old.unlink()
        for name in self.run_dirs:
            shutil.rmtree(self.path / name, ignore_errors=True)

    # ---- writing ----------------------------------------------------------------------------
    def write_text(self, name: str, text: str) -> Path:
        """Write ``folder/name`` atomically; its path."""
        target = self.path / name
        target.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(target, text)
        return target

    def write_json(self, name: str, data: object) -> Path:
        """Write ``folder/name`` as indented JSON, atomically (the data must be plain JSON)."""
        return self.write_text(name, json.dumps(data, indent=2) + "\n")

    def interrupted(self, kept: str, command: str | None = None) -> str:
        """The line printed at Ctrl-C: what is kept, and the exact command that resumes."""
        return (
            f"interrupted: {kept} kept in {self.path}; resume with the same command: "
            f"{command or resume_command()}"
        )


class AppendJournal:
    """A table file that grows by whole records: append, fsync, then record the new length.

    ``<file>.journal`` holds the length of the file's committed part (written atomically
    after each append). Opening cuts the file back to it, so a record whose append was torn
    or whose length never landed is gone, to be written again. A file without a journal
    (written before journals) keeps its complete lines: a torn last line is cut.

    Raises:
        InputError: the file is shorter than its journal records (it was changed by hand).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.journal = self.path.with_name(self.path.name + ".journal")
        self._repair()

    def committed(self) -> int:
        """Bytes of the file that are whole records (after :meth:`_repair`, its size)."""
        return self.path.stat().st_size if self.path.exists() else 0

    def _recorded(self) -> int | None:
        if not self.journal.is_file():
            return None
        try:
            return int(json.loads(self.journal.read_text(encoding="utf-8"))["bytes"])
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(
                f"cannot read the journal of {self.path.name} ({exc}): the folder is damaged; "
                "rerun with --overwrite to start again",
                source=str(self.journal),
            ) from None

    def _repair(self) -> None:
        recorded = self._recorded()
        if not self.path.exists():
            if recorded:
                raise InputError(
                    f"{self.path.name} is missing but its journal records {recorded} bytes: the "
                    "folder is damaged; rerun with --overwrite to start again",
                    source=str(self.path),
                )
            return
        size = self.path.stat().st_size
        if recorded is None:  # before journals: keep the complete lines
            data = self.path.read_bytes()
            recorded = data.rfind(b"\n") + 1 if data and not data.endswith(b"\n") else size
        elif size < recorded:
            raise InputError(
                f"{self.path.name} holds {size} bytes but its journal records {recorded}: it was "
                "changed outside deconflict; rerun with --overwrite to start again",
                source=str(self.path),
            )
        if size > recorded:
            with self.path.open("r+b") as fh:
                fh.truncate(recorded)
        self._record(recorded)

    def _record(self, size: int) -> None:
        if self._recorded_quietly() != size:
            atomic_write_text(self.journal, json.dumps({"bytes": size}) + "\n")

    def _recorded_quietly(self) -> int | None:
        try:
            return self._recorded()
        except InputError:
            return None

    def append(self, data: bytes) -> None:
        """Append one whole record (one or more lines) and commit it."""
        with self.path.open("ab") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
            size = fh.tell()
        self._record(size)

    def remove(self) -> None:
        """Delete the file and its journal."""
        self.path.unlink(missing_ok=True)
        self.journal.unlink(missing_ok=True)
