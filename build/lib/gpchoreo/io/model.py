"""Read an MMD model's skeleton or texture names, whichever its format (.pmx or .pmd, chosen by signature)."""

from __future__ import annotations

from ..errors import InvalidFileError
from .model_records import ModelBones, read_file_bytes
from .pmd import read_pmd, read_pmd_textures
from .pmx import read_pmx, read_pmx_textures

__all__ = ["read_model", "read_model_bytes", "read_texture_paths"]


def read_model(path) -> ModelBones:
    """Read the skeleton of a .pmx or .pmd model (chosen by signature, not extension).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    ModelBones
        Bones in file order, world rest positions in MMD units.

    Raises
    ------
    InvalidFileError
        Missing, empty, truncated or malformed file (names the section and byte offset).
    """
    return read_model_bytes(read_file_bytes(path), path)


def read_model_bytes(data: bytes, path="<memory>") -> ModelBones:
    """:func:`read_model` on bytes already in memory (``path`` names them in messages)."""
    if not data:
        raise InvalidFileError(path, "empty file", "header", 0)
    if data[:4] == b"PMX ":
        return read_pmx(path, data)
    if data[:3] == b"Pmd":
        return read_pmd(path, data)
    raise InvalidFileError(path, f"not a PMX or PMD model: signature {data[:4]!r}", "header", 0)


def read_texture_paths(path) -> list[str]:
    """The texture files a .pmx or .pmd model names, as stored (relative to the model's folder).

    PMX: the texture table. PMD: each material's texture and sphere-map names (``"a.bmp*b.spa"``).
    Paths keep the file's separators (often ``\\``); resolving and checking them is the caller's job.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    list of str
        Distinct non-empty paths in file order.

    Raises
    ------
    InvalidFileError
        Missing, truncated or malformed file.
    """
    data = read_file_bytes(path)
    if data[:4] == b"PMX ":
        names = read_pmx_textures(path, data)
    elif data[:3] == b"Pmd":
        names = read_pmd_textures(path, data)
    else:
        raise InvalidFileError(path, f"not a PMX or PMD model: signature {data[:4]!r}", "header", 0)
    return list(dict.fromkeys(n for n in names if n.strip()))
