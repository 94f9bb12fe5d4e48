"""One recorded episode of a run directory: trajectories, flights, events, network.

``deconflict simulate --trajectories`` writes ``trajectories_<first>.npz``
(one file per batch: ``t_s``, ``xy_m`` (n_t, batch, n_max, 2), ``speed_mps``
(n_t, batch, n_max), ``first_episode``) beside ``config.json``,
``flights.csv`` and ``events.csv``. The replay and the speed curves are drawn
from these files only, never from a live simulation.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from deconflict.airspace import Network, load_scenario
from deconflict.errors import InputError

_TRAJ = re.compile(r"trajectories_(\d+)\.npz$")


@dataclass(frozen=True)
class RecordedEpisode:
    """Everything saved about one episode; per-flight arrays are indexed by flight slot."""

    run_dir: Path
    """Run directory it was read from."""
    episode: int
    """Episode number in the run."""
    network: Network
    """Network the episode was flown on."""
    t_s: np.ndarray
    """Sample times, (n_t,) [s]."""
    xy_m: np.ndarray
    """Positions, (n_t, n, 2) [m]; NaN while a flight is not airborne."""
    speed_mps: np.ndarray
    """Speeds, (n_t, n) [m/s]; NaN while a flight is not airborne."""
    flights: pd.DataFrame
    """This episode's rows of ``flights.csv``, in slot order (n rows)."""
    events: pd.DataFrame
    """This episode's rows of ``events.csv`` (separation events, exact)."""
    thresholds_m: tuple[float, float, float]
    """(LoWC, NMAC, MAC) thresholds the run used [m]."""
    dt_s: float
    """Integration step [s]; sample k is the state at ``k * dt_s``."""
    label: str
    """Short description of the run's methods, for titles."""

    @property
    def flight_ids(self) -> list[str]:
        """Flight ids in slot order."""
        return [str(f) for f in self.flights["flight_id"]]


def read_run_config(run_dir: Path) -> dict[str, Any]:
    """The ``config.json`` of a run directory.

    Raises:
        InputError: the folder is missing or was not written by ``deconflict simulate``.
    """
    path = Path(run_dir) / "config.json"
    if Path(run_dir).is_file():
        raise InputError(
            f"'{run_dir}' is a file: give the run directory that holds it "
            f"('{Path(run_dir).parent}', written by `deconflict simulate --trajectories`)"
        )
    if not Path(run_dir).is_dir():
        raise InputError(f"run directory '{run_dir}' does not exist")
    if not path.is_file():
        raise InputError(
            f"'{run_dir}' is not a run directory (no config.json): give a folder "
            "written by `deconflict simulate`"
        )
    return dict(json.loads(path.read_text(encoding="utf-8")))


def run_label(config: dict[str, Any]) -> str:
    """E.g. ``tactical rule (paper, forward) · strategic milp C=4``."""
    tac, strat = config.get("tactical", {}), config.get("strategic", {})
    method = tac.get("method", "?")
    if method == "none":
        tactical = "no tactical"
    else:
        detail = ", ".join(str(x) for x in (tac.get("preset"), tac.get("detection")) if x)
        tactical = f"tactical {method}" + (f" ({detail})" if detail else "")
    cap = strat.get("capacity")
    strategic = f"strategic {strat.get('method', '?')}" + (f" C={cap}" if cap is not None else "")
    return f"{tactical} · {strategic}"


def _rerun_hint(run_dir: Path) -> str:
    try:
        argv = json.loads((run_dir / "manifest.json").read_text(encoding="utf-8"))["command"]
    except (OSError, ValueError, KeyError, TypeError):
        argv = None
    if isinstance(argv, list) and len(argv) > 1 and argv[1] == "simulate":
        return "deconflict " + " ".join(str(a) for a in argv[1:]) + " --trajectories"
    return "deconflict simulate ... --trajectories"


def _trajectory_file(run_dir: Path, episode: int) -> tuple[Path, int]:
    files = sorted(
        (int(m.group(1)), p)
        for p in run_dir.glob("trajectories_*.npz")
        if (m := _TRAJ.search(p.name))
    )
    if not files:
        raise InputError(
            f"run '{run_dir}' did not record trajectories, which replays and speed curves need: "
            f"re-run it with them, e.g. `{_rerun_hint(run_dir)}`"
        )
    starts = [first for first, _ in files]
    k = int(np.searchsorted(starts, episode, side="right")) - 1
    if episode < 0 or k < 0:
        raise InputError(f"episode must be >= 0 (got {episode})")
    return files[k][1], files[k][0]


def load_recorded_episode(run_dir: str | Path, episode: int = 0) -> RecordedEpisode:
    """Read episode ``episode`` of a run directory.

    Raises:
        InputError: not a run directory, no trajectories recorded (the message says how
            to re-run with them), or no such episode.
    """
    run_dir = Path(run_dir)
    config = read_run_config(run_dir)
    path, first = _trajectory_file(run_dir, episode)
    with np.load(path) as data:
        batch = data["xy_m"].shape[1]
        if episode - first >= batch:
            raise InputError(
                f"run '{run_dir}' has no episode {episode}: it recorded episodes "
                f"0 to {config.get('runs', first + batch) - 1}"
            )
        xy = np.asarray(data["xy_m"][:, episode - first], dtype=float)
        speed = np.asarray(data["speed_mps"][:, episode - first], dtype=float)
        t_s = np.asarray(data["t_s"], dtype=float)
    flights = pd.read_csv(run_dir / "flights.csv")
    flights = flights[flights["episode"] == episode].sort_values("flight_index")
    events_path = run_dir / "events.csv"
    events = pd.read_csv(events_path) if events_path.is_file() else pd.DataFrame()
    if not events.empty:
        events = events[events["episode"] == episode].reset_index(drop=True)
    n = len(flights)
    xy, speed = xy[:, :n], speed[:, :n]
    flying = np.flatnonzero(~np.isnan(speed).all(axis=1))
    end = int(flying[-1]) + 2 if flying.size else 1
    sim = config.get("sim", {})
    return RecordedEpisode(
        run_dir=run_dir,
        episode=episode,
        network=load_scenario(config["scenario_source"]),
        t_s=t_s[:end],
        xy_m=xy[:end],
        speed_mps=speed[:end],
        flights=flights.reset_index(drop=True),
        events=events,
        thresholds_m=(
            float(sim.get("lowc_m", 500.0)),
            float(sim.get("nmac_m", 150.0)),
            float(sim.get("mac_m", 10.0)),
        ),
        dt_s=float(sim.get("dt_s", 1.0)),
        label=run_label(config),
    )
