"""A folder of cached results: one .npz per key (arrays plus a JSON record), written atomically.

The folder is the user's cache folder (``platformdirs.user_cache_dir("gpchoreo")``, which honours
``XDG_CACHE_HOME`` on Linux), never one beside the inputs. Deleting it is always safe: everything in
it is recomputed. An entry is trusted only if it loads without pickle, its record names the key it
was asked for, and the caller's check accepts its arrays; anything else (a file cut short by a
crash, another version's layout, a stray file) reads as a miss and is overwritten.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from ..errors import GpchoreoError

#: Entries' layout; bump it to orphan every entry of an older layout.
SCHEMA = 1
#: An entry whose members inflate more than this many times over is not one we wrote (uncompressed).
_MAX_INFLATE = 4


def default_folder() -> Path:
    """The user's cache folder for gpchoreo (``$XDG_CACHE_HOME/gpchoreo`` on Linux, or ``~/.cache/gpchoreo``)."""
    import platformdirs
    return Path(platformdirs.user_cache_dir("gpchoreo", appauthor=False))


class ArrayCache:
    """Arrays by key in ``folder / kind / key[:2] / key.npz``.

    Parameters
    ----------
    folder : str or PathLike, optional
        Default :func:`default_folder`.
    """

    def __init__(self, folder=None):
        self.folder = Path(folder) if folder is not None else default_folder()

    def path(self, kind: str, key: str) -> Path:
        """Where the entry ``key`` (hex digest) of ``kind`` lives."""
        return self.folder / kind / key[:2] / f"{key}.npz"

    def get(self, kind: str, key: str, check=None) -> tuple[dict, dict] | None:
        """The arrays and record stored under ``key``, or None (missing, damaged, stale or refused).

        Parameters
        ----------
        kind, key : str
        check : callable, optional
            ``check(arrays, record)`` returns True when the entry is usable (shapes, dtypes, values).
        """
        p = self.path(kind, key)
        try:
            with zipfile.ZipFile(p) as zf:
                if any(i.file_size > _MAX_INFLATE * i.compress_size + 4096 for i in zf.infolist()):
                    return None
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
            record = json.loads(arrays.pop("record").tobytes().decode("utf-8"))
            if record.get("schema") != SCHEMA or record.get("key") != key or record.get("kind") != kind:
                return None
            if check is not None and not check(arrays, record):
                return None
            return arrays, record
        except Exception:  # noqa: BLE001 -- a cache never breaks the work: any failure to read is a miss
            return None

    def put(self, kind: str, key: str, arrays: dict, record: dict) -> None:
        """Store ``arrays`` (name -> ndarray, no objects) and ``record`` (JSON) under ``key``.

        A cache folder that cannot be written (read-only home, full disk) is skipped silently:
        the result is still returned to the caller, only not kept.
        """
        from .atomic import atomic_write

        rec = dict(record, schema=SCHEMA, key=key, kind=kind)
        buf = io.BytesIO()
        np.savez(buf, record=np.frombuffer(json.dumps(rec, ensure_ascii=False).encode("utf-8"), dtype=np.uint8),
                 **arrays)
        p = self.path(kind, key)
        with contextlib.suppress(OSError, GpchoreoError):
            os.makedirs(p.parent, exist_ok=True)
            with atomic_write(p, "wb") as f:
                f.write(buf.getvalue())
