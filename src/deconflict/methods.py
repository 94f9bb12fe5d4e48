"""Tactical methods by name: the table that joins the rule-based and the learned policies.

A tactical method is built into a :data:`~deconflict.sim.state.HookFactory`: for each batch
of episodes it makes the decision hooks that give speed advisories. ``none`` makes no hooks
(aircraft fly their cruise speed).

Why here, one layer above :mod:`deconflict.rl`: the table names ``marl``, the learned
policy of :mod:`deconflict.rl.inference`, and ``rl`` builds on ``tactical`` (the policy
protocol, intruder detection, :class:`~deconflict.tactical.options.TacticalOptions`). Kept
in ``tactical`` it closed the cycle tactical → rl → tactical, hidden behind a lazy import;
above both, every import goes down. Its name is what it registers, the ``--tactical``
methods, as the CLI and :class:`~deconflict.experiments.config.RunConfig` call them
(``policies`` would read as a second home for :mod:`deconflict.tactical.policy`). One table
and one function make a module, not a package.
"""

from __future__ import annotations

from collections.abc import Callable

from deconflict.airspace.network import Network
from deconflict.errors import InputError
from deconflict.rl.inference import build_marl
from deconflict.sim.simulator import SimConfig
from deconflict.sim.state import HookFactory
from deconflict.tactical.options import TacticalOptions
from deconflict.tactical.rule import build_rule

TacticalBuilder = Callable[[TacticalOptions, Network, SimConfig], HookFactory | None]
"""Makes a method's hook factory for a network and simulation settings."""


def _none(options: TacticalOptions, network: Network, sim: SimConfig) -> HookFactory | None:
    # No hooks at all: the same as a policy that always holds
    # (:class:`~deconflict.tactical.policy.HoldPolicy`), without the per-decision work.
    return None


TACTICAL_METHODS: dict[str, TacticalBuilder] = {
    "none": _none,
    "rule": build_rule,
    "marl": build_marl,
}
"""Tactical method builders by name."""


def make_hook_factory(
    method: str, options: TacticalOptions, network: Network, sim: SimConfig
) -> HookFactory | None:
    """The hook factory of tactical ``method`` (None for ``none``)."""
    if method not in TACTICAL_METHODS:
        raise InputError(
            f"unknown tactical method '{method}': use one of {', '.join(sorted(TACTICAL_METHODS))}"
        )
    return TACTICAL_METHODS[method](options, network, sim)
