"""The web viewer's files: which files a page may read, a local server for them, and a static export.

The page itself (``show/web/``: index.html, viewer.js, viewer.css and the vendored three.js r171) plays a
.vmd dance on a .pmx/.pmd model with its song, or a song and its beat grid alone (``gpchoreo beats --view``;
grid.js, metronome.js and editor.js click, edit and save the grid in the browser, never on the server). It
reads ``config.json`` beside it, which names the user's files by URL. This module decides that table of files: the page's own files, the files named on the command
line, and the model's own textures (the paths its texture table names, resolved inside the model's folder;
nothing else of that folder and nothing outside it). :func:`serve` serves exactly that table on 127.0.0.1
behind a random token; :func:`export` copies it into a folder any static server can serve.

URL layout (served and exported alike)::

    index.html viewer.js viewer.css config.json vendor/...   the page
    files/<motion name> files/<song name>                    the dance and the song
    files/model/<model name> files/model/<texture path>      the model and its textures
"""

from __future__ import annotations

import contextlib
import http.server
import json
import mimetypes
import os
import secrets
import shutil
import tempfile
import threading
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from ..errors import InvalidFileError, ParameterError

__all__ = ["ViewerPage", "beats_for_page", "check_export_target", "export", "grid_for_page", "model_textures",
           "page_files",
           "serve", "start_server", "WEB_DIR"]

WEB_DIR = Path(__file__).resolve().parent / "web"
VMD_FPS = 30.0
_TYPES = {".js": "text/javascript", ".mjs": "text/javascript", ".wasm": "application/wasm",
          ".json": "application/json", ".html": "text/html; charset=utf-8", ".css": "text/css",
          ".mp3": "audio/mpeg", ".m4a": "audio/mp4", ".ogg": "audio/ogg", ".wav": "audio/wav",
          ".flac": "audio/flac", ".png": "image/png", ".bmp": "image/bmp", ".jpg": "image/jpeg",
          ".jpeg": "image/jpeg", ".tga": "application/octet-stream", ".spa": "image/bmp",
          ".sph": "image/bmp"}


@dataclass
class ViewerPage:
    """What one page plays.

    Attributes
    ----------
    motion, model : Path or None
        The .vmd dance and the .pmx/.pmd model. Without a dance the page shows the song and its grid (and
        the model standing, if one is given); a dance needs a model.
    audio : Path or None
        The song.
    audio_start_frame : int
        The motion frame at which the song starts (motion time = audio time + frame / 30).
    beats : list of (float, int, int, int)
        Per beat: motion time in seconds, bar number (1-based, 0 before the first downbeat), beat in
        bar (1-based), beats in that bar. Drawn on the time bar and counted on the page.
    title : str
        Shown in the page's title.
    camera : Path or None
        A camera motion (.vmd with camera keys): the page films the dance through it (key C: free view).
    grid : list of (float, int)
        The grid the page clicks, edits and saves: per beat, song time in seconds and beat number
        (:func:`grid_for_page`).
    onset : (float, list of float) or None
        ``(frames per second, values in [0, 1])``: the song's onset strength, drawn under the grid.
    duration : float
        The song's length in seconds (the page's length when there is no dance).
    """

    motion: Path | None
    model: Path | None
    audio: Path | None = None
    audio_start_frame: int = 0
    beats: list = field(default_factory=list)
    title: str = ""
    camera: Path | None = None
    grid: list = field(default_factory=list)
    onset: tuple | None = None
    duration: float = 0.0

    def config(self) -> dict:
        """The page's config.json: URLs relative to index.html, percent-encoded."""
        q = urllib.parse.quote
        onset = None
        if self.onset is not None:
            fps, values = self.onset
            onset = {"fps": float(fps), "values": [round(float(v), 3) for v in values]}
        return {
            "model": None if self.model is None else "files/model/" + q(self.model.name),
            "motion": None if self.motion is None else "files/" + q(self.motion.name),
            "audio": None if self.audio is None else "files/" + q(self.audio.name),
            "audioStartFrame": int(self.audio_start_frame),
            "beats": [[round(float(t), 6), int(bar), int(b), int(n)] for t, bar, b, n in self.beats],
            # full precision (JSON floats round-trip): the page's beatsText() must be write_grid's bytes
            "grid": [[float(t), int(n)] for t, n in self.grid],
            "songName": None if self.audio is None else self.audio.name,
            "duration": float(self.duration),
            "onset": onset,
            "title": self.title,
            "camera": None if self.camera is None else "files/camera/" + q(self.camera.name),
        }


def beats_for_page(grid, audio_start_frame: int = 0) -> list:
    """Per-beat rows of :class:`ViewerPage`.beats from a BeatGrid in audio time (seconds)."""
    from .labels import beat_labels

    if grid is None or len(grid.times) == 0:
        return []
    beat, bar, _, n = beat_labels(grid.times, grid.times, grid.downbeats)
    offset = audio_start_frame / VMD_FPS
    return [(float(t) + offset, int(a), int(b), int(c)) for t, a, b, c in zip(grid.times, bar, beat, n)]


