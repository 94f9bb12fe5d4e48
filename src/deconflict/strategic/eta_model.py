"""ETA-uncertainty model: how far actual passage times stray from the planned ones, and the
buffers that model sizes for robust plans.

**The model.** For every flight and every waypoint of its route (each resource is one; so are
the origin and the destination), the error e = t_actual − t_planned of its passage there, with
t_planned = R + s / v (planned release R, arc length s, nominal cruise speed v). The errors are
kept as an empirical distribution (100 quantiles) in bins of τ = s / v, the planned time since
release. Why τ rather than one distribution per resource:

- the sources of error act along the flight, not at a place: a departure error is common to
  every point of a flight, and a speed factor 1 + g adds about −g·τ, so the spread grows with τ;
- a model in τ covers every point where two trajectories meet, crossings of legs without a
  resource included, which per-resource quantiles would leave unmodelled;
- what a tactical method adds (rule-based holds and slow-downs) is part of e, and is learnt with
  it under the tactical method named in the model's provenance.

**The buffers.** Flights i and j conflict on legs (a, b) when their actual release offset
δ + e_j − e_i falls in that leg pair's forbidden interval (lo, hi) (:mod:`.pairs`). The robust
plan keeps δ outside (lo − b, hi + b), with b the q-quantile of |e_j − e_i| for independent
draws of e_i and e_j at the τ where each leaves its leg (e spreads with τ, so a leg's end is its
worst point). That is a chance constraint per leg pair: under the learnt distribution the pair
meets inside D there with probability at most 1 − q. The widened intervals contain the nominal
ones, so a robust plan also keeps D on the nominal trajectories (the constraint it strengthens).

The file is JSON with its provenance (network name and geometry hash, tactical method,
uncertainty, runs, seed); a model learnt on another network, tactical method or uncertainty
than the run that uses it is refused, naming both.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from deconflict.errors import InputError

if TYPE_CHECKING:
    import numpy as np

    from deconflict.airspace.network import Network

FORMAT = "deconflict-eta-model/1"
"""The ``format`` field of a model file."""
LEVELS = tuple(round(0.005 + 0.01 * k, 3) for k in range(100))
"""Quantile levels stored per τ bin (100 equal-weight points of the error distribution)."""
DEFAULT_BIN_S = 60.0
"""Width of a τ bin [s]."""
MIN_BIN_SAMPLES = 20
"""A bin with fewer errors takes the quantiles of the nearest fuller bin below it (above for
the first)."""


def network_hash(network: Network) -> str:
    """A short hash of the network's geometry (route ids, waypoints and coordinates to 1 mm)."""
    data = [
        [r.id, list(r.waypoint_ids), [[round(float(c), 3) for c in xy] for xy in r.xy_m]]
        for r in network.routes
    ]
    return hashlib.sha256(json.dumps(data).encode()).hexdigest()[:16]


def _uncertainty_text(u: dict[str, Any]) -> str:
    dist = u.get("departure", "none")
    parts = []
    if dist != "none":
        parts.append(f"departures {dist}({u['departure_mean_s']:g}, {u['departure_sd_s']:g} s)")
    if u.get("speed_factor_sd"):
        parts.append(f"speed ±{u['speed_factor_sd']:.0%}")
    return ", ".join(parts) or "none"


