"""Run folders of `simulate`: resume, refuse, --overwrite, and a kill at every write.

A kill is simulated in-process: the n-th atomic rename of the run folder raises a
BaseException (as a SIGKILL would stop the process there), for every n up to the last write.
After each, the same command resumes, and its tables must be byte-identical to those of an
uninterrupted run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from tests.cli_helpers import kill_at_every_write, run_cli

ARGS = ["simulate", "--runs", "10", "--batch-size", "2", "--seed", "5", "--json"]
TABLES = ("flights.csv", "events.csv", "episodes.csv")


def tables(folder):
    return {t: (folder / t).read_bytes() for t in TABLES}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ref") / "run"

    from deconflict.cli import main  # capsys is function-scoped: call the entry point

    try:
        main([*ARGS, "--out", str(folder)])
    except SystemExit as exc:
        assert not exc.code
    return folder


def test_a_kill_at_every_write_resumes_to_identical_tables(
    reference, tmp_path, capsys, monkeypatch
):
    capsys.readouterr()

    def check(folder, n):  # the resumed folder holds the same bytes as the uninterrupted one
        assert tables(folder) == tables(reference), f"kill at write {n}"
        assert not (folder / "parts").exists()
        assert json.loads((folder / "summary.json").read_text())["runs"] == 10

    kills = kill_at_every_write(ARGS, tmp_path, capsys, monkeypatch, check)
    print(f"simulate: {kills} kills")
    assert kills >= 20


def test_rerun_is_complete_other_experiment_refused_overwrite_replaces(reference, tmp_path, capsys):
    res = run_cli([*ARGS, "--out", str(reference)], capsys)
    assert res.code == 0 and json.loads(res.out)["runs"] == 10  # complete: kept summary
    before = tables(reference)
    res = run_cli([*ARGS[:-1], "--tactical", "rule", "--out", str(reference)], capsys)
    assert res.code == 2 and "different experiment" in res.err and "--overwrite" in res.err
    assert tables(reference) == before  # nothing appended or mixed
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("keep me")
    res = run_cli([*ARGS, "--out", str(other)], capsys)
    assert res.code == 2 and "not a run folder" in res.err
    res = run_cli([*ARGS, "--out", str(other), "--overwrite"], capsys)
    assert res.code == 2 and (other / "mine.txt").read_text() == "keep me"
    copy = tmp_path / "copy"
    res = run_cli([*ARGS, "--out", str(copy)], capsys)
    res = run_cli([*ARGS[:-1], "--runs", "4", "--json", "--out", str(copy), "--overwrite"], capsys)
    assert res.code == 0 and json.loads(res.out)["runs"] == 4


def test_sigkill_of_a_real_process_then_resume(reference, tmp_path):
    folder = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "deconflict.cli",
        *ARGS[:2],
        "200",
        *ARGS[3:],
        "--out",
        str(folder),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((folder / "parts").glob("*.json"))) < 3:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (folder / "summary.json").exists()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    fresh = tmp_path / "fresh"
    subprocess.run([*cmd[:-1], str(fresh)], capture_output=True, check=True, timeout=300)
    assert tables(folder) == tables(fresh)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('{\n"a": 1,\n"b": 2\n}', '{\n"a": 1,\n"b": 3\n}', 'it has `"b": 2`, this run `"b": 3`'),
        # a key only the folder has: named, not the next line of the other file
        (
            '{\n"city": true,\n"quick": true\n}',
            '{\n"quick": true\n}',
            '`"city": true,`, this run has not',
        ),
        (
            '{\n"quick": true\n}',
            '{\n"city": true,\n"quick": true\n}',
            'this run has `"city": true,` in addition',
        ),
        ("# made at 10:00\nx = 1\n", "# made at 11:00\nx = 1 \n", "they differ in spacing only"),
    ],
)
def test_refusal_names_the_first_difference(old, new, message):
    from deconflict.folders import first_difference

    assert message in first_difference(old, new)
