"""The rule in the simulator: alerts counted exactly, the paper preset's oscillation."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import pytest

from deconflict.airspace import Network
from deconflict.experiments.montecarlo import MonteCarloSpec, build_episode, episode_seeds
from deconflict.methods import make_hook_factory
from deconflict.sim import SimConfig, SimResult, Simulator, TrafficState
from deconflict.sim.state import Controls, DecisionHook
from deconflict.tactical import TacticalOptions
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import PolicyHookFactory
from deconflict.tactical.rule import RULE_PRESETS, RuleBasedPolicy, RuleConfig
from deconflict.units import KT_TO_MPS
from tests.factories import episode


class TargetRecorder:
    """Runs after the policy hook and records the commanded speeds it left."""

    def __init__(self) -> None:
        self.targets: list[np.ndarray] = []
        self.airborne: list[np.ndarray] = []

    def __call__(self, t_s: float, state: TrafficState) -> Controls | None:
        self.targets.append(state.target_mps.copy())
        self.airborne.append(state.airborne.copy())
        return None


def fly(
    net: Network,
    release_s: Sequence[float],
    cruise_kt: Sequence[float],
    rule: str | None | RuleConfig,
) -> tuple[SimResult, TargetRecorder]:
    """One episode on the straight route with a rule preset (or config), recording commands."""
    sim = SimConfig()
    if isinstance(rule, RuleConfig):
        factory = PolicyHookFactory(
            RuleBasedPolicy(rule), IntruderDetector(net), net.aircraft, rule.ceiling
        )
    else:
        factory = make_hook_factory("rule", TacticalOptions(preset=rule), net, sim)
    assert factory is not None
    episodes = [episode(net, ["R"] * len(release_s), release_s, [v * KT_TO_MPS for v in cruise_kt])]
    recorder = TargetRecorder()
    hooks: list[DecisionHook] = [*factory(episodes, np.random.SeedSequence(0).spawn(1)), recorder]
    return Simulator(net, sim).run(episodes, hooks), recorder


def changes(recorder: TargetRecorder) -> np.ndarray:
    """Signed command changes per decision and flight, (n_decisions - 1, n) [m/s]."""
    return np.diff(np.stack(recorder.targets)[:, 0], axis=0)


@pytest.mark.parametrize(
    ("rule", "alerts", "final_kt"),
    [
        ("default", 2, 70.0),
        ("paper", 2, 70.0),
        (replace(RULE_PRESETS["default"], ceiling="cruise"), 0, 64.0),
    ],
)
def test_a_lone_aircraft_gets_exactly_the_speed_ups_to_its_ceiling(
    straight_net: Network, rule: str | RuleConfig, alerts: int, final_kt: float
) -> None:
    """Alone at 64 kt: 64 → 69 → 70 kt is two alerts; at a cruise ceiling it has none."""
    result, recorder = fly(straight_net, [0.0], [64.0], rule)
    assert result.state.alerts[0].tolist() == [alerts]
    assert np.stack(recorder.targets)[-1, 0, 0] / KT_TO_MPS == pytest.approx(final_kt)


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_every_changed_command_is_one_alert(straight_net: Network, preset: str) -> None:
    result, recorder = fly(straight_net, [0.0, 40.0, 70.0], [64.0, 70.0, 70.0], preset)
    changed = np.count_nonzero(np.abs(changes(recorder)) > 1e-9, axis=0)
    assert result.state.alerts[0].tolist() == changed.tolist()
    assert changed.sum() > 0


def reversals(change: np.ndarray) -> int:
    """Times a flight's command changes switch between slowing down and speeding up."""
    steps = np.sign(change[np.abs(change) > 1e-9])
    return int(np.count_nonzero(steps[1:] != steps[:-1]))


def test_single_boundary_oscillates_and_the_hold_band_does_not(straight_net: Network) -> None:
    """A 70 kt follower released 60 s behind a 64 kt leader closes to the boundary.

    With the paper preset's single 1000 m boundary it then swings between slowing
    down and speeding up, changing its command at almost every decision; the
    default 900 / 1100 m band slows it down, holds for minutes and never reverses
    a command at the next decision. The leader must stay slower than the
    follower's ceiling, so both use the cruise ceiling here (with the presets'
    ``max`` ceiling a free leader flies 70 kt too; in traffic the queue ahead
    slows it, see the next test). Only decisions before the leader arrives count.
    """
    alerts = {}
    for name in ("paper", "default"):
        rule = replace(RULE_PRESETS[name], ceiling="cruise")
        result, recorder = fly(straight_net, [0.0, 60.0], [64.0, 70.0], rule)
        leader_flying = np.stack(recorder.airborne)[1:, 0, 0]
        follower = changes(recorder)[leader_flying, 1]
        active = np.flatnonzero(np.abs(follower) > 1e-9)
        alerts[name] = active.size
        busy = active.size / (active[-1] - active[0] + 1)  # share of decisions with an alert
        consecutive = int(np.count_nonzero(follower[1:] * follower[:-1] < -1e-12))
        if name == "paper":
            assert reversals(follower) >= 10 and consecutive >= 5 and busy > 0.75
        else:
            assert consecutive == 0 and busy < 0.25 and reversals(follower) <= 3
    assert alerts["default"] <= 8 and alerts["paper"] >= 4 * alerts["default"]


def test_paper_preset_oscillates_far_more_in_traffic(paper_net: Network) -> None:
    """Same demand (3 high-demand episodes): consecutive reversals, paper vs default."""
    spec = MonteCarloSpec(network=paper_net, runs=3)
    seeds = episode_seeds(0, 3)
    episodes = [build_episode(spec, s) for s in seeds]
    total = {}
    for preset in ("default", "paper"):
        factory = make_hook_factory("rule", TacticalOptions(preset=preset), paper_net, spec.sim)
        assert factory is not None
        recorder = TargetRecorder()
        Simulator(paper_net, spec.sim).run(episodes, [*factory(episodes, seeds), recorder])
        total[preset] = int(flips_all(recorder))
    assert total["paper"] > 4 * max(total["default"], 1)


def flips_all(recorder: TargetRecorder) -> int:
    d = np.diff(np.stack(recorder.targets), axis=0)
    return int(np.count_nonzero(d[1:] * d[:-1] < -1e-12))
