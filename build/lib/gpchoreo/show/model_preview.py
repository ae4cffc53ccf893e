"""``preview --look model``: the dance on the real model, rendered by the viewer page in headless Chromium.

The same page as ``gpchoreo view`` (so what the video shows is what the viewer shows), served on 127.0.0.1
for the length of the render, seeked frame by frame. ``.mp4`` gets the song muxed in; ``.png`` is one frame
(``n_frames=1``) or a contact sheet of evenly spaced frames.
"""

from __future__ import annotations

import contextlib
import math
from pathlib import Path

import numpy as np

from ..errors import ParameterError

__all__ = ["render_model_preview", "MODEL_KINDS"]

MODEL_KINDS = ("mp4", "png")


def _sheet(page, times, out_path, size, inputs):
    """Screenshots at ``times`` laid out in a grid at most 4 wide, each cell labelled by the page's caption."""
    import io

    from PIL import Image

    from ..io.atomic import atomic_path

    n = len(times)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    cw, ch = size[0] // cols, size[1] // cols
    sheet = Image.new("RGB", (cw * cols, ch * rows), (48, 52, 60))
    for k, t in enumerate(times):
        page.evaluate("t => window.gpchoreo.renderAt(t)", float(t))
        img = Image.open(io.BytesIO(page.screenshot(type="png"))).convert("RGB")
        if cols > 1:
            img = img.resize((cw, ch), Image.LANCZOS)
        sheet.paste(img, ((k % cols) * cw, (k // cols) * ch))
    with atomic_path(out_path, inputs) as tmp:
        sheet.save(tmp, format="PNG", optimize=True)


def render_model_preview(page, out_path, browser_path, start=None, end=None, out_fps: float = 30.0,
                         size=(960, 540), n_sheet_frames: int = 12, physics: bool = True, inputs=(),
                         quiet=None, session=None) -> Path:
    """Render a :class:`~gpchoreo.show.viewer.ViewerPage` to ``.mp4`` or ``.png`` in headless Chromium.

    Parameters
    ----------
    page : ViewerPage
        The dance, model, song and beats.
    out_path : str or PathLike
        ``.mp4`` (H.264 + AAC) or ``.png`` (one frame, or a sheet of ``n_sheet_frames``).
    browser_path : str
        The Chromium executable (:func:`gpchoreo.show.browser.find_browser`).
    start, end : float, optional
        The clip in seconds on the motion's timeline (default: all of it). A one-frame .png shows ``start``
        (default: a third into the dance).
    out_fps : float
        Video frame rate.
    size : (int, int)
        Pixels of a video frame (and the width of a sheet).
    n_sheet_frames : int
        Frames on a .png.
    physics : bool
        Hair and skirt physics.
    inputs : iterable of paths
        Files that must not be overwritten.
    session : BrowserContext, optional
        A running browser (:func:`gpchoreo.show.browser.browser_session`) instead of a new one.

    Returns
    -------
    Path
    """
    from ..body.motion import load_motion
    from ..io.atomic import check_output_path
    from .browser import open_page, render_video
    from .preview import clip_frames
    from .viewer import start_server

    out = Path(out_path)
    kind = out.suffix.lower().lstrip(".")
    if kind not in MODEL_KINDS:
        raise ParameterError(f"{out}: --look model writes .mp4 or .png, not .{kind}")
    all_inputs = [p for p in (*inputs, page.motion, page.model, page.audio, page.camera) if p is not None]
    check_output_path(out, all_inputs)
    motion = load_motion(page.motion)
    if motion.n_frames < 1:
        raise ParameterError(f"{page.motion}: the motion has no frames")
    if kind == "png":
        if n_sheet_frames == 1:
            t0 = motion.duration / 3 if start is None else float(start)
            times = clip_frames(motion.n_frames, motion.fps, t0, None, motion.fps)[1][:1]
        else:
            _, clip = clip_frames(motion.n_frames, motion.fps, start, end, motion.fps)
            times = clip[np.linspace(0, len(clip) - 1, n_sheet_frames).round().astype(int)]
    else:
        times = clip_frames(motion.n_frames, motion.fps, start, end, out_fps)[1]
    server, url = start_server(page)
    try:
        if kind == "mp4":
            audio = None
            if page.audio is not None:
                audio = (page.audio, float(times[0]) - page.audio_start_frame / motion.fps)
            render_video(url, browser_path, out, times, out_fps, size, audio=audio, inputs=all_inputs,
                         physics=physics, quiet=quiet, session=session)
        else:
            with open_page(url, browser_path, size, float(times[0]), physics, session=session) as p:
                _sheet(p, times, out, size, all_inputs)
    finally:
        with contextlib.suppress(Exception):
            server.shutdown()
            server.server_close()
    return out
