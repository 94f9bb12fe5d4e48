"""The policy hook looks at the airborne aircraft packed: the controls of every slot, unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.airspace import Network
from deconflict.experiments.montecarlo import MonteCarloSpec, build_episode, episode_seeds
from deconflict.methods import make_hook_factory
from deconflict.rl.model import MarlHook
from deconflict.sim import Simulator, TrafficState
from deconflict.sim.state import AIRBORNE, ARRIVED, WAITING, Controls, pack_airborne
from deconflict.tactical import TacticalOptions
from deconflict.tactical.policy import PolicyHook, advisory_targets, observe
from tests.tactical.tactical_helpers import traffic


def test_pack_airborne_keeps_slot_order_and_pads_with_grounded_slots(paper_net: Network) -> None:
    one = traffic(paper_net, ["U", "D", "C", "U"], [100.0, 200.0, 300.0, 400.0])
    state = TrafficState(
        **{name: np.concatenate([value, value]) for name, value in vars(one).items()}
    )
    state.status = np.array([[WAITING, AIRBORNE, ARRIVED, AIRBORNE], [AIRBORNE] + [WAITING] * 3])
    state.status = state.status.astype(np.int8)
    packed, slot, valid = pack_airborne(state)
    assert packed.shape == (2, 2) and packed.xy_m.shape == (2, 2, 2)
    assert slot[0].tolist() == [1, 3] and slot[1, 0] == 0
    assert valid.tolist() == [[True, True], [True, False]]
    np.testing.assert_array_equal(packed.s_m[0], [200.0, 400.0])
    np.testing.assert_array_equal(packed.xy_m[0], state.xy_m[0, [1, 3]])
    assert packed.airborne.tolist() == valid.tolist()
    assert packed.status[1, 1] == ARRIVED and not packed.exists[1, 1]
    assert len(set(slot[1].tolist())) == 2  # padding columns are distinct slots
    assert pack_airborne(state, min_width=3)[0].shape == (2, 3)
    assert pack_airborne(state, min_width=9)[0].shape == (2, 4)


class Checked:
    """Runs a policy hook and checks its controls against the same policy on every slot."""

    def __init__(self, hook: PolicyHook) -> None:
        self.hook, self.decisions, self.packed = hook, 0, 0

    def __call__(self, t_s: float, state: TrafficState) -> Controls | None:
        got = self.hook(t_s, state)
        if not state.airborne.any():
            assert got is None
            return None
        h = self.hook
        assert got is not None and got.target_speed_mps is not None
        obs = observe(t_s, state, h.detector.routes, h.detector)
        advisories = h.policy.act(obs)
        want = advisory_targets(
            advisories, obs.due, state.target_mps, state.cruise_mps, h.aircraft, h.ceiling
        )
        np.testing.assert_array_equal(got.target_speed_mps, want)
        count = getattr(h.policy, "commands", None)
        if count is None:
            assert got.commands is None
        else:
            np.testing.assert_array_equal(got.commands, count(obs, h.aircraft))
        self.decisions += 1
        k = h.detector.k_max or state.shape[1]
        self.packed += pack_airborne(state, k + 1)[0].shape[1] < state.shape[1]
        return got


@pytest.mark.parametrize("method", ["rule", "marl"])
def test_packed_hook_gives_the_controls_of_every_slot(paper_net: Network, method: str) -> None:
    """Three high-demand episodes with the rule and the shipped policy: at every decision the
    hook's targets and command counts (the rule's packed hook, the learned policy's compiled
    one) equal the policy's on all 30 slots."""
    spec = MonteCarloSpec(network=paper_net, runs=3)
    seeds = episode_seeds(0, 3)
    episodes = [build_episode(spec, s) for s in seeds]
    factory = make_hook_factory(method, TacticalOptions(), paper_net, spec.sim)
    assert factory is not None
    assert method == "rule" or all(isinstance(h, MarlHook) for h in factory(episodes, seeds))
    hooks = [Checked(h) for h in factory(episodes, seeds) if isinstance(h, PolicyHook)]
    assert len(hooks) == 1
    Simulator(paper_net, spec.sim).run(episodes, hooks)
    assert hooks[0].decisions > 50
    assert hooks[0].packed > 0  # some decisions saw fewer columns than slots
