"""Drive a Chromium already on the machine (Playwright, never a downloaded browser) to render the viewer page.

:func:`find_browser` looks for ``chromium``, ``chromium-browser`` or ``google-chrome`` on PATH.
:func:`open_page` starts it headless with WebGL on the CPU (SwiftShader: no GPU needed) and a fresh profile,
and opens a served :class:`~gpchoreo.show.viewer.ViewerPage` paused at a time. :func:`render_video` seeks the
page frame by frame (``window.gpchoreo.renderAt(t)``: exactly the pose at t), screenshots each frame and
pipes them to the bundled ffmpeg, muxing the song in as the stick-figure preview does.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import GpchoreoError, ParameterError

__all__ = ["BROWSER_NAMES", "BrowserError", "browser_session", "find_browser", "open_page", "render_video"]

BROWSER_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
# Headless WebGL on the CPU; no sandbox (CI runs as root); nothing that phones home.
_FLAGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
          "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update",
          "--disable-sync", "--disable-default-apps", "--mute-audio", "--autoplay-policy=no-user-gesture-required"]
PAGE_TIMEOUT_S = 60.0


class BrowserError(GpchoreoError):
    """No usable browser, or the page failed in it."""


def find_browser(explicit=None) -> str | None:
    """The Chromium to use: ``explicit`` (a path or a name on PATH), else the first of BROWSER_NAMES on PATH.

    Raises
    ------
    ParameterError
        ``explicit`` is given but is not an executable file.
    """
    if explicit is not None:
        p = shutil.which(os.fspath(explicit))
        if p is None:
            raise ParameterError(f"--browser {explicit}: not an executable browser")
        return p
    for name in BROWSER_NAMES:
        p = shutil.which(name)
        if p is not None:
            return p
    return None


def _playwright():
    try:
        from playwright.sync_api import Error as PlaywrightError
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        raise BrowserError("the model look needs the playwright package: pip install 'gpchoreo[browser]'") \
            from exc
    return sync_playwright, PlaywrightError


@contextlib.contextmanager
def browser_session(browser_path: str, size=(960, 540)):
    """One headless Chromium with a fresh throw-away profile, for one or more pages.

    Yields
    ------
    playwright.sync_api.BrowserContext
    """
    sync_playwright, PlaywrightError = _playwright()
    with tempfile.TemporaryDirectory(prefix="gpchoreo-chromium-") as profile, sync_playwright() as pw:
        try:
            ctx = pw.chromium.launch_persistent_context(
                profile, executable_path=browser_path, headless=True, args=_FLAGS,
                viewport={"width": int(size[0]), "height": int(size[1])}, device_scale_factor=1)
        except PlaywrightError as exc:
            raise BrowserError(f"{browser_path}: could not start the browser: {_first_line(exc)}") from None
        try:
            yield ctx
        finally:
            with contextlib.suppress(Exception):
                ctx.close()


@contextlib.contextmanager
def open_page(url: str, browser_path: str | None = None, size=(960, 540), t: float = 0.0, physics: bool = True,
              ui: bool = False, session=None, paused: bool = True):
    """A Playwright page on ``url``, paused at ``t`` with the model loaded (playing if not ``paused``).

    Parameters
    ----------
    url : str
        The served index.html (:func:`gpchoreo.show.viewer.start_server`).
    browser_path : str
        The Chromium executable (not needed with ``session``).
    size : (int, int)
        Viewport in CSS pixels (device scale 1: one CSS pixel is one video pixel).
    t : float
        Motion time in seconds of the first frame.
    physics, ui : bool
        The page's ``physics`` and ``ui`` URL parameters.
    session : BrowserContext, optional
        From :func:`browser_session`; default: a new browser for this page alone.

    Yields
    ------
    playwright.sync_api.Page
    """
    _, PlaywrightError = _playwright()
    query = f"?t={t:.6f}&physics={int(bool(physics))}" + ("&paused=1" if paused else "") + ("" if ui else "&ui=0")
    with contextlib.ExitStack() as stack:
        if session is None:
            session = stack.enter_context(browser_session(browser_path, size))
        page = session.new_page()
        stack.callback(lambda: page.close())
        page.set_viewport_size({"width": int(size[0]), "height": int(size[1])})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(url + query)
        try:
            page.wait_for_function("window.gpchoreo && (window.gpchoreo.loaded || window.gpchoreo.state.error)",
                                   timeout=PAGE_TIMEOUT_S * 1000)
        except PlaywrightError:
            raise BrowserError(f"the viewer page did not load in {PAGE_TIMEOUT_S:.0f} s"
                               + (f": {errors[0]}" if errors else "")) from None
        err = page.evaluate("window.gpchoreo.state.error")
        if err:
            raise BrowserError(f"the viewer page failed: {err}")
        yield page


def _first_line(exc) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _frame_at(page, t: float) -> bytes:
    """The page's PNG screenshot of motion time ``t`` (seconds), exactly posed."""
    page.evaluate("t => window.gpchoreo.renderAt(t)", t)
    return page.screenshot(type="png")


def render_video(url: str, browser_path: str, out_path, times, out_fps: float, size=(960, 540),
                 audio=None, inputs=(), physics: bool = True, quiet=None, session=None):
    """Render the served page at ``times`` into an .mp4 (H.264, song muxed in).

    Parameters
    ----------
    url, browser_path, size, physics, session
        As in :func:`open_page`.
    out_path : str or PathLike
        The .mp4, written to a temporary file and renamed.
    times : array_like, shape (n_frames,)
        Motion times in seconds, one per video frame (increasing: physics steps between them).
    out_fps : float
        Video frame rate.
    audio : (path, float) or None
        The song and the audio time at video time 0 (seconds; negative delays the song).
    inputs : iterable of paths
        Files that must not be overwritten.
    """
    from ..io.atomic import atomic_path
    from ..io.progress import progress
    from .mux import audio_args, ffmpeg_exe, make_readable, pipe_frames

    times = [float(t) for t in times]
    if not times:
        raise ParameterError("nothing to render: the clip has no frames")
    exe = ffmpeg_exe()
    duration = len(times) / out_fps
    with contextlib.ExitStack() as stack:
        page = stack.enter_context(open_page(url, browser_path, size, times[0], physics, session=session))
        tmpdir = stack.enter_context(tempfile.TemporaryDirectory(prefix="gpchoreo-preview-"))
        tmp = stack.enter_context(atomic_path(out_path, inputs))
        cmd = [exe, "-hide_banner", "-loglevel", "error", "-y", "-f", "image2pipe", "-c:v", "png",
               "-framerate", f"{out_fps:.6f}", "-i", "pipe:0"]
        a_in, a_out = audio_args(*audio, duration) if audio else ([], [])
        cmd += a_in + a_out
        cmd += ["-c:v", "libx264", "-preset", "veryfast", "-crf", "20", "-pix_fmt", "yuv420p",
                "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-movflags", "+faststart", "-t", f"{duration:.6f}",
                "-f", "mp4", os.fspath(tmp)]
        frames = (_frame_at(page, t)
                  for t in progress(times, total=len(times), desc="preview (model)", unit="frame", quiet=quiet))
        pipe_frames(cmd, frames, out_path, tmpdir)
        make_readable(tmp)
    return Path(out_path)
