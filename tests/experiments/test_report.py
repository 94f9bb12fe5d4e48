"""A tiny reproduction end to end: every study, its files, and report.md built from them."""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import subprocess
import sys

import pandas as pd
import pytest

from deconflict.errors import InputError
from deconflict.experiments.report import REQUIRED, build_report
from deconflict.experiments.reproduce import ReproduceSpec, run_reproduction
from deconflict.experiments.runner import EpisodeStore, SerialBackend
from deconflict.experiments.studies import StudyContext
from tests.cli_helpers import run_cli

SPEC = ReproduceSpec(
    runs=2,
    pmac_runs=10,
    capacities=(1, 4, 7),
    tacticals=("none", "rule", "marl"),
    sensitivity_capacities=(4,),
    frontier_capacities=(4,),
    frontier_spacings_s=(15.0,),
    frontier_distances_m=(300.0,),
    frontier_levels=("high",),
    frontier_tacticals=("none",),
    quick=True,
)

HEADINGS = (
    "Findings at a glance",
    "Strategic frontier",
    "shipped policies",
    "P(MAC | NMAC)",
    "Method comparison",
    "Capacity sweep",
    "encounter convention",
    "Where and why",
)


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    ctx = StudyContext(EpisodeStore(folder / "episodes.csv"), SerialBackend(), seed=0, chunk=2)
    meta = run_reproduction(ctx, SPEC, folder)
    return folder, ctx, meta


def test_reproduction_writes_every_result(reproduction):
    folder, ctx, meta = reproduction
    assert ctx.failures == [] and meta["failed_tasks"] == 0
    for name in REQUIRED:
        assert (folder / name).is_file(), name
    # Studies share configurations, simulated once: at high demand the comparison's
    # "no intervention" is P(MAC|NMAC)'s, its DCB C=1, rule+DCB C=4 and MARL+DCB C=7 are
    # points of the sweep, and so are the sensitivity study's three geometric-ETA rows; the
    # default policy's rows of the policy study are the comparison's MARL and sweep points
    # C = 4 and 7 (C = 10 is not in this sweep). On the paper basis (follower deleted) the
    # comparison's no intervention is the paper-settings P(MAC|NMAC)'s and its three DCB rows
    # are points of that basis' sweep; the DCB study with the authors' ETAs shares its
    # high-demand C = 4 with the sensitivity study. The MARL spread over the shipped policies
    # shares the default policy's two MARL rows at every level with each basis' comparison
    # (2 × 3 per basis), and the policy study's no-DCB and C = 7 rows of the other policies
    # (2 each) with the default-basis spread.
    from deconflict.rl.inference import SHIPPED_MODELS

    episodes = pd.read_csv(folder / "episodes.csv")
    assert not episodes.duplicated(["config", "run", "root_seed"]).any()
    spread = 2 * 2 * len(SPEC.levels) + 2 * (len(SHIPPED_MODELS) - 1)
    # The frontier's DCB C = 4 without a tactical method or uncertainty is a sweep point.
    assert meta["reused_runs"] == ((1 + 3 + 3 + 3) + (1 + 3) + 1 + spread + 1) * SPEC.runs
    assert meta["computed_runs"] == len(episodes)
    sweep = pd.read_csv(folder / "capacity_sweep.csv")
    assert len(sweep) == len(SPEC.capacities) * len(SPEC.tacticals)
    assert set(sweep["runs"]) == {SPEC.runs}
    comparison = pd.read_csv(folder / "comparison_summary.csv")
    assert len(comparison) == 6 * len(SPEC.levels)
    for sub in (folder, folder / "paper_basis"):
        spread = pd.read_csv(sub / "marl_spread.csv")
        assert len(spread) == 2 * len(SPEC.levels)
        assert set(spread["policies"]) == {len(SHIPPED_MODELS)}
        assert (spread["mac_est_per_100k_fh_min"] <= spread["mac_est_per_100k_fh_median"]).all()
        assert (spread["mac_est_per_100k_fh_median"] <= spread["mac_est_per_100k_fh_max"]).all()
        assert (
            spread[["tls_meets", "tls_fails", "tls_undecided"]].sum(axis=1) == len(SHIPPED_MODELS)
        ).all()
    assert json.loads((folder / "reproduce.json").read_text())["spec"]["runs"] == SPEC.runs
    # the report needs the training of every shipped policy without loading it (no torch)
    policies = meta["shipped_policies"]
    assert [p["name"] for p in policies] == list(SHIPPED_MODELS)
    assert {k: policies[0][k] for k in meta["model_training"]} == meta["model_training"]
    assert (
        json.loads((folder / "episodes.models.json").read_text())["default"]
        == (policies[0]["sha256"])
    )


