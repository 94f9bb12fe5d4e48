"""With BlueSky installed: an exported episode replays in BlueSky, the driver's arrivals match
ours, its policy commands are the policy's, and BlueSky's command errors are loud.

BlueSky starts once per process (it keeps its simulation in module globals), so one session
serves every test here; the episodes are a few aircraft, flown at a coarse step.
"""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.bluesky.session import BlueSkyCommandError, Session, bluesky_available

pytestmark = pytest.mark.skipif(
    not bluesky_available(),
    reason="BlueSky is not installed here (pip install 'deconflict[bluesky]'); CI installs it",
)


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Session:
    return Session()


def test_command_errors_are_loud(session: Session) -> None:
    session.reset(1.0, [])
    with pytest.raises(BlueSkyCommandError, match="NOSUCHCMD"):
        session.command("NOSUCHCMD 1")
    with pytest.raises(BlueSkyCommandError, match="SPD NOSUCH 30"):
        session.command("SPD NOSUCH 30")


def test_exported_episode_replays_in_bluesky(session: Session, tmp_path) -> None:
    from deconflict.bluesky.export import export_episode
    from deconflict.bluesky.geo import geo_frame
    from deconflict.bluesky.scn import ScnSettings, acid
    from deconflict.experiments.experiment import DemandConfig, ExperimentConfig
    from deconflict.experiments.montecarlo import run_monte_carlo

    cfg = ExperimentConfig(demand=DemandConfig(flights_per_route=1), seed=3, runs=1)
    net = cfg.load_network()
    export = export_episode(cfg, geo_frame(net), ScnSettings(dt_s=0.5))
    path = tmp_path / "episode.scn"
    path.write_text(export.text)
    ours = run_monte_carlo(cfg.build(net)).flights
    session.command(f"IC {path}")
    bs, gone = session.bs, {}
    seen: set[str] = set()
    while bs.sim.simt < 600.0 and (not seen or bs.traf.ntraf):
        session.step()
        now = set(bs.traf.id)
        for callsign in seen - now - set(gone):
            gone[callsign] = bs.sim.simt
        seen |= now
    assert set(gone) == {acid(k) for k in range(len(ours))}
    for k, row in ours.iterrows():
        # at a 0.5 s step BlueSky stacks a command in the step after its time stamp (up to
        # one step late), notices the destination passed at the first sample beyond it,
        # stacks the DEL then and runs it at the start of the next step, which this loop
        # sees after that step: up to four steps late (the fly-by turn at N_1 makes U and D
        # 0.4 s early)
        assert row["arrival_s"] - 0.5 <= gone[acid(k)] <= row["arrival_s"] + 2.0


def _episode(net, routes, departures_s, speeds_kt):
    from deconflict.demand import Schedule
    from deconflict.sim import Episode
    from deconflict.units import KT_TO_MPS

    schedule = Schedule(
        flight_id=np.array([f"F{k}" for k in range(len(routes))], dtype=object),
        route=np.array([net.route_index[r] for r in routes]),
        scheduled_departure_s=np.asarray(departures_s, dtype=float),
        cruise_speed_mps=np.asarray(speeds_kt, dtype=float) * KT_TO_MPS,
    )
    return Episode(schedule, schedule.scheduled_departure_s.copy())


def test_driver_arrivals_match_ours(session: Session) -> None:
    from deconflict.airspace import load_scenario
    from deconflict.bluesky.driver import BlueSkyOptions, fly_episode
    from deconflict.bluesky.geo import geo_frame
    from deconflict.sim import SimConfig, Simulator

    net = load_scenario("icm-paper-v1")
    ep = _episode(net, ["U", "D", "C"], [0.0, 3.3, 10.7], [64, 70, 66])
    sim = SimConfig(on_mac="continue")
    ours = Simulator(net, sim).run([ep]).state
    theirs = fly_episode(session, net, sim, ep, geo_frame(net), BlueSkyOptions(dt_s=0.5)).state
    flown_ours = ours.arrive_s - ours.depart_s
    flown_theirs = theirs.arrive_s - theirs.depart_s
    np.testing.assert_allclose(flown_theirs, flown_ours, rtol=0.02)  # the goal: within 2 %
    assert abs(flown_theirs[0, 2] - flown_ours[0, 2]) < 0.1  # C is straight: no turn to cut
    assert np.all(flown_theirs[0, :2] < flown_ours[0, :2])  # U and D turn fly-by at N_1


