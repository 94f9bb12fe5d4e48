"""Replay of recorded episodes: frames, separation colouring, GIF and HTML files, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from deconflict.errors import InputError
from deconflict.plots.recorded import load_recorded_episode
from deconflict.plots.replay import plot_replay_frame, save_replay, separation_frames
from tests.cli_helpers import run_cli
from tests.plots.plots_helpers import invoke


def test_replay_writes_a_multi_frame_gif(recorded: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "replay.gif"
    text = invoke(
        "replay", str(recorded["paper"]), "--episode", "1", "--out", str(out), "--every", "30"
    )
    record = load_recorded_episode(recorded["paper"], 1)
    expected = len(range(0, len(record.t_s), 30))
    with Image.open(out) as gif:
        assert gif.n_frames == expected > 5
        assert gif.info["duration"] == 100  # 10 fps
    assert f"{expected} frames" in text


def test_replay_writes_an_html_player(recorded: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "replay.html"
    record = load_recorded_episode(recorded["default"], 0)
    frames = save_replay(record, out, every_s=60.0, labels=False)
    page = out.read_text(encoding="utf-8")
    assert page.count("iVBORw0KGgo") == frames > 2  # one base64 PNG per frame
    assert 'type="range"' in page


def test_colours_follow_the_exact_event_log(recorded: dict[str, Path]) -> None:
    record = load_recorded_episode(recorded["paper"], 0)
    frames = separation_frames(record, every_s=record.dt_s)
    nmac = record.events[record.events["level"] == "nmac"]
    assert not nmac.empty, "the paper rule at high demand should cause an NMAC"
    for row in nmac.itertuples():
        k = row.first_step + 1  # the frame after the step the NMAC began in
        assert frames.state[k, row.index_a] >= 2 and frames.state[k, row.index_b] >= 2
    # Where no event is logged, the colour is the sampled pairwise distance.
    xy = record.xy_m[frames.index]
    dist = np.hypot(*(xy[:, None] - xy[:, :, None]).transpose(3, 0, 1, 2))
    dist[:, np.arange(xy.shape[1]), np.arange(xy.shape[1])] = np.inf
    sampled = (dist < record.thresholds_m[0]).any(axis=2)
    assert np.all(frames.state[sampled] >= 1)
    assert frames.state.max() <= 3 and frames.pairs.shape == (len(frames.index), 3)


def test_a_still_frame_draws_on_given_axes(recorded: dict[str, Path]) -> None:
    record = load_recorded_episode(recorded["default"], 0)
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = plot_replay_frame(record, fig.add_subplot(), t_s=200.0)
    assert "t =   200 s" in "".join(t.get_text() for t in ax.texts)
    fig.canvas.draw()


def test_replay_without_trajectories_says_how_to_rerun(
    recorded: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    res = run_cli(["replay", str(recorded["bare"]), "--out", str(tmp_path / "r.gif")], capsys)
    err = " ".join(res.err.split())
    assert res.code == 2 and "did not record trajectories" in err and "--trajectories" in err
    assert not (tmp_path / "r.gif").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--episode", "7"], "no episode 7"),
        (["--out", "replay.avi"], "use one of .gif, .html"),
        (["--every", "0"], "--every must be in (0, 3600] s"),
    ],
)
def test_bad_replay_requests_exit_2(
    recorded: dict[str, Path],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    message: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    res = run_cli(["replay", str(recorded["paper"]), *args], capsys)
    assert res.code == 2 and message in " ".join(res.err.split())


def test_not_a_run_directory(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not a run directory"):
        load_recorded_episode(tmp_path)
    with pytest.raises(InputError, match="does not exist"):
        load_recorded_episode(tmp_path / "missing")
    (tmp_path / "flights.csv").write_text("x\n")
    with pytest.raises(InputError, match="is a file: give the run directory"):
        load_recorded_episode(tmp_path / "flights.csv")


def test_html_player_escapes_the_file_name_in_its_title(
    recorded: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "<script>alert(1)<&.html"
    save_replay(load_recorded_episode(recorded["default"], 0), out, every_s=600.0, labels=False)
    page = out.read_text(encoding="utf-8")
    assert "<title>&lt;script&gt;alert(1)&lt;&amp;</title>" in page
    assert "<script>alert(1)" not in page


def _dense_frames(record, every_s):
    """The all-pairs-of-all-frames computation that ``separation_frames`` replaced."""
    stride = max(1, round(every_s / record.dt_s))
    index = np.arange(0, len(record.t_s), stride)
    xy = record.xy_m[index]
    n = xy.shape[1]
    dist = np.hypot(*(xy[:, None, :, :] - xy[:, :, None, :]).transpose(3, 0, 1, 2))
    dist[:, np.arange(n), np.arange(n)] = np.inf
    inside = np.stack([dist < th for th in record.thresholds_m], axis=1)
    ev = record.events
    level = ev["level"].map({"lowc": 0, "nmac": 1, "mac": 2}).to_numpy()
    lo = np.searchsorted(index - 1, ev["first_step"].to_numpy(), side="left")
    hi = np.searchsorted(index - stride, ev["last_step"].to_numpy(), side="right")
    for a, b, lev, k0, k1 in zip(ev["index_a"], ev["index_b"], level, lo, hi, strict=True):
        inside[k0:k1, : lev + 1, a, b] = True
        inside[k0:k1, : lev + 1, b, a] = True
    return inside.any(axis=3).sum(axis=1), np.triu(inside, 1).sum(axis=(2, 3))


@pytest.mark.parametrize("run, every_s", [("paper", 1.0), ("paper", 5.0), ("default", 7.0)])
def test_frames_per_airborne_traffic_equal_the_all_pairs_computation(recorded, run, every_s):
    for episode in (0, 1):
        record = load_recorded_episode(recorded[run], episode)
        frames = separation_frames(record, every_s=every_s)
        state, pairs = _dense_frames(record, every_s)
        np.testing.assert_array_equal(frames.state, state)
        np.testing.assert_array_equal(frames.pairs, pairs)


def test_a_city_map_keeps_one_legend_entry_for_its_routes_and_names_only_vertiports():
    from matplotlib.figure import Figure

    from deconflict.airspace import load_scenario
    from deconflict.plots.network import MAX_NAMED_ROUTES, plot_network

    city = load_scenario("dfw-city-v1")
    assert len(city.routes) > MAX_NAMED_ROUTES
    ax = plot_network(city, Figure().add_subplot())
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == [f"routes ({len(city.routes)})", "resource", "origin", "destination"]
    ends = {r.origin for r in city.routes} | {r.destination for r in city.routes}
    assert {t.get_text() for t in ax.texts} == ends
