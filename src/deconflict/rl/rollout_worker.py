"""The rollout side of training: flying episodes with the sampling policy, in this process or
in the second process of a pipelined run (which follows its parent and dies with it)."""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import Any

import numpy as np
import torch

from deconflict.airspace import Network, load_scenario
from deconflict.airspace.union import NetworkUnion, side_by_side
from deconflict.errors import WorkerDied
from deconflict.metrics import episode_table, event_table, flight_table
from deconflict.rl.mdp import DecisionProcess, interval_passes, nominal_time_s
from deconflict.rl.mixture import mixture_scenarios
from deconflict.rl.model import PolicySpec
from deconflict.rl.network import AttentionActorCritic, NetworkConfig
from deconflict.rl.observations import INTRUDER_FEATURES, OWN_FEATURES, Scales
from deconflict.rl.rollout import TrainingHook
from deconflict.rl.train_config import TrainConfig
from deconflict.rl.warm_start import adopt
from deconflict.sim import Episode, SimConfig, Simulator
from deconflict.tactical.detection import IntruderDetector
from deconflict.threads import limit_threads


def policy_spec(network: Network, cfg: TrainConfig, sim: SimConfig) -> PolicySpec:
    """Observation settings and network sizes of a run (stored in every model file)."""
    longest = float(max(r.length_m for r in network.routes))
    return PolicySpec(
        detection=cfg.detection,
        range_m=cfg.range_m,
        k_max=cfg.k_max,
        scales=Scales.of(longest, cfg.range_m, sim.nmac_m, network.aircraft),
        network=NetworkConfig(
            len(OWN_FEATURES),
            len(INTRUDER_FEATURES),
            cfg.width,
            separate_critic=cfg.ppo.separate_critic,
        ),
        decision_interval_s=sim.decision_interval_s,
        dt_s=sim.dt_s,
    )


class RolloutRunner:
    """Flies episodes with the sampling policy: the simulator, detector and a network."""

    def __init__(self, cfg: TrainConfig) -> None:
        self.cfg = cfg
        names = [cfg.scenario] if cfg.mixture is None else mixture_scenarios(cfg.mixture)
        self.union: NetworkUnion = side_by_side([load_scenario(name) for name in names])
        """The run's networks side by side (one network unless a mixture names several)."""
        self.network = self.union.network
        self.sim_config = cfg.sim_config()
        self.simulator = Simulator(self.network, self.sim_config)
        self.detector = IntruderDetector(self.network, cfg.detection, cfg.range_m, cfg.k_max)
        self.spec = policy_spec(self.network, cfg, self.sim_config)
        self.init_state: dict[str, Any] | None = None
        """Warm start: the initial model's weights (its scales are in ``spec``)."""
        if cfg.init_model is not None:
            self.spec, self.init_state = adopt(self.spec, cfg.init_model)

    def run(
        self, net: AttentionActorCritic, episodes: list[Episode], generator: torch.Generator
    ) -> tuple[Any, dict[str, float]]:
        """(rollout, separation counts) of ``episodes`` flown with ``net`` sampling actions."""
        batch = self.simulator.start(episodes)
        process = DecisionProcess(
            self.detector,
            self.spec.scales,
            self.network.aircraft,
            self.cfg.reward,
            nominal_time_s(self.simulator.routes, batch.state),
            retire_overtime=self.cfg.retire_overtime,
        )
        hook = TrainingHook(net, process, generator)
        weights = self.cfg.reward
        while not batch.done:
            if batch.at_decision:
                batch.apply(hook(batch.t_s, batch.state, interval_passes(batch, weights)))
            batch.step()
        roll = hook.finish(batch.state, interval_passes(batch, weights))
        return roll, _separation_counts(batch.finish(), self.network, self.sim_config)


class RolloutWorkerDied(WorkerDied):
    """The second process of a pipelined run ended (killed, out of memory)."""


def rollout_seed(seed: int, update: int) -> int:
    """Seed of the action-sampling generator of update ``update`` (pipelined runs)."""
    return int(np.random.SeedSequence([seed, update, 7]).generate_state(1, np.uint64)[0] >> 1)


PARENT_POLL_S = 0.2
"""How often the rollout worker checks that the training process is still there [s]."""


def _exit_with_parent(parent: int) -> None:
    """End this process, quietly, as soon as ``parent`` is gone (killed, even by SIGKILL,
    which runs no clean-up there): it is then no longer this process's parent."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(0)


def _rollout_worker(
    conn: Any, cfg_json: dict[str, Any], pool: list[Episode], parent: int | None = None
) -> None:
    """Second process of a pipelined run: fly each request, send back the rollout.

    It follows its parent: Ctrl-C goes to the parent alone (which then stops this one), a
    parent that dies ends it within :data:`PARENT_POLL_S`, and a closed pipe ends it quietly.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent or os.getppid(),), daemon=True).start()
    limit_threads(torch_too=True)
    cfg = TrainConfig.from_json(cfg_json)
    runner = RolloutRunner(cfg)
    net = AttentionActorCritic(runner.spec.network)
    try:
        while True:
            request = conn.recv()
            if request is None:
                break
            t0 = time.perf_counter()
            net.load_state_dict(request["weights"])
            generator = torch.Generator().manual_seed(request["seed"])
            roll, counts = runner.run(net, [pool[k] for k in request["picks"]], generator)
            conn.send((roll, counts, time.perf_counter() - t0))
    except (EOFError, OSError):  # the training process closed the pipe or died: nothing to do
        return


def _episode_counts(result: Any, network: Network, sim: SimConfig) -> Any:
    """Per-episode table of a batch (separation counts, flight hours, delays)."""
    flights = flight_table(result, network)
    return episode_table(flights, event_table(result), sim.steps_per_decision, len(result.episodes))


def _separation_counts(result: Any, network: Network, sim: SimConfig) -> dict[str, float]:
    flights = flight_table(result, network)
    table = episode_table(
        flights, event_table(result), sim.steps_per_decision, len(result.episodes)
    )
    return {
        "nmac_pair_steps": float(table["nmac_pair_steps"].sum()),
        "lowc_pair_steps": float(table["lowc_pair_steps"].sum()),
        "nmac_encounters": float(table["nmac_encounters"].sum()),
        "flight_hours": float(table["flight_hours"].sum()),
        "airborne_delay_s": float(flights["airborne_delay_s"].mean()),
    }
