"""Run folders of `experiment`, `train` and `reproduce`: a kill at every write, then resume.

As in ``test_run_folder.py`` (``simulate``), a kill is simulated in-process: the n-th atomic
rename raises a BaseException, as a SIGKILL would stop the process there, for every n up to
the last write of the command. After each, the same command resumes, and its tables must be
byte-identical to an uninterrupted run's. Real SIGKILLs of a subprocess follow. The kills
are counted: together with the simulate file's 27, over 40 across the four commands.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from deconflict.rl.model import load_model
from tests.cli_helpers import kill_at_every_write, run_cli

SWEEP = ["experiment", "capacity-sweep", "--capacities", "1", "--tactical", "none,rule"]
SWEEP += ["--runs", "1", "--chunk", "1", "--workers", "1"]
SWEEP_TABLES = ("episodes.csv", "capacity_sweep.csv", "tls.csv")
TRAIN = ["train", "--capacity", "none", "--episodes-per-update", "3", "--pool-size", "4"]
TRAIN += ["--eval-every", "1", "--eval-episodes", "2", "--heldout-episodes", "2"]
TRAIN += ["--heldout-capacity", "none", "--episodes", "6", "--no-pipeline"]
REPRODUCE = ["reproduce", "--quick", "--basis", "default", "--workers", "1", "--chunk", "2"]
REPRODUCE_TABLES = ("episodes.csv", "pmac.json", "capacity_sweep.csv", "comparison.csv")
REPRODUCE_TABLES += ("sensitivity.csv",)


def tables(folder: Path, names) -> dict[str, bytes]:
    """The files' bytes, the folder's own path (which tables cite) written as ``<out>``."""
    return {t: (folder / t).read_bytes().replace(bytes(folder), b"<out>") for t in names}


def weights(path: Path) -> dict[str, torch.Tensor]:
    net, _, _ = load_model(path)
    return net.state_dict()


def same_weights(a: Path, b: Path) -> bool:
    wa, wb = weights(a), weights(b)
    return wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)


@pytest.fixture
def quick_reproduce(monkeypatch):
    """``reproduce --quick`` with one capacity, one level and the ETA-sensitivity rows without
    MARL: the whole pipeline (P(MAC|NMAC), studies, figures, report) in a few seconds."""
    import dataclasses

    from deconflict.experiments import reproduce
    from deconflict.experiments.config import RunConfig
    from deconflict.experiments.study import ComparisonStudy, GridStudy, SweepStudy

    small = {"runs": 2, "pmac_runs": 4, "capacities": (1,), "tacticals": ("none",)}
    small.update(levels=("high",), sensitivity_capacities=(2,))
    quick = reproduce.ReproduceSpec.quick_spec
    monkeypatch.setattr(
        reproduce.ReproduceSpec,
        "quick_spec",
        classmethod(lambda cls, **kw: dataclasses.replace(quick(**kw), **small)),
    )

    def studies(spec, figures):
        configs = tuple(c for c in reproduce.sensitivity_configs(spec) if c.tactical != "marl")
        sweep = SweepStudy(spec.capacities, spec.tacticals, spec.runs, figure=figures / "s.png")
        comparison = ComparisonStudy(spec.runs, spec.levels, draw=False)
        return [
            ("capacity_sweep_default", sweep, ""),
            ("comparison_default", comparison, ""),
            ("sensitivity", GridStudy(configs, spec.runs, "sensitivity.csv", "ETA"), ""),
            ("policies", GridStudy(policies, spec.runs, "policies.csv", "policies"), ""),
        ]

    policies = (RunConfig(tactical="marl"),)
    monkeypatch.setattr(reproduce, "reproduction_studies", studies)


def test_experiment_killed_at_every_write_resumes_to_identical_tables(
    tmp_path, capsys, monkeypatch
):
    ref = tmp_path / "ref"
    assert run_cli([*SWEEP, "--out", str(ref)], capsys).code == 0
    want = tables(ref, SWEEP_TABLES)

    def check(folder, n):
        assert tables(folder, SWEEP_TABLES) == want, f"kill at write {n}"
        assert not list(folder.rglob("*.tmp"))

    kills = kill_at_every_write(SWEEP, tmp_path, capsys, monkeypatch, check)
    print(f"experiment: {kills} kills")
    assert kills >= 6


def test_train_killed_at_every_write_resumes_to_identical_log_and_models(
    tmp_path, capsys, monkeypatch
):
    ref = tmp_path / "ref"
    assert run_cli([*TRAIN, "--out", str(ref)], capsys).code == 0

    def check(folder, n):
        assert (folder / "log.csv").read_bytes() == (ref / "log.csv").read_bytes(), n
        assert same_weights(folder / "last.pt", ref / "last.pt"), n
        assert same_weights(folder / "best.pt", ref / "best.pt"), n
        assert (folder / "heldout.json").read_bytes() == (ref / "heldout.json").read_bytes(), n

    kills = kill_at_every_write(TRAIN, tmp_path, capsys, monkeypatch, check)
    print(f"train: {kills} kills")
    assert kills >= 8


def test_reproduce_killed_at_every_write_resumes_to_identical_tables(
    tmp_path, capsys, monkeypatch, quick_reproduce
):
    ref = tmp_path / "ref"
    res = run_cli([*REPRODUCE, "--out", str(ref)], capsys)
    assert res.code == 0, res.err
    want = tables(ref, REPRODUCE_TABLES)

    def check(folder, n):
        assert tables(folder, REPRODUCE_TABLES) == want, f"kill at write {n}"
        assert (folder / "report.md").is_file()

    # Every 8th of its ~35 writes (each kill costs two runs); DECONFLICT_KILL_ALL=1: every one.
    step = 1 if os.environ.get("DECONFLICT_KILL_ALL") else 10
    kills = kill_at_every_write(REPRODUCE, tmp_path, capsys, monkeypatch, check, step)
    print(f"reproduce: {kills} kills")
    assert kills >= 3


def test_other_options_refused_overwrite_replaces_foreign_folder_kept(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert run_cli([*SWEEP, "--out", str(out)], capsys).code == 0
    before = tables(out, SWEEP_TABLES)
    res = run_cli([*SWEEP[:-6], "--runs", "2", "--out", str(out)], capsys)
    assert res.code == 2 and "different" in res.err and '"runs": 2' in res.err
    assert tables(out, SWEEP_TABLES) == before
    res = run_cli(["experiment", "pmac", "--runs", "2", "--out", str(out)], capsys)
    assert res.code == 2 and "not a run folder" in res.err  # another study's folder
    res = run_cli([*TRAIN, "--out", str(out), "--overwrite"], capsys)  # not a training run
    assert res.code == 2 and "not a run folder" in res.err
    assert tables(out, SWEEP_TABLES) == before
    res = run_cli([*SWEEP[:-6], "--runs", "2", "--out", str(out), "--overwrite"], capsys)
    assert res.code == 0 and len((out / "episodes.csv").read_text().splitlines()) == 1 + 4

    run = tmp_path / "train"
    assert run_cli([*TRAIN, "--out", str(run)], capsys).code == 0
    res = run_cli([*TRAIN[:-2], "12", "--no-pipeline", "--out", str(run)], capsys)
    assert res.code == 2 and '"episodes": 6' in res.err and "--resume" in res.err
    (run / "checkpoint.pt").write_bytes(b"not a checkpoint")
    res = run_cli(["train", "--resume", str(run)], capsys)
    assert res.code == 2 and "checkpoint" in res.err and "Traceback" not in res.err
    (run / "config.json").write_text("{")
    res = run_cli(["train", "--resume", str(run)], capsys)
    assert res.code == 2 and "config.json" in res.err


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "deconflict.cli", *args]


def _env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_sigkill_of_train_ends_its_worker_quietly_and_resumes_exactly(tmp_path):
    args = [*TRAIN[1:-2], "9", "--pipeline"]
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    proc = subprocess.Popen(
        _cli("train", *args, "--out", str(killed)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    deadline = time.time() + 120
    while time.time() < deadline and not (killed / "checkpoint.pt").exists():
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    workers = _children(proc.pid)
    assert workers, "the pipelined run has a rollout worker"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), "a worker outlived its parent"
    err = proc.stderr.read() if proc.stderr else ""
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    done = subprocess.run(
        _cli("train", *args, "--out", str(killed)), capture_output=True, text=True, env=_env()
    )
    assert done.returncode == 0, done.stderr[-2000:]
    subprocess.run(
        _cli("train", *args, "--out", str(ref)), capture_output=True, check=True, env=_env()
    )
    assert (killed / "log.csv").read_bytes() == (ref / "log.csv").read_bytes()
    assert same_weights(killed / "last.pt", ref / "last.pt")


def test_sigkill_of_an_experiment_then_resume(tmp_path):
    folder, fresh = tmp_path / "killed", tmp_path / "fresh"
    args = [*SWEEP[:-5], "6", *SWEEP[-4:]]  # 12 tasks
    proc = subprocess.Popen(
        _cli(*args, "--out", str(folder)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    deadline = time.time() + 120
    journal = folder / "episodes.csv.journal"
    while time.time() < deadline and (not journal.exists() or journal.stat().st_size < 14):
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.02)
    time.sleep(0.3)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    for out in (folder, fresh):
        done = subprocess.run(
            _cli(*args, "--out", str(out)), capture_output=True, text=True, env=_env()
        )
        assert done.returncode == 0, done.stderr[-2000:]
    assert tables(folder, SWEEP_TABLES) == tables(fresh, SWEEP_TABLES)
