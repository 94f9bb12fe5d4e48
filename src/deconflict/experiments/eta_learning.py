"""Learn an ETA-uncertainty model (:mod:`deconflict.strategic.eta_model`) from simulated
episodes: each flight's actual passage time at every waypoint of its route against the
planned one, under a configuration's plan, tactical method and uncertainty.

Passage times are read from the recorded trajectories: each recorded position is projected on
its route to its arc length, and the time at a waypoint's arc length is interpolated inside the
step that reaches it (linearly: within a second of a turn, off by a few hundredths of a
second). This holds for any tactical method that changes speed along the route, holds included.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from deconflict.experiments.experiment import ExperimentConfig
from deconflict.experiments.montecarlo import episode_seeds, plan_episode
from deconflict.sim.routes import RouteTable
from deconflict.sim.simulator import SimResult, Simulator
from deconflict.sim.state import Episode
from deconflict.strategic.eta_model import DEFAULT_BIN_S, EtaModel, network_hash

LEARN_BATCH = 32
"""Episodes simulated together while learning (recorded trajectories take memory)."""


def _crossing_times(t_s: np.ndarray, s_m: np.ndarray, at_m: np.ndarray) -> np.ndarray:
    """First time at which the non-decreasing distance ``s_m`` (at times ``t_s``) reaches each
    of ``at_m``, linearly inside the step; NaN where it never does."""
    if s_m.size < 2:
        return np.full(at_m.shape, np.nan)
    k = np.searchsorted(s_m, at_m, side="left")
    ok = (k >= 1) & (k < s_m.size)
    k = np.clip(k, 1, max(s_m.size - 1, 1))
    s0, s1, t0, t1 = s_m[k - 1], s_m[k], t_s[k - 1], t_s[k]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = t0 + (at_m - s0) * (t1 - t0) / (s1 - s0)
    return np.where(ok, t, np.nan)


def _arc_length(routes: RouteTable, r: int, xy_m: np.ndarray) -> np.ndarray:
    """Arc length along route ``r`` of positions on it, (k, 2) -> (k,) [m]: the projection on
    the nearest leg (positions lie on their route; a tactical method changes only speed)."""
    n = int(routes.n_legs[r])
    start = routes.vertices_m[r, :n]  # (L, 2)
    unit = routes.direction[r, :n]
    length = np.diff(routes.cumulative_m[r, : n + 1])
    rel = xy_m[:, None, :] - start[None]  # (k, L, 2)
    along = np.clip(np.einsum("kld,ld->kl", rel, unit), 0.0, length)
    off = np.hypot(*(rel - along[..., None] * unit[None]).transpose(2, 0, 1))
    leg = np.argmin(off, axis=1)
    rows = np.arange(len(xy_m))
    return routes.cumulative_m[r, leg] + along[rows, leg]


def passage_errors(
    result: SimResult, planned: list[Episode], routes: RouteTable
) -> tuple[np.ndarray, np.ndarray]:
    """(τ, e) of every passage of a batch [s]: planned time since release at each waypoint
    (origin included) and actual − planned passage time there. ``result`` must hold recorded
    trajectories; ``planned`` gives each episode's nominal schedule and planned releases."""
    rec = result.trajectories
    if rec is None:
        raise ValueError("passage_errors needs recorded trajectories")
    st = result.state
    taus, errs = [], []
    for b, ep in enumerate(planned):
        speeds = np.asarray(ep.schedule.cruise_speed_mps, dtype=float)
        for n in range(len(ep.schedule)):
            depart = st.depart_s[b, n]
            if np.isnan(depart):
                continue
            r = int(st.route[b, n])
            cum = routes.cumulative_m[r]
            at = cum[np.isfinite(cum)]
            xy = rec.xy_m[:, b, n].astype(float)
            air = ~np.isnan(xy[:, 0])
            t = np.concatenate(([depart], rec.t_s[air]))
            path = xy[air]
            s = np.concatenate(([0.0], _arc_length(routes, r, path)))
            if not np.isnan(st.arrive_s[b, n]):
                t, s = np.append(t, st.arrive_s[b, n]), np.append(s, at[-1])
            actual = _crossing_times(t, np.maximum.accumulate(s), at[1:])
            tau = at / speeds[n]
            taus.append(tau)
            errs.append(np.concatenate(([depart], actual)) - (ep.release_s[n] + tau))
    if not taus:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(taus), np.concatenate(errs)


def provenance(cfg: ExperimentConfig, network_name: str, geometry: str) -> dict[str, Any]:
    """What a model learnt under ``cfg`` records about where it comes from."""
    strategic = {k: v for k, v in dataclasses.asdict(cfg.strategic).items() if v is not None} | {
        "method": cfg.strategic_method
    }
    return {
        "network": network_name,
        "network_hash": geometry,
        "tactical": cfg.tactical_method,
        "uncertainty": dataclasses.asdict(cfg.uncertainty),
        "uncertainty_label": cfg.uncertainty.label(),
        "strategic": strategic,
        "demand": {
            "level": cfg.demand.level,
            "interval_s": cfg.demand.interval_s,
            "flights_per_route": cfg.demand.flights_per_route,
            "generator": cfg.demand.generator,
        },
        "runs": cfg.first_runs,
        "seed": cfg.seed,
    }


def learn_eta_model(cfg: ExperimentConfig, bin_s: float = DEFAULT_BIN_S) -> EtaModel:
    """Simulate ``cfg``'s runs and fit the passage-time errors of every flight."""
    spec = cfg.build()
    sim = dataclasses.replace(spec.sim, record_trajectories=True)
    simulator = Simulator(spec.network, sim)
    routes = RouteTable.from_network(spec.network)
    seeds = episode_seeds(spec.seed, spec.runs)
    taus, errs = [], []
    for k in range(0, len(seeds), LEARN_BATCH):
        batch = seeds[k : k + LEARN_BATCH]
        pairs = [plan_episode(spec, seq) for seq in batch]
        flown = [p[1] for p in pairs]
        hooks = spec.hooks(flown, batch) if spec.hooks else ()
        result = simulator.run(flown, hooks)
        tau, err = passage_errors(result, [p[0] for p in pairs], routes)
        taus.append(tau)
        errs.append(err)
    prov = provenance(cfg, spec.network.name, network_hash(spec.network))
    return EtaModel.fit(np.concatenate(taus), np.concatenate(errs), prov, bin_s)
