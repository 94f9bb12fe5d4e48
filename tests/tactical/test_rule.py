"""Rule-based decisions on hand-built states, advisory application, presets and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.airspace import Network
from deconflict.errors import InputError
from deconflict.methods import make_hook_factory
from deconflict.sim import SimConfig
from deconflict.tactical import TacticalOptions
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import Advisory, HoldPolicy, PolicyHook, advisory_targets, observe
from deconflict.tactical.rule import RULE_PRESETS, RuleBasedPolicy, RuleConfig, resolve_rule_config
from deconflict.units import KT_TO_MPS
from tests.tactical.tactical_helpers import at, traffic

MIN, SLOW, HOLD, UP = Advisory.MINIMUM, Advisory.SLOW_DOWN, Advisory.HOLD, Advisory.SPEED_UP


def test_default_rule_has_a_hold_band() -> None:
    rule = RuleBasedPolicy(RULE_PRESETS["default"])
    d = [100.0, 149.9, 150.0, 899.9, 900.0, 1000.0, 1100.0, 1100.1, np.inf]
    assert rule.decide(np.array(d)).tolist() == [MIN, MIN, SLOW, SLOW, HOLD, HOLD, HOLD, UP, UP]


def test_paper_rule_has_one_boundary() -> None:
    rule = RuleBasedPolicy(RULE_PRESETS["paper"])
    assert rule.decide(np.array([120.0, 999.9, 1000.0, 1000.1, np.inf])).tolist() == [
        MIN,
        SLOW,
        HOLD,
        UP,
        UP,
    ]
    assert RULE_PRESETS["paper"].hysteresis_m == 0.0 and RULE_PRESETS["paper"].ceiling == "max"


def test_advisories_become_commanded_speeds(paper_net: Network) -> None:
    ac = paper_net.aircraft
    dv, v_min, v_max = ac.speed_step_mps, ac.min_speed_mps, ac.max_speed_mps
    target = np.array([[30.0, 30.0, 31.0, 30.0, v_min + 1.0, 30.0, 35.0, 30.0]])
    cruise = np.array([[33.0, 33.0, 33.0, 33.0, 33.0, 31.0, 33.0, 33.0]])
    adv = np.array([[SLOW, HOLD, UP, MIN, SLOW, UP, UP, UP]])
    due = np.array([[True] * 7 + [False]])
    new = advisory_targets(adv, due, target, cruise, ac, "cruise")
    expected = [30.0 - dv, np.nan, 33.0, v_min, v_min, 31.0, 35.0, np.nan]  # never slows
    np.testing.assert_allclose(new[0], expected)
    new = advisory_targets(adv, due, target, cruise, ac, "max")
    np.testing.assert_allclose(new[0, [2, 5, 6]], [31.0 + dv, 30.0 + dv, v_max])


def test_hook_decides_from_the_nearest_forward_intruder(paper_net: Network) -> None:
    """Follower 100 m behind (minimum), one 700 m behind (slow), the leader (up, capped)."""
    s = [
        at(paper_net, "U", "N_2", -200),
        at(paper_net, "U", "N_2", -300),
        at(paper_net, "U", "N_2", -1000),
        at(paper_net, "C", "N_2", 300),
    ]
    state = traffic(paper_net, ["U", "U", "U", "C"], s, speed_mps=60 * KT_TO_MPS)
    state.cruise_mps[:] = 64 * KT_TO_MPS
    rule = RuleBasedPolicy(RULE_PRESETS["default"])
    detector = IntruderDetector(paper_net, "forward", 1500.0, k_max=1)
    controls = PolicyHook(rule, detector, paper_net.aircraft)(0.0, state)
    assert controls is not None and controls.target_speed_mps is not None
    np.testing.assert_allclose(controls.target_speed_mps[0] / KT_TO_MPS, [64, 10, 55, 64])
    obs = observe(0.0, state, detector.routes, detector)
    assert obs.intruders.index[0, :, 0].tolist() == [-1, 0, 1, -1]
    np.testing.assert_allclose(obs.heading_rad[0], [np.pi / 2] * 3 + [np.pi])  # east, south
    np.testing.assert_allclose(obs.distance_to_goal_m[0, 0], 2607.44, atol=0.5)
    # With 'all' detection, C (500 m past N_2) is nearer the leader than anyone ahead of it.
    everyone = IntruderDetector(paper_net, "all", 1500.0, k_max=1)
    controls = PolicyHook(rule, everyone, paper_net.aircraft)(0.0, state)
    assert controls is not None and controls.target_speed_mps is not None
    np.testing.assert_allclose(controls.target_speed_mps[0] / KT_TO_MPS, [10, 10, 55, 55])


def test_hold_policy_and_no_airborne_aircraft_give_no_advisory(paper_net: Network) -> None:
    state = traffic(paper_net, ["U", "D"], [100.0, 200.0])
    detector = IntruderDetector(paper_net)
    controls = PolicyHook(HoldPolicy(), detector, paper_net.aircraft)(0.0, state)
    assert controls is not None and np.isnan(controls.target_speed_mps).all()
    idle = traffic(paper_net, ["U", "D"], [0.0, 0.0], airborne=[False, False])
    assert (
        PolicyHook(RuleBasedPolicy(RULE_PRESETS["paper"]), detector, paper_net.aircraft)(0.0, idle)
        is None
    )


def test_presets_and_overrides_resolve() -> None:
    sim = SimConfig()
    assert resolve_rule_config(TacticalOptions(), sim) == RULE_PRESETS["default"]
    assert resolve_rule_config(TacticalOptions(preset="paper"), sim) == RULE_PRESETS["paper"]
    tuned = resolve_rule_config(TacticalOptions(preset="paper", d_ls_m=900.0), sim)
    assert (tuned.d_ls_m, tuned.d_hs_m, tuned.ceiling) == (900.0, 1000.0, "max")
    small = SimConfig(nmac_m=100.0, lowc_m=400.0)
    assert resolve_rule_config(TacticalOptions(), small).nmac_m == 100.0


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"preset": "gentle"}, "unknown rule preset 'gentle'"),
        ({"d_ls_m": 1300.0}, "must be smaller than d_hs"),
        ({"preset": "paper", "d_hs_m": 1000.0}, "must be smaller than d_hs"),
        ({"d_hs_m": 1600.0}, "exceeds the observation range"),
        ({"d_ls_m": 100.0}, "d_NMAC"),
    ],
)
def test_bad_rule_settings_are_rejected(options: dict, message: str, paper_net: Network) -> None:
    with pytest.raises(InputError, match=message):
        make_hook_factory("rule", TacticalOptions(**options), paper_net, SimConfig())


def test_bad_tactical_options_are_rejected(paper_net: Network) -> None:
    with pytest.raises(InputError, match="smaller than d_hs"):
        TacticalOptions(d_ls_m=1000.0, d_hs_m=1000.0)
    with pytest.raises(InputError, match=r"observation_range_m \(--obs-range\) must be in \(0, "):
        TacticalOptions(observation_range_m=-5.0)
    with pytest.raises(InputError, match=r"d_ls_m \(--d-ls\) must be in \(0, "):
        TacticalOptions(d_ls_m=-5.0)
    with pytest.raises(InputError, match="unknown tactical method 'rules'"):
        make_hook_factory("rules", TacticalOptions(), paper_net, SimConfig())
    with pytest.raises(InputError):
        RuleConfig(d_ls_m=900.0, d_hs_m=800.0)
