"""Stick-figure videos (.mp4 with the song, .gif): one figure, blitted frame by frame, piped into ffmpeg.

Video frames are drawn with matplotlib's Agg backend on ONE figure: the static parts (axes, floor, labels)
are drawn once, and each frame restores that background and redraws only the moving artists (blitting).
Every output goes to a temporary file that is renamed only on success.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import tempfile

import numpy as np

from ..errors import GpchoreoError
from ..io.atomic import atomic_path
from ..io.progress import progress
from .labels import beat_text
from .mux import audio_args, ffmpeg_exe, last_line, make_readable, pipe_frames
from .stick import (BACKGROUND, DOWNBEAT_FLASH_COLOR, FLASH_COLOR, LEFT_COLOR, RIGHT_COLOR, StickArtists,
                    figure_height, head_centers, style_axes, view_limits)
from .text import displayable, text_family as _text_family


class _FrameDrawer:
    """One matplotlib figure that draws video frames by blitting the moving artists onto a background."""

    def __init__(self, ctx, size):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.patches import Rectangle

        self.ctx = ctx
        w, h = size
        dpi = 100.0
        self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi, facecolor=BACKGROUND)
        self.canvas = FigureCanvasAgg(self.fig)
        views = ctx["views"]
        nv = len(views)
        top, bottom, gap, side_m = 0.86, 0.03, 0.015, 0.01
        aw = (1 - 2 * side_m - gap * (nv - 1)) / nv
        self.axes = [self.fig.add_axes([side_m + i * (aw + gap), bottom, aw, top - bottom]) for i in range(nv)]
        px_w, px_h = aw * w, (top - bottom) * h
        spec, clip = ctx["spec"], ctx["clip"]
        self.radius = 0.075 * figure_height(clip, spec)
        self.heads = head_centers(clip, spec, self.radius)
        limits, scale = view_limits(clip, views, self.heads, self.radius, px_w, px_h)
        fs = max(7.0, h / 54.0)
        for ax, v, lim in zip(self.axes, views, limits):
            style_axes(ax, v, lim, fontsize=fs * 0.85)
        lw = max(1.5, h / 200.0)
        self.sticks = [StickArtists(ax, spec, v, self.radius / scale, lw=lw, joint_size=lw * 1.2)
                       for ax, v in zip(self.axes, views)]
        # Legend of the side colours, in the first axes (static).
        handles = [Line2D([], [], color=LEFT_COLOR, lw=lw), Line2D([], [], color=RIGHT_COLOR, lw=lw)]
        self.axes[0].legend(handles, ["model's left", "model's right"], loc="upper left", fontsize=fs * 0.75,
                            frameon=False)
        # Header: title (static), time stamp, beat flash and counter (animated).
        title = displayable(ctx["title"])
        title = title if len(title) <= 36 else title[:35] + "…"
        self.fig.text(0.012, 0.93, title, fontsize=fs * 1.15, ha="left", va="center",
                      fontfamily=_text_family(),
                      color="#202020")
        # The flash lights a box behind the beat counter only, so it never hides static text.
        self.flash = Rectangle((0.30, 0.888), 0.32, 0.084, transform=self.fig.transFigure, color=FLASH_COLOR,
                               alpha=0.0, zorder=0, animated=True)
        self.fig.add_artist(self.flash)
        self.time_text = self.fig.text(0.988, 0.93, "", fontsize=fs, ha="right", va="center",
                                       color="#202020", family="monospace", animated=True)
        self.beat_text = self.fig.text(0.46, 0.93, "", fontsize=fs * 1.15, ha="center", va="center",
                                       color="#202020", weight="bold", animated=True)
        self.animated = [self.flash, self.time_text, self.beat_text]
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.size = self.canvas.get_width_height()

    def frame(self, i: int) -> np.ndarray:
        """RGB pixels of output frame ``i``, shape (h, w, 3) uint8 (a view of :meth:`frame_rgba`)."""
        return self.frame_rgba(i)[..., :3]

    def frame_rgba(self, i: int) -> np.ndarray:
        """RGBA pixels of output frame ``i``, shape (h, w, 4) uint8, valid until the next call."""
        ctx = self.ctx
        pose = ctx["clip"][i]
        head = None if self.heads is None else self.heads[i]
        self.canvas.restore_region(self.background)
        beat, bar, since, nb = (a[i] for a in ctx["labels"])
        if np.isfinite(since):
            strength = float(np.exp(-since / 0.12))
            self.flash.set_alpha(0.85 * strength if strength > 0.02 else 0.0)
            self.flash.set_color(DOWNBEAT_FLASH_COLOR if beat == 1 and bar > 0 else FLASH_COLOR)
            self.fig.draw_artist(self.flash)
        self.time_text.set_text(_time_label(ctx, i))
        self.fig.draw_artist(self.time_text)
        self.beat_text.set_text(beat_text(beat, bar, nb, ctx["bar_numbers"]))
        self.fig.draw_artist(self.beat_text)
        for ax, st in zip(self.axes, self.sticks):
            st.update(pose, head)
            for a in st.artists():
                ax.draw_artist(a)
        return np.asarray(self.canvas.buffer_rgba())

    def close(self):
        self.fig.clear()


def _time_label(ctx, i: int) -> str:
    s = f"frame {int(ctx['frames'][i]):5d}  {ctx['times'][i]:7.2f} s"
    if ctx["show_song"]:
        s += f"  song {ctx['audio_times'][i]:7.2f} s"
    return s


def _gif_palette(drawer: _FrameDrawer, n_frames: int, tmpdir: str, exe: str) -> str:
    """A 256-colour palette from a few sample frames (palettegen on the whole stream would buffer it all)."""
    ctx = drawer.ctx
    since = ctx["labels"][2]
    picks = list(np.linspace(0, n_frames - 1, min(6, n_frames)).round().astype(int))
    flashing = np.flatnonzero(since < 0.02)
    if flashing.size:
        picks.append(int(flashing[0]))
    sample = np.concatenate([drawer.frame(i).copy() for i in picks], axis=0)
    raw = os.path.join(tmpdir, "sample.rgb")
    pal = os.path.join(tmpdir, "palette.png")
    sample.tofile(raw)
    h, w = sample.shape[:2]
    cmd = [exe, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{w}x{h}", "-i", raw, "-vf", "palettegen=max_colors=256:reserve_transparent=0",
           "-frames:v", "1", pal]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise GpchoreoError(f"ffmpeg could not make a GIF palette: {last_line(res.stderr)}")
    return pal


def render_video(ctx, out_path, inputs, kind, size, out_fps, audio_path, audio_start, quiet):
    """Encode the clip that :func:`gpchoreo.show.preview.render` prepared in ``ctx`` as an .mp4 or a .gif."""
    exe = ffmpeg_exe()
    drawer = _FrameDrawer(ctx, size)
    w, h = drawer.size
    n = len(ctx["frames"])
    duration = n / out_fps
    with contextlib.ExitStack() as stack:
        tmpdir = stack.enter_context(tempfile.TemporaryDirectory(prefix="gpchoreo-preview-"))
        tmp = stack.enter_context(atomic_path(out_path, inputs))
        # RGBA straight from Agg's buffer: no per-frame copy to drop the alpha channel.
        cmd = [exe, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba",
               "-s", f"{w}x{h}", "-framerate", f"{out_fps:.6f}", "-i", "pipe:0"]
        if kind == "mp4":
            a_in, a_out = audio_args(audio_path, audio_start, duration)
            cmd += a_in + a_out
            cmd += ["-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt", "yuv420p",
                    "-movflags", "+faststart", "-t", f"{duration:.6f}", "-f", "mp4", os.fspath(tmp)]
        else:
            pal = _gif_palette(drawer, n, tmpdir, exe)
            cmd += ["-i", pal, "-lavfi", "[0:v][1:v]paletteuse=dither=bayer:bayer_scale=4", "-loop", "0",
                    "-f", "gif", os.fspath(tmp)]
        try:
            frames = (drawer.frame_rgba(i).data
                      for i in progress(range(n), total=n, desc="preview", unit="frame", quiet=quiet))
            pipe_frames(cmd, frames, out_path, tmpdir)
        finally:
            drawer.close()
        make_readable(tmp)


