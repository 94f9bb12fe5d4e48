"""``.scn`` export of one episode of an experiment, with its advisories when a policy flies.

The episode is the one our engine flies as run ``run`` of the experiment (the same seed
child, demand table, plan and cruise speeds). With a tactical method, our engine flies it
and an :class:`AdvisoryRecorder` keeps every commanded speed the policy changed, which the
file then carries as time-stamped ``SPD`` commands: BlueSky replays the advisories as
issued (open loop), so a replay shows what the policy did, not how it would react to
BlueSky's own dynamics; ``deconflict bluesky run`` closes that loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from deconflict.bluesky.geo import GeoFrame
from deconflict.bluesky.scn import Advisory, ScnSettings, acid, episode_lines, format_scn
from deconflict.experiments.experiment import ExperimentConfig
from deconflict.experiments.montecarlo import build_episode, episode_seeds
from deconflict.sim.simulator import Simulator
from deconflict.sim.state import Controls, Episode, TrafficState
from deconflict.units import KT_TO_MPS


@dataclass
class AdvisoryRecorder:
    """A decision hook that changes nothing and records every changed commanded speed.

    Placed after the policy's hooks, it sees the commands the simulator has just applied
    (clipped to the envelope), so what it records is what the aircraft were told.
    """

    advisories: list[Advisory] = field(default_factory=list)
    _last: np.ndarray | None = None

    def __call__(self, t_s: float, state: TrafficState) -> Controls | None:
        """Record the changes since the last decision (episode 0 of the batch)."""
        target = state.target_mps[0]
        last = state.cruise_mps[0] if self._last is None else self._last
        changed = np.flatnonzero(state.airborne[0] & (np.abs(target - last) > 1e-9))
        self.advisories += [Advisory(t_s, int(s), float(target[s])) for s in changed]
        self._last = target.copy()
        return None


@dataclass(frozen=True)
class Export:
    """An exported episode."""

    text: str
    """The ``.scn`` file."""
    episode: Episode
    """The episode it flies."""
    advisories: tuple[Advisory, ...]
    """Speed advisories it carries."""


def export_episode(
    cfg: ExperimentConfig, frame: GeoFrame, settings: ScnSettings, run: int = 0
) -> Export:
    """The ``.scn`` text of run ``run`` of ``cfg``."""
    net = cfg.load_network()
    spec = cfg.build(net)
    seq = episode_seeds(cfg.seed, 1, run)[0]
    episode = build_episode(spec, seq)
    recorder = AdvisoryRecorder()
    if spec.hooks is not None:
        hooks = [*spec.hooks([episode], [seq]), recorder]
        Simulator(net, spec.sim).run([episode], hooks)
    lines = episode_lines(episode, net, frame, settings, recorder.advisories)
    speeds = episode.schedule.cruise_speed_mps
    assert speeds is not None  # build_episode draws them
    header = [
        f"deconflict export: scenario {net.name}, run {run} of seed {cfg.seed}, strategic "
        f"{cfg.strategic_method}"
        + (f" C={cfg.strategic.capacity}" if cfg.strategic.capacity is not None else "")
        + f", tactical {cfg.tactical_method} ({len(recorder.advisories)} advisories, open loop)",
        f"frame origin {frame.lat0:.6f},{frame.lon0:.6f}; altitude {settings.altitude_ft:g} ft; "
        "speeds are CAS [kt] of our true airspeeds",
        "BlueSky: IC this file; flights are deleted when they pass their destination",
        *[
            f"{acid(k)} = {fid} route {net.routes[int(r)].id} cruise "
            f"{v / KT_TO_MPS:.1f} kt TAS, released {t:.2f} s"
            for k, (fid, r, v, t) in enumerate(
                zip(
                    episode.schedule.flight_id,
                    episode.schedule.route,
                    speeds,
                    episode.release_s,
                    strict=True,
                )
            )
        ],
    ]
    return Export(format_scn(lines, header), episode, tuple(recorder.advisories))