@dataclass(frozen=True)
class EtaModel:
    """Empirical passage-time errors by planned time since release, with their provenance."""

    bin_s: float
    """Width of a τ bin [s]; bin k holds τ in [k·bin_s, (k+1)·bin_s); the last bin also
    holds every later τ."""
    quantiles_s: tuple[tuple[float, ...], ...]
    """Per bin, the error quantiles at :data:`LEVELS` [s] (actual − planned; late > 0)."""
    samples: tuple[int, ...]
    """Errors observed per bin (before a thin bin borrows its neighbour's quantiles)."""
    provenance: dict[str, Any]
    """Where the errors come from: ``network``, ``network_hash``, ``tactical``,
    ``uncertainty`` (the Uncertainty fields), ``strategic``, ``runs``, ``seed``."""

    # ------------------------------------------------------------------ fitting

    @classmethod
    def fit(
        cls,
        tau_s: np.ndarray,
        error_s: np.ndarray,
        provenance: dict[str, Any],
        bin_s: float = DEFAULT_BIN_S,
    ) -> EtaModel:
        """The model of errors ``error_s`` observed at planned times ``tau_s`` (both (m,) [s])."""
        import numpy as np

        tau, err = np.asarray(tau_s, dtype=float), np.asarray(error_s, dtype=float)
        ok = np.isfinite(tau) & np.isfinite(err) & (tau >= 0)
        tau, err = tau[ok], err[ok]
        if err.size < MIN_BIN_SAMPLES:
            raise InputError(
                f"an ETA model needs at least {MIN_BIN_SAMPLES} observed passages (got "
                f"{err.size}): learn it from more runs"
            )
        n_bins = int(tau.max() // bin_s) + 1
        which = np.minimum((tau // bin_s).astype(np.int64), n_bins - 1)
        counts = np.bincount(which, minlength=n_bins)
        rows: list[tuple[float, ...] | None] = [
            tuple(np.quantile(err[which == k], LEVELS).round(4).tolist())
            if counts[k] >= MIN_BIN_SAMPLES
            else None
            for k in range(n_bins)
        ]
        first = next((r for r in rows if r is not None), None)
        if first is None:  # every bin is thin: one distribution for all of them
            rows = [tuple(np.quantile(err, LEVELS).round(4).tolist())] * n_bins
        filled, last = [], first
        for r in rows:
            last = r if r is not None else last
            filled.append(last)
        return cls(float(bin_s), tuple(filled), tuple(counts.tolist()), dict(provenance))  # type: ignore[arg-type]

    # ------------------------------------------------------------------ files

    def to_dict(self) -> dict[str, Any]:
        """Plain data for JSON."""
        return {
            "format": FORMAT,
            "model": "empirical quantiles of actual - planned passage time by planned time "
            "since release",
            "provenance": self.provenance,
            "bin_s": self.bin_s,
            "levels": list(LEVELS),
            "samples": list(self.samples),
            "quantiles_s": [list(r) for r in self.quantiles_s],
        }

    def save(self, path: Path) -> None:
        """Write the model as JSON."""
        path.write_text(json.dumps(self.to_dict(), indent=1) + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: Path) -> EtaModel:
        """Read a model file; a missing, unreadable or malformed file is an :class:`InputError`
        naming it and the field."""
        where = f"--eta-model {path}"
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError(
                f"{where}: no such file; learn one with 'deconflict eta-model --out {path}'"
            ) from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"{where}: not a readable JSON ETA model ({exc})") from None
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise InputError(f"{where}: field 'format' must be '{FORMAT}'")
        bin_s, rows, samples = data.get("bin_s"), data.get("quantiles_s"), data.get("samples")
        prov = data.get("provenance")
        if not isinstance(bin_s, int | float) or not (math.isfinite(bin_s) and bin_s > 0):
            raise InputError(f"{where}: field 'bin_s' must be a number > 0 (got {bin_s!r})")
        if data.get("levels") != list(LEVELS):
            raise InputError(f"{where}: field 'levels' must be the 100 levels 0.005 … 0.995")
        if not isinstance(rows, list) or not rows:
            raise InputError(f"{where}: field 'quantiles_s' must be a non-empty list of bins")
        for k, row in enumerate(rows):
            ok = isinstance(row, list) and len(row) == len(LEVELS)
            ok = ok and all(isinstance(v, int | float) and math.isfinite(v) for v in row)
            if not ok or any(b < a for a, b in zip(row, row[1:], strict=False)):
                raise InputError(
                    f"{where}: field 'quantiles_s' bin {k} must be {len(LEVELS)} finite, "
                    "non-decreasing numbers"
                )
        if not isinstance(samples, list) or len(samples) != len(rows):
            raise InputError(f"{where}: field 'samples' must give one count per bin")
        if not isinstance(prov, dict) or not all(
            k in prov for k in ("network", "network_hash", "tactical", "uncertainty")
        ):
            raise InputError(
                f"{where}: field 'provenance' must name network, network_hash, tactical and "
                "uncertainty"
            )
        return cls(
            float(bin_s), tuple(tuple(float(v) for v in r) for r in rows), tuple(samples), prov
        )

    # ------------------------------------------------------------------ provenance

    def check_matches(
        self,
        source: str,
        network: Network | None = None,
        tactical: str | None = None,
        uncertainty: dict[str, Any] | None = None,
    ) -> None:
        """Refuse the model for a run on another network, tactical method or uncertainty,
        naming both (the ones not given are not checked)."""
        p = self.provenance
        if network is not None and (
            p["network"] != network.name or p["network_hash"] != network_hash(network)
        ):
            raise InputError(
                f"--eta-model {source} was learnt on network '{p['network']}' (geometry "
                f"{p['network_hash']}), but this run flies '{network.name}' (geometry "
                f"{network_hash(network)}): learn a model on this network"
            )
        if tactical is not None and p["tactical"] != tactical:
            raise InputError(
                f"--eta-model {source} was learnt under tactical method '{p['tactical']}', but "
                f"this run uses '{tactical}': learn a model with --tactical {tactical}"
            )
        if uncertainty is not None:
            theirs = {k: float(v) if k != "departure" else v for k, v in p["uncertainty"].items()}
            ours = {k: float(v) if k != "departure" else v for k, v in uncertainty.items()}
            if theirs != ours:
                raise InputError(
                    f"--eta-model {source} was learnt under uncertainty "
                    f"'{_uncertainty_text(p['uncertainty'])}', but this run flies under "
                    f"'{_uncertainty_text(uncertainty)}': learn a model with the same "
                    "--departure-error and --speed-factor-sd"
                )

    # ------------------------------------------------------------------ buffers

    def bin_of(self, tau_s: np.ndarray) -> np.ndarray:
        """The τ bin of each planned time since release (same shape) [int]."""
        import numpy as np

        k = np.floor(np.maximum(np.asarray(tau_s, dtype=float), 0.0) / self.bin_s)
        return np.minimum(k, len(self.quantiles_s) - 1).astype(np.int64)

    def error_quantile(self, tau_s: np.ndarray, q: float) -> np.ndarray:
        """The q-quantile of the passage-time error at planned times ``tau_s`` [s]."""
        import numpy as np

        table = np.asarray(self.quantiles_s)
        return np.array([np.interp(q, LEVELS, row) for row in table])[self.bin_of(tau_s)]

    def pair_buffer_table(self, q: float) -> np.ndarray:
        """The q-quantile of |e_j − e_i| for independent e_i in bin a and e_j in bin b,
        shape (n_bins, n_bins) [s] (from the 100 × 100 equal-weight differences)."""
        import numpy as np

        table = np.asarray(self.quantiles_s)
        diff = np.abs(table[:, None, :, None] - table[None, :, None, :])
        return np.quantile(diff.reshape(len(table), len(table), -1), q, axis=-1)

    def pair_buffers(self, q: float) -> PairBuffers:
        """The buffer function of :func:`.conflictfree.first_come_releases` at quantile q."""
        return PairBuffers(self, q, self.pair_buffer_table(q))


@dataclass(frozen=True)
class PairBuffers:
    """Buffers b(τ_i, τ_j) = q-quantile of |e_j − e_i|, looked up by τ bin."""

    model: EtaModel
    q: float
    """Quantile of the pair's relative error that the buffer covers."""
    table_s: np.ndarray
    """(n_bins, n_bins) [s], see :meth:`EtaModel.pair_buffer_table`."""

    @property
    def max_s(self) -> float:
        """The largest buffer [s] (how far a widened interval reaches beyond the nominal one)."""
        return float(self.table_s.max())

    def __call__(self, tau_i_s: np.ndarray, tau_j_s: np.ndarray) -> np.ndarray:
        """Buffer [s] per element of the broadcast of ``tau_i_s`` and ``tau_j_s``."""
        return self.table_s[self.model.bin_of(tau_i_s), self.model.bin_of(tau_j_s)]