def grid_for_page(grid) -> list:
    """:class:`ViewerPage`.grid from a BeatGrid (song time, seconds): ``[(time, beat number), ...]``."""
    if grid is None or len(grid.times) == 0:
        return []
    return [(float(t), int(n)) for t, n in zip(grid.times, grid.beat_numbers)]


def _find_in(folder: Path, rel: PurePosixPath) -> Path | None:
    """``folder / rel`` if it exists, else the same path matched case-insensitively (models made on Windows
    often name ``Tex.PNG`` for ``tex.png``). Never leaves ``folder``."""
    exact = folder.joinpath(*rel.parts)
    if exact.is_file():
        return exact
    here = folder
    for part in rel.parts:
        if not here.is_dir():
            return None
        matches = [c for c in here.iterdir() if c.name.lower() == part.lower()]
        if not matches:
            return None
        here = matches[0]
    return here if here.is_file() else None


def model_textures(model: Path) -> tuple[dict, list]:
    """The model's texture files: ``({url path under files/model/: file}, [texture paths not found])``.

    A texture path that is absolute or climbs out of the model's folder (``..``, symlinks) is refused and
    counted as missing: the server must not become a way to read other files.
    """
    from ..io.model import read_texture_paths

    folder = model.resolve().parent
    found, missing = {}, []
    for raw in read_texture_paths(model):
        text = raw.replace("\\", "/").strip()
        rel = PurePosixPath(text)
        if rel.is_absolute() or ":" in rel.parts[0] or ".." in rel.parts:
            missing.append(raw)
            continue
        path = _find_in(folder, rel)
        if path is None:
            missing.append(raw)
            continue
        real = path.resolve()
        if not real.is_relative_to(folder):
            missing.append(raw)
            continue
        found[str(rel)] = real
    return found, missing


def page_files(page: ViewerPage) -> dict:
    """Every URL path (decoded, relative to index.html) the page may read, mapped to its file."""
    table = {}
    for p in sorted(WEB_DIR.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts:
            table[p.relative_to(WEB_DIR).as_posix()] = p
    if page.motion is not None:
        table["files/" + page.motion.name] = page.motion.resolve()
    if page.audio is not None:
        table["files/" + page.audio.name] = page.audio.resolve()
    if page.camera is not None:
        table["files/camera/" + page.camera.name] = page.camera.resolve()
    if page.model is not None:
        textures, _ = model_textures(page.model)
        for rel, path in textures.items():
            table["files/model/" + rel] = path
        # The model last: a texture named like the model must not replace it.
        table["files/model/" + page.model.name] = page.model.resolve()
    return table


def check_page(page: ViewerPage) -> None:
    """Refuse missing inputs and name clashes before serving or exporting."""
    for what, p in (("motion", page.motion), ("model", page.model), ("audio file", page.audio),
                    ("camera motion", page.camera)):
        if p is None:
            continue
        if not p.exists():
            raise InvalidFileError(p, f"{what} not found")
        if not p.is_file():
            raise InvalidFileError(p, f"{what} is not a file")
    if page.motion is not None and page.model is None:
        raise ParameterError(f"{page.motion}: a dance needs a model to play on")
    if page.motion is None and page.audio is None:
        raise ParameterError("the page needs a dance or a song")
    if page.audio is not None and page.motion is not None and page.audio.name == page.motion.name:
        raise ParameterError(f"{page.audio}: the song and the dance have the same file name")


# ------------------------------------------------------------------------------------------------ serving
class _Handler(http.server.BaseHTTPRequestHandler):
    server_version = "gpchoreo"
    table: dict = {}
    config: bytes = b"{}"
    token: str = ""

    def log_message(self, fmt, *args):  # quiet: the terminal shows the URL and errors only
        pass

    def _resolve(self):
        path = urllib.parse.urlsplit(self.path).path
        prefix = f"/{self.token}/"
        if not path.startswith(prefix):
            return None
        rel = urllib.parse.unquote(path[len(prefix):]) or "index.html"
        if rel == "config.json":
            return "config"
        return self.table.get(rel.replace("\\", "/"))

    def do_HEAD(self):
        self._send(head=True)

    def do_GET(self):
        self._send(head=False)

    def _send(self, head: bool):
        target = self._resolve()
        if target is None:
            self.send_error(404)
            return
        if target == "config":
            data, ctype, size = self.config, "application/json", len(self.config)
        else:
            data = None
            try:
                size = target.stat().st_size
            except OSError:
                self.send_error(404)
                return
            ctype = _TYPES.get(target.suffix.lower()) or mimetypes.guess_type(target.name)[0] \
                or "application/octet-stream"
        start, end, status = 0, size, 200
        rng = self.headers.get("Range")
        if rng and rng.startswith("bytes=") and "," not in rng:
            # Single byte ranges: the browser seeks in the song with them.
            a, _, b = rng[6:].partition("-")
            try:
                if a:
                    start, end = int(a), (int(b) + 1 if b else size)
                else:
                    start, end = max(0, size - int(b)), size
            except ValueError:
                start, end = 0, size
            end = min(end, size)
            if start >= end:
                self.send_response(416)
                self.send_header("Content-Range", f"bytes */{size}")
                self.end_headers()
                return
            status = 206
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(end - start))
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Cache-Control", "no-store")
        if status == 206:
            self.send_header("Content-Range", f"bytes {start}-{end - 1}/{size}")
        self.end_headers()
        if head:
            return
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            if data is not None:
                self.wfile.write(data[start:end])
                return
            # Only the range asked for, in chunks: a long song is not read whole for every seek.
            with open(target, "rb") as f:
                f.seek(start)
                left = end - start
                while left > 0:
                    chunk = f.read(min(left, 1 << 20))
                    if not chunk:
                        break
                    self.wfile.write(chunk)
                    left -= len(chunk)


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True


