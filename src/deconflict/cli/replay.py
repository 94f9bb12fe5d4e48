"""``deconflict replay``: animate one recorded episode of a run directory."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.checks import Range
from deconflict.cli import app
from deconflict.cli.common import console, output_path, ranged

REPLAY_FORMATS = (".gif", ".html")
"""What ``--out`` may end with (``deconflict.plots.replay.REPLAY_FORMATS``, without its imports)."""
EPISODE = Range(0)
EVERY_S = Range(0, 3600, lo_open=True, unit="s")
FPS = Range(1, 100)
TRAIL_S = Range(0, 86_400, unit="s")

RunDirArg = Annotated[
    Path, typer.Argument(help="Run directory written by `deconflict simulate --trajectories`.")
]
OutOpt = Annotated[
    Path, typer.Option(help="File to write: .gif (animation) or .html (player with a slider).")
]
EveryOpt = Annotated[float, ranged(EVERY_S, "Simulated time between frames (s).", "--every")]
TrailOpt = Annotated[float, ranged(TRAIL_S, "Trail behind each aircraft (s).", "--trail")]


@app.command("replay")
def replay(
    run_dir: RunDirArg,
    episode: Annotated[int, ranged(EPISODE, "Episode of the run to replay.")] = 0,
    out: OutOpt = Path("replay.gif"),
    every_s: EveryOpt = 5.0,
    fps: Annotated[int, ranged(FPS, "Frames per second of the animation.")] = 10,
    trail_s: TrailOpt = 60.0,
    labels: Annotated[
        bool,
        typer.Option(
            help="Write flight ids beside the aircraft (episodes of more than 100 flights are "
            "drawn without them)."
        ),
    ] = True,
) -> None:
    """Animated map of one episode: routes, resources, aircraft coloured by separation state."""
    from deconflict.plots.recorded import load_recorded_episode
    from deconflict.plots.replay import save_replay

    output_path(out, "the replay", REPLAY_FORMATS)
    record = load_recorded_episode(run_dir, episode)
    frames = save_replay(record, out, every_s=every_s, fps=fps, trail_s=trail_s, labels=labels)
    console.print(
        f"episode {episode} of {run_dir}: {frames} frames "
        f"({record.t_s[-1]:.0f} s simulated) written to {out}"
    )
