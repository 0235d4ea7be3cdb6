"""Animation of a run's formation flight: top view (left) and altitude vs time (right).

:func:`animate` writes a GIF with matplotlib's :class:`~matplotlib.animation.PillowWriter`
(pillow comes with matplotlib) or an MP4 with :class:`~matplotlib.animation.FFMpegWriter`,
the latter only where ``ffmpeg`` is on the ``PATH``. The run is subsampled to at most
``max_frames`` frames (default 150) played at ``fps`` frames per second (default 12), so a
100 s run becomes a ~12 s clip written in a few seconds. Every file is written atomically
(:func:`quadswarm.results.atomic_path`).

Each frame shows the followers (coloured dots with a trail of the last ``trail_s`` seconds),
the leader (black star, its whole path dashed light grey), the formation polygon (adjacent
pairs joined), and on the right every altitude history with a cursor at the current time.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from PIL import Image

from ..graph import adjacent_pairs
from ..plotting import LEGEND_MAX_AGENTS, Agents, finite, time_index
from ..results import atomic_path

__all__ = ["MAX_FRAMES", "animate", "frame_index", "has_ffmpeg", "write_animation"]

MAX_FRAMES = 150
"""Default largest number of frames."""

DEFAULT_FPS = 12


def has_ffmpeg() -> bool:
    """True when ``ffmpeg`` is on the ``PATH`` (MP4 output possible)."""
    return shutil.which("ffmpeg") is not None


class _GifWriter(PillowWriter):
    """PillowWriter that takes blitted frames and names the format on saving.

    :meth:`grab_canvas` appends the canvas's current pixels (the static background restored
    and the moving artists drawn over it) instead of redrawing the whole figure, which is
    several times faster; :meth:`finish` names the GIF format, so that the (temporary) file
    name may have any suffix.
    """

    def grab_canvas(self) -> None:
        """Append the canvas's pixels as they are now (the figure must be drawn at ``dpi``)."""
        canvas = self.fig.canvas
        width, height = canvas.get_width_height(physical=True)
        im = Image.frombuffer("RGBA", (width, height), bytes(canvas.buffer_rgba()), "raw",
                              "RGBA", 0, 1)
        self._frames.append(im.convert("RGB"))

    def finish(self) -> None:
        self._frames[0].save(self.outfile, format="GIF", save_all=True,
                             append_images=self._frames[1:], duration=int(1000 / self.fps),
                             loop=0)