def start_server(page: ViewerPage, port: int = 0):
    """Serve ``page`` on 127.0.0.1 in a background thread.

    Parameters
    ----------
    page : ViewerPage
    port : int
        0 picks a free port.

    Returns
    -------
    server : http.server.ThreadingHTTPServer
        Call ``server.shutdown(); server.server_close()`` to stop it.
    url : str
        ``http://127.0.0.1:PORT/TOKEN/index.html``; only paths under the random token are served.
    """
    check_page(page)
    handler = type("Handler", (_Handler,), {
        "table": page_files(page),
        "config": json.dumps(page.config(), ensure_ascii=False).encode("utf-8"),
        "token": secrets.token_urlsafe(18),
    })
    server = _Server(("127.0.0.1", port), handler)
    thread = threading.Thread(target=server.serve_forever, name="gpchoreo-viewer", daemon=True)
    thread.start()
    return server, f"http://127.0.0.1:{server.server_address[1]}/{handler.token}/index.html"


def serve(page: ViewerPage, open_browser: bool = True, port: int = 0, say=print) -> None:
    """Serve ``page`` until Ctrl-C, opening it in the user's browser unless ``open_browser`` is False."""
    server, url = start_server(page, port)
    try:
        say(f"viewer at {url}  (Ctrl-C stops it)")
        if open_browser:
            import webbrowser

            webbrowser.open(url)
        threading.Event().wait()
    except KeyboardInterrupt:
        # Ctrl-C is how a viewer ends: a normal stop (exit 0), not an interrupted command
        from ..io.interrupts import acknowledge
        acknowledge()
        say("viewer stopped")
    finally:
        server.shutdown()
        server.server_close()


# ------------------------------------------------------------------------------------------------ export
def check_export_target(page: ViewerPage, folder) -> Path:
    """Refuse an export folder that is a file, is not empty, holds an input or has no parent folder.

    Returns
    -------
    Path
        The folder, resolved.
    """
    from ..io.atomic import STDOUT, in_system_folder

    check_page(page)
    out = Path(folder)
    if os.fspath(folder) == STDOUT:
        raise ParameterError("--export writes a folder of files; it cannot go to standard output (name a folder)")
    if out.is_symlink():   # the folder would be renamed over the link
        raise ParameterError(f"{out}: --export needs a new or empty folder, not a link (name the folder itself)")
    if out.exists():
        if not out.is_dir():
            raise ParameterError(f"{out}: --export needs a folder, and this is a file")
        if any(out.iterdir()):
            raise ParameterError(f"{out}: --export folder is not empty")
    real = out.resolve()
    for p in (page.motion, page.model, page.audio, page.camera):
        if p is None:
            continue
        inp = p.resolve()
        if inp == real or real in inp.parents:
            raise ParameterError(f"{out}: --export folder holds an input file ({inp.name})")
    if not real.parent.is_dir():
        raise ParameterError(f"{out}: folder {real.parent} does not exist")
    if in_system_folder(real.parent):
        raise ParameterError(f"{out}: cannot write in folder {real.parent} (a system folder: no new files are "
                             f"made there)")
    if not os.access(real.parent, os.W_OK):
        raise ParameterError(f"{out}: folder {real.parent} is not writable")
    return real


def export(page: ViewerPage, folder) -> Path:
    """Write a self-contained copy of the page into ``folder`` (new or empty), for any static server.

    The copy is staged in a temporary folder beside the target and renamed into place, so an interrupted
    export leaves nothing half-written.

    Returns
    -------
    Path
        The folder; its ``index.html`` plays the dance.
    """
    out = Path(folder)
    real = check_export_target(page, out)
    parent = real.parent
    table = page_files(page)
    from ..io.atomic import temp_prefix

    stage = Path(tempfile.mkdtemp(prefix=temp_prefix(real), dir=parent))
    try:
        for rel, src in table.items():
            dst = stage.joinpath(*PurePosixPath(rel).parts)
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
        (stage / "config.json").write_text(json.dumps(page.config(), ensure_ascii=False, indent=1),
                                           encoding="utf-8")
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(stage, 0o777 & ~mask)
        if out.exists():
            out.rmdir()  # empty, checked above
        os.replace(stage, real)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return real
