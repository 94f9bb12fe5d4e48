"""Resolving ``--model``: shipped names, files, and folders that happen to share a name."""

from __future__ import annotations

from deconflict.rl.inference import resolve_model, shipped_model_path


def test_a_folder_named_like_a_shipped_policy_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "marl-c10").mkdir()  # e.g. a training run folder, runs/ aside
    assert resolve_model("marl-c10") == shipped_model_path("marl-c10")
    (tmp_path / "mine.pt").write_bytes(b"")
    assert resolve_model("mine.pt").resolve() == (tmp_path / "mine.pt").resolve()


def test_a_policy_runs_only_at_the_timing_and_range_it_was_trained_at(tmp_path, capsys):
    from deconflict.rl.model import load_model
    from tests.cli_helpers import run_cli

    _, spec, _ = load_model(shipped_model_path())
    assert (spec.decision_interval_s, spec.dt_s, spec.range_m) == (5.0, 1.0, 1500.0)
    for extra, named in (
        (["--decision-interval", "10"], "--decision-interval 5"),
        (["--obs-range", "1000"], "--obs-range 1500"),
    ):
        res = run_cli(
            ["simulate", "--runs", "1", "--tactical", "marl", *extra, "--out", str(tmp_path / "r")],
            capsys,
        )
        assert res.code == 2 and named in res.err, res.err
