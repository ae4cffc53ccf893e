"""The web viewer's page for a dance, and showing it: shared by ``view``, ``preview --look model`` and
``dance --view`` (and ``beats --view``, a song's grid without a dance)."""

from __future__ import annotations

from pathlib import Path

from ..io.progress import info


def build_page(motion_path, model_path, audio=None, audio_start_frame: int = 0, grid=None, title=None, camera=None):
    """A :class:`~gpchoreo.show.viewer.ViewerPage` for these files (the model is read to check it)."""
    from ..body.skeleton import load_skeleton
    from ..show.viewer import ViewerPage, beats_for_page, grid_for_page

    motion_path = Path(motion_path)
    load_skeleton(model_path)  # a bad model fails here, in one line, not in the browser
    return ViewerPage(motion=motion_path, model=Path(model_path), audio=None if audio is None else Path(audio),
                      audio_start_frame=audio_start_frame, beats=beats_for_page(grid, audio_start_frame),
                      grid=grid_for_page(grid), title=title or f"{motion_path.name} on {Path(model_path).name}",
                      camera=None if camera is None else check_camera(camera))


def check_camera(path) -> Path:
    """``--camera``: an existing .vmd with camera keys (one line naming the file otherwise)."""
    from ..errors import ParameterError
    from ..io.vmd import read_vmd
    from ._checks import check_file

    p = check_file(path, "camera motion")
    if len(read_vmd(p).camera_keys) == 0:
        raise ParameterError(f"{p}: no camera keys (is it a dance? --camera takes a camera motion)")
    return p


def show(page, export_dir=None, open_browser: bool = True) -> int:
    """Export or serve ``page`` (the CLI's last step, shared with ``gpchoreo dance --view``)."""
    from ..show import viewer

    warn_missing_textures(page)
    if export_dir is not None:
        out = viewer.export(page, export_dir)
        info(f"wrote {out} (open index.html through any static web server, e.g. "
             f"`python -m http.server -d {out}`)")
        return 0
    viewer.serve(page, open_browser=open_browser, say=lambda m: print(m, flush=True))
    return 0


def warn_missing_textures(page) -> None:
    """One line per texture the model names that is not beside it (or would leave its folder)."""
    from ..show.viewer import model_textures

    for m in ([] if page.model is None else model_textures(page.model)[1]):
        info(f"{page.model}: texture {m} not found beside the model; the page shows that material's colour")
