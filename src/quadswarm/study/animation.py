"""3-D animation of the formation flight of one or more runs, side by side.

:func:`animate` draws one 3-D panel per run (controller) of the same scenario: the followers
(coloured dots with a trail of the last ``trail_s`` seconds), the leader (black star, its whole
path dashed light grey) and the formation polygon (adjacent pairs joined), all panels at the same
instant and on the same axis limits, so the controllers can be compared frame by frame. It
writes a GIF with Pillow, or an MP4 with :class:`~matplotlib.animation.FFMpegWriter` where
``ffmpeg`` is on the ``PATH``. The runs are subsampled to at most ``max_frames`` frames (default
60) played at ``fps`` frames per second (default 8). Every file is written atomically
(:func:`quadswarm.results.atomic_path`).

The static part (axes, panes, the leader's path) is drawn once; each frame redraws only the
moving artists over it (blitting; the view does not rotate, so the projection stays valid).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.animation import FFMpegWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from PIL import Image

from ..graph import adjacent_pairs
from ..plotting import LEADER_STYLE, Agents, finite, limits_3d
from ..results import atomic_path

__all__ = ["MAX_FRAMES", "animate", "frame_index", "has_ffmpeg", "write_animation"]

MAX_FRAMES = 60
"""Default largest number of frames."""

DEFAULT_FPS = 8


def has_ffmpeg() -> bool:
    """True when ``ffmpeg`` is on the ``PATH`` (MP4 output possible)."""
    return shutil.which("ffmpeg") is not None


def frame_index(n_time: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """At most ``max_frames`` sample indices evenly spread over the run, last one included."""
    if n_time <= 0:
        return np.zeros(0, dtype=int)
    n = max(1, min(int(max_frames), n_time))
    return np.unique(np.linspace(0, n_time - 1, n).round().astype(int))


class _Panel:
    """The moving artists of one run's 3-D panel."""

    def __init__(self, ax, ds: xr.Dataset, agents: Agents, name: str) -> None:
        self.pos = finite(ds["position"].transpose("time", "agent", "axis").values)
        self.lead = finite(ds["leader_position"].transpose("time", "axis").values)
        off = np.asarray(ds["formation_offset"].transpose("agent", "axis").values, dtype=float)
        self.pairs = adjacent_pairs(off) if agents.n <= 50 else []
        self.n_time = self.pos.shape[0]
        stride = max(1, self.n_time // 600)
        ax.plot(*self.lead[::stride].T, color="0.65", ls="--", lw=0.7)
        diverged = ds.attrs.get("status") == "diverged"
        ax.set_title(name + (" (diverged)" if diverged else ""), fontsize="small")
        size = 2 if agents.many else 5
        self.trails = [] if agents.many else [ax.plot([], [], [], color=c, lw=0.9)[0]
                                              for c in agents.colors]
        self.dots = [ax.plot([], [], [], ls="none", marker="o", ms=size, color=c)[0]
                     for c in (agents.colors if not agents.many else ["C0"])]
        self.star = ax.plot([], [], [], ls="none", marker="*", ms=9, color="k")[0]
        self.polygon = [ax.plot([], [], [], color="0.35", lw=0.8)[0] for _ in self.pairs]
        self.many = agents.many

    def artists(self) -> list:
        return [*self.trails, *self.polygon, *self.dots, self.star]

    def update(self, t_index: int, trail_n: int) -> None:
        k = min(t_index, self.n_time - 1)  # a diverged run stays at its last state
        p = self.pos[k]
        if self.many:
            self.dots[0].set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        else:
            for i, dot in enumerate(self.dots):
                dot.set_data_3d(p[i : i + 1, 0], p[i : i + 1, 1], p[i : i + 1, 2])
        k0 = max(0, k - trail_n)
        for i, line in enumerate(self.trails):
            seg = self.pos[k0 : k + 1, i]
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        for line, (a, b) in zip(self.polygon, self.pairs, strict=True):
            line.set_data_3d(p[[a, b], 0], p[[a, b], 1], p[[a, b], 2])
        self.star.set_data_3d(self.lead[k : k + 1, 0], self.lead[k : k + 1, 1],
                              self.lead[k : k + 1, 2])


def animate(
    runs: Mapping[str, xr.Dataset] | xr.Dataset,
    target: str | os.PathLike[str],
    *,
    fps: int = DEFAULT_FPS,
    max_frames: int = MAX_FRAMES,
    dpi: int = 56,
    trail_s: float = 10.0,
    title: str | None = None,
) -> Path:
    """Write a side-by-side 3-D animation of ``runs`` to ``target`` (``.gif``, or ``.mp4``).

    Parameters
    ----------
    runs : mapping of name → xarray.Dataset, or one Dataset
        Run datasets (``docs/timeseries.md``) of the same scenario, one panel each, in order;
        a diverged run's truncated history stays at its last state.
    target : path
        Output file; its suffix picks the format.
    fps : int
        Frames per second of the clip.
    max_frames : int
        At most this many frames (evenly spread over the longest run).
    dpi : int
        Resolution (each panel is 3.6 x 3.4 inches).
    trail_s : float
        Length of the trail behind each follower [s of flight].
    title : str, optional
        Default: the scenario and the playback speed.

    Returns
    -------
    pathlib.Path
        ``target``.

    Raises
    ------
    ValueError
        An unknown suffix, MP4 without ffmpeg, no run, or a run without samples.
    """
    if isinstance(runs, xr.Dataset):
        runs = {str(runs.attrs.get("controller", "run")): runs}
    if not runs:
        raise ValueError("no runs to animate")
    target = Path(target)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation format must be .gif or .mp4, got {target.name!r}")
    if suffix == ".mp4" and not has_ffmpeg():
        raise ValueError("MP4 output needs ffmpeg on the PATH (write a .gif instead)")
    if any(ds.sizes.get("time", 0) == 0 for ds in runs.values()):
        raise ValueError("cannot animate a run without samples")

    longest = max(runs.values(), key=lambda d: d.sizes["time"])
    t = np.asarray(longest["time"].values, dtype=float)
    frames = frame_index(t.size, max_frames)
    speed = (t[-1] - t[0]) / max(frames.size / fps, 1e-9) if frames.size > 1 else 1.0
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    trail_n = max(1, int(round(trail_s / dt)))

    n = len(runs)
    fig = Figure(figsize=(3.6 * n, 3.8), dpi=dpi)  # fixed layout: no layout pass per frame
    FigureCanvasAgg(fig)
    scenario = str(longest.attrs.get("scenario", "")) or "formation flight"
    fig.suptitle(title or f"{scenario}: formation flight per controller — playback "
                          f"×{speed:.0f}", fontsize="medium")
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.1, top=0.86, wspace=0.0)
    first = next(iter(runs.values()))
    agents = Agents(first)
    lim = limits_3d(*(finite(d["position"].values) for d in runs.values()),
                    *(finite(d["leader_position"].values)[:, None, :] for d in runs.values()))
    panels = []
    for k, (name, ds) in enumerate(runs.items()):
        ax = fig.add_subplot(1, n, k + 1, projection="3d")
        if lim is not None:
            ax.set_xlim(*lim[0])
            ax.set_ylim(*lim[1])
            ax.set_zlim(*lim[2])
        ax.tick_params(labelsize="xx-small", pad=0)
        ax.set_xlabel("x [m]", fontsize="x-small", labelpad=-6)
        ax.set_ylabel("y [m]", fontsize="x-small", labelpad=-6)
        ax.set_zlabel("z [m]", fontsize="x-small", labelpad=-6)
        panels.append(_Panel(ax, ds, agents, name))
    clock = fig.text(0.01, 0.02, "", fontsize="small")
    handles = agents.handles(markers=False) + [Line2D([], [], label="Leader", **LEADER_STYLE)]
    fig.legend(handles=handles, loc="lower right", ncols=min(len(handles), 6),
               fontsize="x-small", frameon=False)

    moving = [a for p in panels for a in p.artists()] + [clock]
    for artist in moving:
        artist.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in frames:
        for p in panels:
            p.update(int(k), trail_n)
        clock.set_text(f"t = {t[k]:5.1f} s")
        fig.canvas.restore_region(background)
        for artist in moving:
            fig.draw_artist(artist)
        width, height = fig.canvas.get_width_height(physical=True)
        images.append(Image.frombuffer("RGBA", (width, height), bytes(fig.canvas.buffer_rgba()),
                                       "raw", "RGBA", 0, 1).convert("RGB"))
    with atomic_path(target) as tmp:
        if suffix == ".gif":
            _write_gif(images, tmp, fps)
        else:
            _write_mp4(images, tmp, fps)
    return target


