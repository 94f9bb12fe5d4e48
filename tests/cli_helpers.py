"""Run the real console-script entry point in-process, as a user would from a shell."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import pytest

from deconflict.cli import main


@dataclass
class CliResult:
    code: int
    out: str
    err: str


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> CliResult:
    """Call ``deconflict ARGS`` through :func:`deconflict.cli.main`; return exit code and output."""
    saved = sys.argv
    sys.argv = ["deconflict", *args]
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = int(exc.code or 0)
    finally:
        sys.argv = saved
    captured = capsys.readouterr()
    return CliResult(code, captured.out, captured.err)


class KilledAtWrite(BaseException):
    """Stands for a kill at a write: not an Exception, so no handler in the code catches it."""


def kill_at_every_write(args, tmp_path, capsys, monkeypatch, check, step: int = 1) -> int:
    """Run ``args`` into a new folder killed at its n-th rename, for n = 1, 1 + step, ...
    until it finishes untouched; after each kill, resume it and ``check(folder)``. Returns
    the kills."""
    real = os.replace
    killed_at: list[int] = []
    for n in range(1, 400, step):
        folder = tmp_path / f"k{n}"
        calls = {"n": 0}

        def replace(src, dst, n=n, calls=calls):
            calls["n"] += 1
            if calls["n"] == n:
                raise KilledAtWrite
            real(src, dst)

        monkeypatch.setattr(os, "replace", replace)
        try:
            res = run_cli([*args, "--out", str(folder)], capsys)
        except KilledAtWrite:
            res = None
        finally:
            monkeypatch.setattr(os, "replace", real)
        if res is not None:  # n is past the last write: the run finished untouched
            assert res.code == 0, res.err
            return len(killed_at)
        killed_at.append(n)
        res = run_cli([*args, "--out", str(folder)], capsys)
        assert res.code == 0, (n, res.err)
        check(folder, n)
    raise AssertionError("the command never finished")
