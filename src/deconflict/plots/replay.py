"""Animated replay of one recorded episode: routes, resources, aircraft, trails and the clock.

Aircraft are coloured by their worst separation state since the previous
frame: the exact separation-event log (``events.csv``, which no sampling can
miss) is combined with the pairwise distances at the frame itself.

Frames are rendered by blitting: the map, legend and axes are drawn once and
only the aircraft, trails, labels and clock are redrawn per frame, which is
an order of magnitude faster than redrawing the figure.
"""

from __future__ import annotations

import base64
import html
import io
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from deconflict.errors import InputError
from deconflict.plots.network import plot_network
from deconflict.plots.recorded import RecordedEpisode

STATE_NAMES = ("clear", "LoWC", "NMAC", "MAC")
"""Separation states, from none to the worst."""
STATE_COLORS = ("tab:green", "orange", "red", "black")
"""Marker colour of each separation state."""
MAX_LABELLED_FLIGHTS = 100
"""Episodes with more flights are drawn without flight ids (at city scale they hide the map)."""
REPLAY_FORMATS = (".gif", ".html")
"""Replay files: animated GIF, or a self-contained HTML page with a player (pause, scrub)."""


@dataclass(frozen=True)
class ReplayFrames:
    """What every frame shows, precomputed from a recorded episode."""

    index: np.ndarray
    """Sample index of each frame into the episode's arrays, (n_frames,)."""
    state: np.ndarray
    """Separation state per frame and flight (index into :data:`STATE_NAMES`), (n_frames, n)."""
    pairs: np.ndarray
    """Pairs inside LoWC, NMAC, MAC at or since the previous frame, (n_frames, 3) [int]."""