def _write_gif(images: list[Image.Image], path: Path, fps: int) -> None:
    """One shared 256-colour palette for every frame (smaller, no palette flicker)."""
    palette = images[len(images) // 2].quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(1000 / fps), loop=0, optimize=True)


def _write_mp4(images: list[Image.Image], path: Path, fps: int) -> None:
    fig = Figure(figsize=(images[0].width / 100, images[0].height / 100), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    shown = ax.imshow(np.asarray(images[0]))
    writer = FFMpegWriter(fps=fps, extra_args=["-f", "mp4", "-pix_fmt", "yuv420p"])
    with writer.saving(fig, str(path), 100):
        for im in images:
            shown.set_data(np.asarray(im))
            writer.grab_frame()


def write_animation(
    runs: Mapping[str, xr.Dataset] | xr.Dataset,
    out_dir: str | os.PathLike[str],
    stem: str = "animation",
    *,
    mp4: bool | None = None,
    **kwargs,
) -> list[Path]:
    """Write ``<stem>.gif`` and, where ffmpeg exists (or ``mp4=True``), ``<stem>.mp4``.

    Keyword arguments go to :func:`animate`. Returns the files written, the GIF first.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [animate(runs, out / f"{stem}.gif", **kwargs)]
    if has_ffmpeg() if mp4 is None else mp4:
        written.append(animate(runs, out / f"{stem}.mp4", **kwargs))
    return written