def test_report_builds_with_every_section_and_figure(reproduction):
    folder, _, _ = reproduction
    path = build_report(folder)
    assert path == folder / "report.md"
    text = path.read_text(encoding="utf-8")
    for heading in HEADINGS:
        assert re.search(rf"^## .*{re.escape(heading)}", text, re.MULTILINE), heading
    figures = re.findall(r"\]\((figures/[^)]+\.png)\)", text)
    assert len(figures) >= 5
    for figure in figures:
        assert (folder / figure).is_file(), figure
    assert not re.search(r"\bnan\b", text, re.IGNORECASE)
    assert "Quick run" in text
    assert "### MARL rows over every shipped policy" in text
    assert "| `marl-c10-s2` |" in text  # the per-policy table names every shipped policy
    assert "| `marl-city` | dfw-city-v1 no DCB (od days) from marl-c7, delay term" in text
    assert "City scale" not in text and "## 8. Figures" in text  # no city study asked for


NO_TORCH_PROBE = """
import json, sys
from deconflict.cli import main
try:
    main(["reproduce", "--out", sys.argv[1], "--report-only"])
except SystemExit as exc:
    assert not exc.code, exc.code
print("PROBE" + json.dumps(sorted({m.split(".")[0] for m in sys.modules})))
"""


def test_report_only_loads_no_model(reproduction, tmp_path):
    # `reproduce --report-only` reads the policies' training from reproduce.json: no model
    # file is loaded, so torch is never imported (a fresh interpreter's sys.modules).
    folder, _, _ = reproduction
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    (copy / "report.md").unlink(missing_ok=True)
    out = subprocess.run(
        [sys.executable, "-c", NO_TORCH_PROBE, str(copy)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    line = [x for x in out.stdout.splitlines() if x.startswith("PROBE")]
    assert line, (out.stdout, out.stderr)
    assert "torch" not in json.loads(line[-1][len("PROBE") :])
    text = (copy / "report.md").read_text(encoding="utf-8")
    # the shipped policies' training, from reproduce.json
    assert "| `marl-c10` | heuristic C = 10, paper's reward |" in text
    assert "| `marl-c7` | milp C = 7, delay term η_d = 0.05 |" in text
    wide = "| `marl-wide` (default) | icm-paper-v1 milp C = 1, 3, 5, 7, 9, 11, no DCB (low, medium,"
    assert wide in text and "merges-v1 milp C = 7, no DCB; crossings-v1" in text
    flat = " ".join(text.split())  # the discussion's sentences wrap
    assert "trained on a mixture of conditions (icm-paper-v1 milp C = 1, 3, 5" in flat


def test_report_names_the_runs_manifest_not_the_checkout(reproduction, tmp_path):
    from deconflict.experiments.rundir import git_sha

    folder, _, _ = reproduction
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    text = build_report(copy).read_text(encoding="utf-8")
    assert "No `manifest.json` in the folder" in text
    current = git_sha()
    assert current is None or current not in text
    manifest = {"version": "9.8.7", "git_sha": "abc123def", "created_utc": "2020-01-02T03:04:05"}
    (copy / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    first = build_report(copy).read_text(encoding="utf-8")
    assert "deconflict 9.8.7 (git abc123def)" in first and "2020-01-02T03:04:05" in first
    assert build_report(copy).read_text(encoding="utf-8") == first  # no clock in the report


def test_report_of_an_older_reproduction_says_how_to_record_the_policies(reproduction, tmp_path):
    folder, _, _ = reproduction
    copy = tmp_path / "old"
    shutil.copytree(folder, copy)
    meta = json.loads((copy / "reproduce.json").read_text())
    del meta["shipped_policies"]
    (copy / "reproduce.json").write_text(json.dumps(meta), encoding="utf-8")
    with pytest.raises(InputError, match="no training record of the shipped policies"):
        build_report(copy)


def test_report_says_which_uncertainty_its_runs_flew(reproduction, tmp_path):
    folder, _, _ = reproduction
    copy = tmp_path / "noisy"
    shutil.copytree(folder, copy)
    assert "No ETA uncertainty" in build_report(copy).read_text(encoding="utf-8")
    meta = json.loads((copy / "reproduce.json").read_text())
    meta["spec"]["uncertainty"] = {"departure": "normal", "departure_sd_s": 15.0}
    (copy / "reproduce.json").write_text(json.dumps(meta), encoding="utf-8")
    text = " ".join(build_report(copy).read_text(encoding="utf-8").split())
    assert "**ETA uncertainty** in every study but the speed curves" in text
    assert "departures normal(0, 15 s)" in text and "No ETA uncertainty" not in text


def test_report_needs_a_finished_reproduction(tmp_path):
    with pytest.raises(InputError, match="not a finished reproduction: missing reproduce.json"):
        build_report(tmp_path)


def test_report_names_a_missing_policy_table(tmp_path):
    # Every other file the report reads is there: the one missing is named, not read.
    for name in REQUIRED:
        if name != "policies.csv":
            (tmp_path / name).write_text("", encoding="utf-8")
    with pytest.raises(InputError, match=r"not a finished reproduction: missing policies\.csv —"):
        build_report(tmp_path)


def test_report_of_a_reproduction_with_failed_tasks_has_no_nan(reproduction, tmp_path):
    # A failed task leaves its configuration out of the summaries (here: MARL+DCB C=7, as a
    # corrupt --model or a dead worker does); the report must still say '–', not 'nan'.
    folder, _, _ = reproduction
    copy = tmp_path / "partial"
    shutil.copytree(folder, copy)
    summary = pd.read_csv(copy / "comparison_summary.csv")
    summary[summary["method"] != "MARL+DCB C=7"].to_csv(
        copy / "comparison_summary.csv", index=False
    )
    text = build_report(copy).read_text(encoding="utf-8")
    assert not re.search(r"\bnan\b", text, re.IGNORECASE)
    assert "no result: its runs failed" in text
    assert "no result: its runs failed" in text


def test_reproduction_on_the_default_basis_alone_with_the_city(tmp_path):
    """``--basis default --p-mac 0.1 --city``: no paper basis; the given P(MAC|NMAC); the city
    sweep (OD days, heuristic DCB) into ``city/`` and a report section of its numbers between
    the frontier and the figures (one reproduction for both: each costs ~20 s)."""
    spec = dataclasses.replace(
        SPEC,
        runs=1,
        pmac_runs=4,
        capacities=(1,),
        tacticals=("none", "rule"),
        levels=("low",),
        bases=("default",),
        p_mac="0.1",
        city=True,
        city_capacities=(7,),
    )
    ctx = StudyContext(EpisodeStore(tmp_path / "episodes.csv"), SerialBackend(), seed=0, chunk=2)
    meta = run_reproduction(ctx, spec, tmp_path)
    assert tuple(meta["spec"]["bases"]) == ("default",)
    assert (tmp_path / "comparison_summary.csv").is_file()
    assert not (tmp_path / "paper_basis").exists() and not (tmp_path / "pmac_paper.json").exists()
    text = build_report(tmp_path).read_text(encoding="utf-8")
    assert not re.search(r"\bnan\b", text, re.IGNORECASE)
    # the given P(MAC|NMAC) replaces the measured one on the default basis, and says so
    used = json.loads((tmp_path / "p_mac.json").read_text())
    assert used["p_mac_given_nmac"]["encounter"]["value"] == 0.1
    assert "`--p-mac 0.1`" in text

    table = pd.read_csv(tmp_path / "city" / "capacity_sweep.csv")
    assert list(table["tactical"]) == ["none", "rule"] and set(table["capacity"]) == {7}
    episodes = pd.read_csv(tmp_path / "episodes.csv")
    city = episodes[episodes["scenario"] == "dfw-city-v1"]
    assert set(city["strategic"]) == {"heuristic"} and set(city["generator"]) == {"od"}
    assert (city["flights"] > 2000).all()
    assert "## 8. City scale: dfw-city-v1" in text and "## 9. Figures" in text
    assert (tmp_path / "figures" / "capacity_sweep_city.png").is_file()
    mac = table.set_index("tactical")["mac_est_per_100k_fh"]
    ratio = f"{mac['rule'] / mac['none']:.2f}"
    assert re.search(rf"^\| 7 \| rule-based \| .* \| {re.escape(ratio)} \|", text, re.MULTILINE)


def test_reproduce_rejects_an_unknown_basis(tmp_path, capsys):
    res = run_cli(["reproduce", "--basis", "paper-only", "--out", str(tmp_path / "r")], capsys)
    assert res.code == 2 and "use both or default" in res.err
    res = run_cli(["reproduce", "--p-mac", "1.5", "--out", str(tmp_path / "r")], capsys)
    assert res.code == 2 and "1.5" in res.err and not (tmp_path / "r").exists()


def test_reproduce_city_flag_reaches_the_spec_and_the_folder_config(tmp_path, capsys, monkeypatch):
    """``reproduce --city`` (the studies stubbed out): the spec asks for the city study and the
    folder's configuration records it; without the flag the configuration has no city keys, so
    folders made before the city study keep resuming, and the two are refused as different."""
    import deconflict.experiments.report as report
    import deconflict.experiments.reproduce as reproduce

    specs = []
    monkeypatch.setattr(
        reproduce, "run_reproduction", lambda ctx, spec, out, logs: specs.append(spec)
    )
    monkeypatch.setattr(report, "build_report", lambda folder: folder / "report.md")
    with_city, without = tmp_path / "city", tmp_path / "plain"
    assert run_cli(["reproduce", "--quick", "--city", "--out", str(with_city)], capsys).code == 0
    assert run_cli(["reproduce", "--quick", "--out", str(without)], capsys).code == 0
    assert [s.city for s in specs] == [True, False]
    config = json.loads((with_city / "reproduce.config.json").read_text())
    assert config["city"] is True and config["city_capacities"] == [4, 7, 11]
    assert "city" not in json.loads((without / "reproduce.config.json").read_text())
    refused = run_cli(["reproduce", "--quick", "--out", str(with_city)], capsys)
    assert refused.code == 2 and '"city": true,`, this run has not' in " ".join(refused.err.split())


def test_a_mixture_policy_is_described_one_network_at_a_time():
    from deconflict.experiments.report_sections import mixture_tables, trained_on

    def cond(scenario, capacity, level="high", generator="beta"):
        return {"scenario": scenario, "capacity": capacity, "level": level, "generator": generator}

    mixture = [
        cond("icm-paper-v1", 1, "low"),
        cond("icm-paper-v1", 7, "high"),
        cond("icm-paper-v1", None, "high", "poisson"),
        cond("merges-v1", 7),
        cond("merges-v1", None),
        cond("crossings-v1", 3, "low"),
        cond("dfw-city-v1", None, "high", "od"),
    ]
    assert mixture_tables(mixture, "milp") == (
        "icm-paper-v1 milp C = 1, 7, no DCB (low, high demand; beta, poisson days); "
        "merges-v1 milp C = 7, no DCB; crossings-v1 milp C = 3 (low demand); "
        "dfw-city-v1 no DCB (od days)"
    )
    training = {"capacity": 10, "dcb_method": "heuristic", "mixture": mixture[-1:]}
    training |= {"init_model": "marl-c7", "delay_penalty": 0.05}
    city = "dfw-city-v1 no DCB (od days) from marl-c7, delay term η_d = 0.05"
    assert trained_on(training) == city