def separation_frames(record: RecordedEpisode, every_s: float = 5.0) -> ReplayFrames:
    """Frames every ``every_s`` seconds and each flight's worst separation state in them.

    Distances are taken frame by frame among the aircraft airborne in it, so memory follows
    the traffic in the air, not the square of the day's flights (a city day of 2,400 flights
    would need 35 GiB for all pairs of all frames at once).
    """
    stride = max(1, round(every_s / record.dt_s))
    index = np.arange(0, len(record.t_s), stride)
    n = record.xy_m.shape[1]
    levels = len(record.thresholds_m)
    events = _event_frames(record, index, stride)
    state = np.zeros((len(index), n), dtype=np.int64)
    pairs = np.zeros((len(index), levels), dtype=np.int64)
    for k, sample in enumerate(index):
        xy = record.xy_m[sample]  # (n, 2) [m]; NaN = not airborne
        live = np.flatnonzero(~np.isnan(xy[:, 0]))
        a, b = np.triu_indices(live.size, 1)
        dist = np.hypot(*(xy[live[a]] - xy[live[b]]).T)
        for lev, th in enumerate(record.thresholds_m):
            near = dist < th
            codes = live[a[near]] * n + live[b[near]]
            ev_a, ev_b, ev_level, k0, k1 = events
            logged = (k0 <= k) & (k < k1) & (ev_level >= lev)
            codes = np.union1d(
                codes, np.minimum(ev_a, ev_b)[logged] * n + np.maximum(ev_a, ev_b)[logged]
            )
            pairs[k, lev] = codes.size
            state[k, np.unique(np.concatenate([codes // n, codes % n]))] += 1
    return ReplayFrames(index, state, pairs)


def _event_frames(
    record: RecordedEpisode, index: np.ndarray, stride: int
) -> tuple[np.ndarray, ...]:
    """The logged events as (flight a, flight b, level, first frame, end frame): frame k
    (sample ``index[k]``) covers steps ``index[k] - stride`` to ``index[k] - 1``."""
    ev = record.events
    if ev.empty:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty, empty, empty
    level = ev["level"].map({"lowc": 0, "nmac": 1, "mac": 2}).to_numpy()
    lo = np.searchsorted(index - 1, ev["first_step"].to_numpy(), side="left")
    hi = np.searchsorted(index - stride, ev["last_step"].to_numpy(), side="right")
    return (
        ev["index_a"].to_numpy(dtype=np.int64),
        ev["index_b"].to_numpy(dtype=np.int64),
        level,
        lo,
        hi,
    )


class ReplayArtists:
    """The moving parts of the replay on one axes, updated frame by frame."""

    def __init__(
        self,
        record: RecordedEpisode,
        frames: ReplayFrames,
        ax: Axes,
        trail_s: float = 60.0,
        labels: bool = True,
        animated: bool = False,
    ) -> None:
        """Draw the static map and create the aircraft, trail, label and clock artists.

        With ``animated`` the moving artists are left out of ordinary draws, for blitting.
        """
        self.record, self.frames, self.ax = record, frames, ax
        self.trail = max(1, round(trail_s / record.dt_s))
        plot_network(record.network, ax)
        ax.set_title(f"{record.network.name}, episode {record.episode}\n{record.label}", fontsize=9)
        for name, color in zip(STATE_NAMES, STATE_COLORS, strict=True):
            ax.scatter([], [], s=30, c=color, label=f"aircraft: {name}")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0)
        n = record.xy_m.shape[1]
        self.trails = [ax.plot([], [], "-", color="0.45", lw=1, alpha=0.7)[0] for _ in range(n)]
        self.dots = ax.scatter(
            np.zeros(n), np.zeros(n), s=30, zorder=5, edgecolors="white", linewidths=0.5
        )
        self.labels = (
            [ax.text(0, 0, fid, fontsize=6, zorder=6) for fid in record.flight_ids]
            if labels and n <= MAX_LABELLED_FLIGHTS
            else []
        )
        # Outside the map, below the legend, where it hides nothing.
        self.clock = ax.text(
            1.01,
            0.0,
            _clock(0.0, 0, (0, 0, 0)),
            transform=ax.transAxes,
            ha="left",
            va="bottom",
            fontsize=8,
            family="monospace",
        )
        for artist in self.moving:
            artist.set_animated(animated)

    @property
    def moving(self) -> list[Artist]:
        """Artists that change from frame to frame, in drawing order."""
        return [*self.trails, self.dots, *self.labels, self.clock]

    def update(self, k: int) -> None:
        """Show frame ``k``."""
        i = int(self.frames.index[k])
        xy = self.record.xy_m[i] / 1000.0  # [km]
        flying = ~np.isnan(xy[:, 0])
        self.dots.set_offsets(np.where(flying[:, None], xy, np.nan))
        self.dots.set_facecolor([STATE_COLORS[s] for s in self.frames.state[k]])
        past = self.record.xy_m[max(0, i - self.trail) : i + 1] / 1000.0
        for f, line in enumerate(self.trails):
            line.set_data(past[:, f, 0], past[:, f, 1])
        for f, text in enumerate(self.labels):
            text.set_visible(bool(flying[f]))
            if flying[f]:
                text.set_position((xy[f, 0] + 0.08, xy[f, 1] + 0.08))
        self.clock.set_text(_clock(self.record.t_s[i], int(flying.sum()), self.frames.pairs[k]))


def _clock(t_s: float, airborne: int, pairs: np.ndarray | tuple[int, int, int]) -> str:
    lowc, nmac, mac = (int(p) for p in pairs)
    return (
        f"t = {t_s:5.0f} s\nairborne {airborne:3d}\n\npairs inside\n"
        f"LoWC {lowc:7d}\nNMAC {nmac:7d}\nMAC  {mac:7d}"
    )


def plot_replay_frame(
    record: RecordedEpisode, ax: Axes, t_s: float = 0.0, trail_s: float = 60.0
) -> Axes:
    """One still of the replay at time ``t_s`` [s] (the nearest recorded sample)."""
    frames = separation_frames(record, every_s=record.dt_s)
    artists = ReplayArtists(record, frames, ax, trail_s=trail_s)
    artists.update(int(np.clip(round(t_s / record.dt_s), 0, len(frames.index) - 1)))
    return ax


def render_frames(
    record: RecordedEpisode,
    frames: ReplayFrames,
    trail_s: float = 60.0,
    labels: bool = True,
    dpi: int = 80,
) -> Iterator[np.ndarray]:
    """Render every frame as an RGB image, (height, width, 3) [uint8], by blitting."""
    fig = Figure(figsize=(7.5, 5.5), dpi=dpi)
    canvas = FigureCanvasAgg(fig)  # off-screen, whatever pyplot backend is selected
    ax = fig.add_subplot()
    artists = ReplayArtists(record, frames, ax, trail_s, labels, animated=True)
    fig.tight_layout()
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    for k in range(len(frames.index)):
        canvas.restore_region(background)
        artists.update(k)
        for artist in artists.moving:
            ax.draw_artist(artist)
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_replay(
    record: RecordedEpisode,
    out: Path,
    every_s: float = 5.0,
    fps: int = 10,
    trail_s: float = 60.0,
    labels: bool = True,
    dpi: int = 80,
) -> int:
    """Animate the episode into ``out`` (.gif or .html); returns the number of frames.

    Args:
        record: the episode.
        out: file to write; its suffix picks the format (:data:`REPLAY_FORMATS`).
        every_s: simulated time between frames [s].
        fps: frames per second of the animation.
        trail_s: length of each aircraft's trail [s].
        labels: write each flight's id beside it.
        dpi: resolution of the frames.
    """
    suffix = out.suffix.lower()
    if suffix not in REPLAY_FORMATS:
        raise InputError(
            f"cannot write a replay as '{out.suffix or out.name}': use one of "
            f"{', '.join(REPLAY_FORMATS)}"
        )
    if not every_s > 0 or fps < 1 or trail_s < 0 or dpi < 10:
        raise InputError("need --every > 0 s, --fps >= 1, --trail >= 0 s and dpi >= 10")
    frames = separation_frames(record, every_s)
    images = _palette_images(render_frames(record, frames, trail_s, labels, dpi))
    if suffix == ".gif":
        first = next(images)
        first.save(
            out,
            save_all=True,
            append_images=images,
            duration=round(1000 / fps),
            loop=0,
            optimize=False,
        )
    else:
        times = [float(record.t_s[i]) for i in frames.index]
        # (n_frames,) aircraft airborne in each frame: the player prints it beside the time
        airborne = (~np.isnan(record.xy_m[frames.index, :, 0])).sum(axis=1).tolist()
        page = _html_player(images, times, airborne, fps, out.stem)
        out.write_text(page, encoding="utf-8")
    return len(frames.index)


def _palette_images(rgb: Iterator[np.ndarray]) -> Iterator[Image.Image]:
    """Frames as palette images sharing the first frame's palette (no flicker, 1 byte/pixel).

    The first frame holds every state colour (the legend), so the palette does too.
    """
    palette: Image.Image | None = None
    for frame in rgb:
        image = Image.fromarray(frame)
        if palette is None:
            palette = image.quantize(colors=96, method=Image.Quantize.MEDIANCUT)
        yield image.quantize(palette=palette, dither=Image.Dither.NONE)


def _html_player(
    images: Iterator[Image.Image], times: list[float], airborne: list[int], fps: int, title: str
) -> str:
    """A self-contained page: the frames as PNG data, play/pause, a time slider, and each
    frame's time and number of aircraft airborne."""
    data = []
    for image in images:
        buf = io.BytesIO()
        image.save(buf, format="PNG", optimize=True)
        data.append(base64.b64encode(buf.getvalue()).decode("ascii"))
    return _PLAYER.format(
        # The title is the output file's name, which a user picks: escape it for HTML.
        title=html.escape(title),
        n=len(data) - 1,
        frames=json.dumps(data),
        times=json.dumps(times),
        airborne=json.dumps(airborne),
        interval=round(1000 / fps),
    )


_PLAYER = """<!doctype html>
<html><head><meta charset="utf-8"><title>{title}</title></head>
<body style="font-family: sans-serif">
<img id="frame" alt="replay frame"><br>
<button id="play">pause</button>
<input id="slider" type="range" min="0" max="{n}" value="0" style="width: 480px">
<span id="time"></span> · <span id="count"></span>
<script>
const frames = {frames};
const times = {times};
const airborne = {airborne};
const img = document.getElementById("frame"), slider = document.getElementById("slider");
const button = document.getElementById("play"), label = document.getElementById("time");
const count = document.getElementById("count");
let k = 0, playing = true;
function show(i) {{
  k = i; img.src = "data:image/png;base64," + frames[i]; slider.value = i;
  label.textContent = "t = " + times[i].toFixed(0) + " s";
  count.textContent = airborne[i] + " aircraft airborne";
}}
slider.oninput = () => {{ playing = false; button.textContent = "play"; show(+slider.value); }};
button.onclick = () => {{ playing = !playing; button.textContent = playing ? "pause" : "play"; }};
setInterval(() => {{ if (playing) show((k + 1) % frames.length); }}, {interval});
show(0);
</script></body></html>
"""