def frame_index(n_time: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """At most ``max_frames`` sample indices evenly spread over the run, last one included."""
    if n_time <= 0:
        return np.zeros(0, dtype=int)
    n = max(1, min(int(max_frames), n_time))
    return np.unique(np.linspace(0, n_time - 1, n).round().astype(int))


def _limits_2d(*arrays: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
    pts = np.concatenate([a.reshape(-1, a.shape[-1])[:, :2] for a in arrays])
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.size == 0:
        return (-1.0, 1.0), (-1.0, 1.0)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = np.maximum(0.06 * (hi - lo), 0.5)
    return (lo[0] - pad[0], hi[0] + pad[0]), (lo[1] - pad[1], hi[1] + pad[1])


def animate(
    ds: xr.Dataset,
    target: str | os.PathLike[str],
    *,
    fps: int = DEFAULT_FPS,
    max_frames: int = MAX_FRAMES,
    dpi: int = 72,
    trail_s: float = 10.0,
    title: str | None = None,
) -> Path:
    """Write an animation of the run ``ds`` to ``target`` (``.gif``, or ``.mp4`` with ffmpeg).

    Parameters
    ----------
    ds : xarray.Dataset
        Run dataset (``docs/timeseries.md``); a diverged run's truncated history is fine.
    target : path
        Output file; its suffix picks the format.
    fps : int
        Frames per second of the clip.
    max_frames : int
        At most this many frames (evenly spread over the run).
    dpi : int
        Resolution (the figure is 9 x 4 inches).
    trail_s : float
        Length of the trail behind each follower [s of flight].
    title : str, optional
        Default: scenario / controller and the playback speed.

    Returns
    -------
    pathlib.Path
        ``target``.

    Raises
    ------
    ValueError
        An unknown suffix, MP4 without ffmpeg, or an empty run.
    """
    target = Path(target)
    suffix = target.suffix.lower()
    if suffix == ".gif":
        writer = _GifWriter(fps=fps)
    elif suffix == ".mp4":
        if not has_ffmpeg():
            raise ValueError("MP4 output needs ffmpeg on the PATH (write a .gif instead)")
        writer = FFMpegWriter(fps=fps, extra_args=["-f", "mp4"])
    else:
        raise ValueError(f"animation format must be .gif or .mp4, got {target.name!r}")
    n_time = ds.sizes.get("time", 0)
    if n_time == 0:
        raise ValueError("cannot animate a run without samples")

    t = np.asarray(ds["time"].values, dtype=float)
    pos = finite(ds["position"].transpose("time", "agent", "axis").values)
    lead = finite(ds["leader_position"].transpose("time", "axis").values)
    off = np.asarray(ds["formation_offset"].transpose("agent", "axis").values, dtype=float)
    pairs = adjacent_pairs(off)
    frames = frame_index(n_time, max_frames)
    agents = Agents(ds)
    many = agents.n > LEGEND_MAX_AGENTS
    speed = (t[-1] - t[0]) / max(frames.size / fps, 1e-9) if frames.size > 1 else 1.0

    fig = Figure(figsize=(9.0, 4.0), dpi=dpi)  # fixed layout: no layout pass per frame
    FigureCanvasAgg(fig)
    parts = [str(ds.attrs[k]) for k in ("scenario", "controller") if ds.attrs.get(k)]
    if title is None:
        title = " / ".join(parts) or "formation flight"
        if ds.attrs.get("status") == "diverged":
            title += " (diverged)"
        title += f" — playback ×{speed:.0f}"
    fig.suptitle(title, fontsize="medium")
    ax_top, ax_z = fig.subplots(1, 2, width_ratios=(1.1, 1.0))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.13, top=0.88, wspace=0.28)

    xlim, ylim = _limits_2d(pos, lead[:, None, :])
    ax_top.set_xlim(*xlim)
    ax_top.set_ylim(*ylim)
    ax_top.set_aspect("equal", adjustable="box")
    ax_top.set_xlabel("x [m]")
    ax_top.set_ylabel("y [m]")
    ax_top.grid(True, linewidth=0.4, alpha=0.5)
    ax_top.plot(lead[::max(1, n_time // 1000), 0], lead[::max(1, n_time // 1000), 1],
                color="0.7", ls="--", lw=0.8)
    polygon = LineCollection([], colors="0.35", linewidths=1.0)
    ax_top.add_collection(polygon)
    trails = [] if many else [ax_top.plot([], [], color=c, lw=1.0)[0] for c in agents.colors]
    dots = ax_top.scatter(pos[0, :, 0], pos[0, :, 1], c=agents.colors, s=8 if many else 30,
                          zorder=3)
    star = ax_top.scatter([lead[0, 0]], [lead[0, 1]], c="k", marker="*", s=80, zorder=4)
    clock = ax_top.text(0.02, 0.97, "", transform=ax_top.transAxes, va="top",
                        fontsize="small")

    z = pos[:, :, 2]
    keep = time_index(n_time, 1000)  # the static altitude lines need no full resolution
    if many:
        zk = z[keep]
        ax_z.fill_between(t[keep], np.nanmin(zk, axis=1), np.nanmax(zk, axis=1), color="C0",
                          alpha=0.3, lw=0)
        ax_z.plot(t[keep], np.nanmean(zk, axis=1), color="C0", lw=1.0)
    else:
        for k in range(agents.n):
            ax_z.plot(t[keep], z[keep, k], color=agents.colors[k], lw=1.0, alpha=0.8)
    ax_z.plot(t[keep], lead[keep, 2], color="k", ls="--", lw=1.0)
    cursor = ax_z.axvline(t[0], color="0.3", lw=0.8)
    zdots = ax_z.scatter(np.full(agents.n, t[0]), z[0], c=agents.colors, s=6 if many else 20,
                         zorder=3)
    ax_z.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    ax_z.set_xlabel("time [s]")
    ax_z.set_ylabel("altitude z [m]")
    ax_z.grid(True, linewidth=0.4, alpha=0.5)
    handles = agents.handles() + [Line2D([], [], color="k", ls="--", lw=1.0, label="Leader")]
    ax_z.legend(handles=handles, loc="lower right", fontsize="x-small")

    moving = [polygon, *trails, dots, star, clock, cursor, zdots]
    blit = isinstance(writer, _GifWriter)
    if blit:  # draw the static part once; each frame draws only the moving artists over it
        for artist in moving:
            artist.set_animated(True)
        fig.canvas.draw()
        background = fig.canvas.copy_from_bbox(fig.bbox)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    trail_n = max(1, int(round(trail_s / dt)))
    with atomic_path(target) as tmp:
        with writer.saving(fig, str(tmp), dpi):
            for k in frames:
                p = pos[k]
                dots.set_offsets(p[:, :2])
                star.set_offsets(lead[k : k + 1, :2])
                if pairs:
                    polygon.set_segments([p[[a, b], :2] for a, b in pairs])
                k0 = max(0, k - trail_n)
                for i, line in enumerate(trails):
                    line.set_data(pos[k0 : k + 1, i, 0], pos[k0 : k + 1, i, 1])
                clock.set_text(f"t = {t[k]:5.1f} s")
                cursor.set_xdata([t[k], t[k]])
                zdots.set_offsets(np.column_stack([np.full(agents.n, t[k]), z[k]]))
                if blit:
                    fig.canvas.restore_region(background)
                    for artist in moving:
                        fig.draw_artist(artist)
                    writer.grab_canvas()
                else:
                    writer.grab_frame()
    return target


def write_animation(
    ds: xr.Dataset,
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
    written = [animate(ds, out / f"{stem}.gif", **kwargs)]
    if mp4 is None:
        mp4 = has_ffmpeg()
    if mp4:
        written.append(animate(ds, out / f"{stem}.mp4", **kwargs))
    return written