def test_the_driver_sends_the_commands_the_policy_chose(session: Session) -> None:
    from deconflict.airspace import load_scenario
    from deconflict.bluesky.driver import BlueSkyOptions, fly_episode
    from deconflict.bluesky.geo import geo_frame, tas_to_cas_mps
    from deconflict.methods import make_hook_factory
    from deconflict.sim import SimConfig
    from deconflict.tactical.options import TacticalOptions
    from deconflict.units import KT_TO_MPS

    net = load_scenario("icm-paper-v1")
    sim = SimConfig(on_mac="continue")
    # the follower departs 8 s behind the leader on the same route: about 270 m, inside the
    # rule's low-separation boundary, so it slows down by Δv at every decision
    ep = _episode(net, ["U", "U"], [0.0, 8.0], [64, 64])
    factory = make_hook_factory("rule", TacticalOptions(), net, sim)
    assert factory is not None
    (policy,) = factory([ep], [np.random.SeedSequence(0)])
    chosen: list[tuple[float, int, float]] = []

    def spy(t_s, state):
        controls = policy(t_s, state)
        if controls is not None and controls.target_speed_mps is not None:
            new = controls.target_speed_mps[0]
            for n in np.flatnonzero(state.airborne[0] & ~np.isnan(new)):
                if abs(new[n] - state.target_mps[0, n]) > 1e-9:
                    chosen.append((t_s, int(n), float(new[n])))
        return controls

    sent: list[tuple[float, str]] = []
    command = session.command

    def record(*lines: str) -> None:
        sent.extend((session.bs.sim.simt, ln) for ln in lines if ln.startswith("SPD"))
        command(*lines)

    session.command = record  # type: ignore[method-assign]
    try:
        result = fly_episode(session, net, sim, ep, geo_frame(net), BlueSkyOptions(1.0), [spy])
    finally:
        del session.command
    slowed = [v for _, n, v in chosen if n == 1]
    assert slowed and min(slowed) < ep.schedule.cruise_speed_mps[1] - 1.0
    expected = [
        (t, f"SPD F{n + 1:04d} {float(tas_to_cas_mps(v, 121.92)) / KT_TO_MPS:.4f}")
        for t, n, v in chosen
    ]
    assert sent == expected
    for n in (0, 1):  # every changed command is one alert, counted as our engine counts
        assert result.state.alerts[0, n] == sum(1 for _, m, _ in chosen if m == n)
    # BlueSky flew them: the follower took longer than at its cruise speed
    flown = result.state.arrive_s - result.state.depart_s
    assert flown[0, 1] > flown[0, 0] + 5.0


def test_cli_run_and_validate(session: Session, tmp_path, capsys) -> None:
    import json

    from tests.cli_helpers import run_cli

    small = ["--runs", "1", "--flights-per-route", "1", "--dt", "1", "--json"]
    res = run_cli(["bluesky", "run", "--tactical", "rule", *small], capsys)
    assert res.code == 0, res.err
    summary = json.loads(res.out)
    assert summary["flights"] == 3 and summary["airborne_aircraft_steps"] > 0
    res = run_cli(["bluesky", "validate", *small, "--out", str(tmp_path / "v")], capsys)
    assert res.code == 0, res.err
    assert json.loads(res.out)["max_relative_arrival_difference"] < 0.02
    assert {p.name for p in (tmp_path / "v").iterdir()} == {
        "flights.csv",
        "pairs.csv",
        "metrics.csv",
    }
