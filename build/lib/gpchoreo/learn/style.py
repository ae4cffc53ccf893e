"""The Style: the clustered bar models of a corpus, saved as one safe file.

File format: a NumPy ``.npz`` archive (always read with ``allow_pickle=False``) whose arrays are
listed in :data:`ARRAYS` plus one ``metadata`` entry holding UTF-8 JSON (schema version,
encoder configuration, sources, credits). Nothing in the file can run code when loaded.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_write
from ..errors import InvalidFileError, ParameterError
from .style_checks import check_metadata, check_values

SCHEMA = "gpchoreo-style"
SCHEMA_VERSION = 3   # 2: member curves and mirrored members (two-level rendering); 3: the face (metadata "face")
#: Versions this gpchoreo reads: a version-2 file has no face and dances with the neutral one.
READABLE_VERSIONS = (2, 3)

#: array name -> (dtype kind, number of dimensions)
ARRAYS = {
    "phases": ("f", 1),            # (P,) canonical phase grid
    "centroids": ("h", 3),         # (K, P, d) mean of the members' curves (stored as float16, like the members)
    "medoids": ("f", 3),           # (K, P, d) curve of the member nearest each centroid
    "sharps": ("f", 3),            # (K, P, d) curve of the member nearest the centroid among the livelier ones
    "medoid_member": ("i", 1),     # (K,) index into members
    "sharp_member": ("i", 1),      # (K,) index into members
    "lam": ("f", 1),               # (K,) kernel λ for rendering a centroid (median of its members')
    "noise_var": ("f", 1),         # (K,) noise variance for rendering a centroid (standardised units)
    "spread": ("f", 1),            # (K,) RMS distance of members to the centroid (feature units)
    "member_cluster": ("i", 1),    # (N,) cluster of each training bar
    "member_source": ("i", 1),     # (N,) index into metadata["sources"]
    "member_bar": ("i", 1),        # (N,) bar index inside its source's grid
    "member_lam": ("f", 1),        # (N,) fitted λ of each bar
    "member_noise_var": ("f", 1),  # (N,) fitted σ² of each bar
    "member_drift": ("h", 2),      # (N, d) float16: each bar's pose change from downbeat to downbeat, removed before the GP
    "centroid_drift": ("f", 2),    # (K, d) mean drift of each cluster's members
    "transitions": ("f", 2),       # (K, K) how often cluster j followed cluster i in real dances
    "feature_scale": ("f", 1),     # (d,) per-dimension scale used for join costs and clustering
    "tempo_range": ("f", 1),       # (2,) slowest and fastest training tempo, BPM
    "member_curves": ("h", 3),     # (N0, P, d) GP curve of each member that is no mirror image (float16: 0.6 mm, 0.05°)
    "member_twin": ("i", 1),       # (N,) -1 for a bar as danced, else the member it is the left-right mirror image of
    "member_travel": ("h", 2),     # (N, d) float16: each bar's horizontal travel (X, Z of its position bones), else 0
}
#: Arrays written uncompressed: deflate shrinks float16 curves by a fifth only, slowly.
STORED = {"member_curves"}
#: Arrays a style file may lack (written by an older gpchoreo): loaded as zeros (no travel: a dancer on the spot).
OPTIONAL = {"member_travel"}


@dataclass
class Style:
    """Clustered bar models of a dance corpus.

    Attributes
    ----------
    phases : ndarray, shape (P,)
        Canonical bar phases ``arange(P) / P`` on which every curve is stored.
    centroids, medoids, sharps : ndarray, shape (K, P, d)
        Per cluster, in the encoder's bar-normalised pose space: the mean curve of its members
        (the paper's centroid model), the curve of the member nearest the centroid, and the curve
        of the member nearest the centroid among the members that move at least as much as the
        cluster's lower quartile (``SHARP_QUANTILE``; see :func:`gpchoreo.learn.training.train_style`).
    lam, noise_var : ndarray, shape (K,)
        GP hyperparameters used to render a centroid at any phase (median of its members');
        a member's own are in ``member_lam`` / ``member_noise_var``.
    member_curves : ndarray, shape (N, P, d)
        Every training bar's own GP curve (the periodic part) on the canonical phases: what
        ``render="members"`` plays, one real bar at a time.
    member_twin : ndarray of int, shape (N,)
        -1 for a training bar as danced; for the left-right mirror image of a bar
        (:mod:`gpchoreo.body.mirror`), the index of that bar's member. The file stores the curves of
        the bars as danced only and mirrors them again on loading (the mirror is exact).
    member_drift, centroid_drift : ndarray, shape (N, d) and (K, d)
        A real bar does not end where it started (the next bar starts where it ended), so each
        bar's poses are split into a linear drift (its pose change from downbeat to downbeat)
        and a periodic part that the GP models. A bar model renders as ``GP(φ) + drift · (φ - 1/2)``.
        Horizontal positions are detrended too, but their drift is stored as zero, so the dancer
        keeps to the spot (styles trained before issue 11's second round fitted them undetrended).
    transitions : ndarray, shape (K, K)
        Counts of cluster j following cluster i in consecutive real bars.
    member_travel : ndarray, shape (N, d)
        Each bar's horizontal travel: the change of the X and Z columns of its position bones (センター,
        足ＩＫ) from downbeat to downbeat, 0 in every other column. The periodic part and ``member_drift``
        leave it out, so a bar renders on the spot; :mod:`gpchoreo.make.stage` adds it back along a path.
        Zeros for a style file without it.
    metadata : dict
        JSON-able: ``encoder`` (PoseEncoder config), ``sources`` (list of dicts with ``path``,
        ``dance_id``), ``credits``, training summary.
    """

    phases: np.ndarray
    centroids: np.ndarray
    medoids: np.ndarray
    sharps: np.ndarray
    medoid_member: np.ndarray
    sharp_member: np.ndarray
    lam: np.ndarray
    noise_var: np.ndarray
    spread: np.ndarray
    member_cluster: np.ndarray
    member_source: np.ndarray
    member_bar: np.ndarray
    member_lam: np.ndarray
    member_noise_var: np.ndarray
    member_drift: np.ndarray
    centroid_drift: np.ndarray
    transitions: np.ndarray
    feature_scale: np.ndarray
    tempo_range: np.ndarray
    member_curves: np.ndarray = None
    member_twin: np.ndarray = None
    metadata: dict = field(default_factory=dict)
    member_travel: np.ndarray = None

    def __post_init__(self):
        # Styles built in code before members were stored: the representatives are the only curves known.
        N, (K, P, d) = len(self.member_cluster), self.centroids.shape
        if self.member_curves is None:
            curves = np.zeros((N, P, d))
            curves[self.sharp_member] = self.sharps
            self.member_curves = curves
        if self.member_twin is None:
            self.member_twin = np.full(N, -1, dtype=np.int64)
        if self.member_travel is None:
            self.member_travel = np.zeros((N, d))

    @property
    def member_mirrored(self) -> np.ndarray:
        """1 where a member is the mirror image of another member, shape (N,)."""
        return (np.asarray(self.member_twin) >= 0).astype(np.int64)

    @property
    def n_clusters(self) -> int:
        return self.centroids.shape[0]

    @property
    def n_dims(self) -> int:
        return self.centroids.shape[2]

    def cluster_support(self) -> np.ndarray:
        """Distinct real bars behind each cluster, shape (K,).

        Two model fits of one dance (same ``dance_id``) give identical bars; they count once.
        """
        dance = [s.get("dance_id", s.get("path", "")) for s in self.metadata.get("sources", [])]
        support = np.zeros(self.n_clusters, dtype=np.int64)
        seen = set()
        for k, src, bar in zip(self.member_cluster, self.member_source, self.member_bar):
            key = (int(k), dance[int(src)] if int(src) < len(dance) else int(src), int(bar))
            if key not in seen:
                seen.add(key)
                support[int(k)] += 1
        return support

    def neutral_pose(self) -> np.ndarray:
        """The style's relaxed standing pose, shape (d,): the support-weighted mean of all
        cluster curves over the whole bar, quaternions renormalised.

        Dances ease in from and out to this pose. The model's rest pose (arms out in an A or
        T pose) would look like a mannequin rather than a dancer waiting for the music.
        """
        from ..body import pose_ops
        w = self.cluster_support().astype(np.float64)
        w = w / w.sum() if w.sum() > 0 else np.full(self.n_clusters, 1.0 / self.n_clusters)
        mean = np.einsum("k,kpd->d", w, self.centroids) / self.centroids.shape[1]   # drift averages to 0
        return pose_ops.renormalise(self.encoder(), mean)

    def encoder(self):
        """The PoseEncoder the curves were made with."""
        from ..body.pose import PoseEncoder
        return PoseEncoder.from_config(self.metadata["encoder"])

    #: What a cluster can render as (``gpchoreo dance --render``): one representative per cluster,
    #: or ``"members"`` (the default of ``gpchoreo dance``): every bar plays one of its cluster's
    #: members (:mod:`gpchoreo.make.members`).
    RENDERS = ("sharp", "medoid", "centroid")
    MEMBER_RENDER = "members"

    def member_tempo(self) -> np.ndarray:
        """Tempo (BPM) at which each member was danced, shape (N,)."""
        tempo = np.array([float(s.get("tempo_bpm", 0.0)) for s in self.metadata.get("sources", [])] or [0.0])
        return tempo[self.member_source]

    def member_renderer(self, drift: bool = True, gain=None):
        """A function ``f(member, phases (m,)) -> poses (m, d)`` playing one training bar's own model.

        As :meth:`renderer`, but indexed by member (row of ``member_cluster``) instead of cluster.
        ``gain`` (N,), optional: each member's periodic part is scaled by it about its mean over the
        bar (bigger moves; quaternions are renormalised when the poses are decoded).
        """
        from .gp_model import predict_from_grid
        drift_ = self.member_drift if drift else np.zeros_like(self.member_drift)

        def render_member(m: int, phases) -> np.ndarray:
            ph = np.asarray(phases, dtype=np.float64)
            periodic = predict_from_grid(self.member_curves[m], self.member_lam[m], self.member_noise_var[m],
                                         np.mod(ph, 1.0))
            if gain is not None and gain[m] != 1.0:
                mean = self.member_curves[m].mean(axis=0)
                periodic = mean + gain[m] * (periodic - mean)
            return periodic + (ph - 0.5)[:, None] * drift_[m][None, :]

        return render_member

    def model(self, render: str = "sharp") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Curves, GP hyperparameters and drifts that represent each cluster.

        Parameters
        ----------
        render : {"sharp", "medoid", "centroid"}

        Returns
        -------
        curves : ndarray, shape (K, P, d)
            The periodic part on the canonical phases.
        lam, noise_var : ndarray, shape (K,)
        drift : ndarray, shape (K, d)
        """
        if render == "centroid":
            return self.centroids, self.lam, self.noise_var, self.centroid_drift
        if render == "medoid":
            m = self.medoid_member
            return self.medoids, self.member_lam[m], self.member_noise_var[m], self.member_drift[m]
        if render == "sharp":
            m = self.sharp_member
            return self.sharps, self.member_lam[m], self.member_noise_var[m], self.member_drift[m]
        raise ParameterError(f"render must be one of {', '.join((self.MEMBER_RENDER,) + self.RENDERS)}, "
                             f"got {render!r}")

    def renderer(self, render: str = "sharp", drift: bool = True):
        """A function ``f(cluster, phases (m,)) -> poses (m, d)`` for the cluster models.

        Phases may run outside [0, 1): the periodic part wraps, the drift continues, so
        ``f(k, φ - 1)`` is how bar k's move leads into its own downbeat. ``drift=False``
        renders the periodic part alone (the paper's purely circular model).
        """
        from .gp_model import predict_from_grid
        curves, lam, noise, drift_ = self.model(render)
        if not drift:
            drift_ = np.zeros_like(drift_)

        def render_cluster(k: int, phases) -> np.ndarray:
            ph = np.asarray(phases, dtype=np.float64)
            periodic = predict_from_grid(curves[k], lam[k], noise[k], np.mod(ph, 1.0))
            return periodic + (ph - 0.5)[:, None] * drift_[k][None, :]

        return render_cluster

    def validate(self, path="<style>") -> None:
        """Check shapes agree; raise InvalidFileError naming ``path`` otherwise."""
        K, P, d = self.centroids.shape
        N = self.member_cluster.shape[0]
        want = {
            "phases": (P,), "medoids": (K, P, d), "sharps": (K, P, d), "medoid_member": (K,),
            "sharp_member": (K,), "lam": (K,), "noise_var": (K,),
            "spread": (K,), "member_source": (N,), "member_bar": (N,), "member_lam": (N,),
            "member_noise_var": (N,), "member_drift": (N, d), "centroid_drift": (K, d), "transitions": (K, K), "feature_scale": (d,), "tempo_range": (2,),
            "member_curves": (N, P, d), "member_twin": (N,), "member_travel": (N, d),
        }
        for name, shape in want.items():
            got = getattr(self, name).shape
            if got != shape:
                raise InvalidFileError(path, f"array '{name}' has shape {got}, expected {shape}", "style arrays")
        if K < 1 or P < 4:
            raise InvalidFileError(path, f"style has {K} clusters on {P} phases", "style arrays")
        check_values(self, path, ARRAYS)
        if N and (self.member_cluster.min() < 0 or self.member_cluster.max() >= K):
            raise InvalidFileError(path, "member_cluster refers to a cluster that does not exist", "style arrays")
        for name in ("medoid_member", "sharp_member"):
            m = getattr(self, name)
            if m.min() < 0 or m.max() >= N:
                raise InvalidFileError(path, f"{name} refers to a member that does not exist", "style arrays")
        tw = self.member_twin
        if N and (tw.min() < -1 or tw.max() >= N or np.any(tw[tw >= 0] == np.nonzero(tw >= 0)[0])
                  or np.any(tw[tw[tw >= 0]] >= 0)):
            raise InvalidFileError(path, "member_twin must name, for each mirror image, a member that is none",
                                   "style arrays")
        if not isinstance(self.metadata.get("sources", []), list):
            raise InvalidFileError(path, "metadata field 'sources' must be a list", "metadata")
        n_src = len(self.metadata.get("sources", []))
        if N and (self.member_source.min() < 0 or self.member_source.max() >= n_src):
            raise InvalidFileError(path, "member_source refers to a source that does not exist", "style arrays")
        if "encoder" not in self.metadata:
            raise InvalidFileError(path, "metadata has no encoder configuration", "metadata")
        check_metadata(self.metadata, path, d)


#: Arrays that are other arrays' rows and so are not stored: rebuilt on loading from the member curves.
DERIVED = {"medoids": "medoid_member", "sharps": "sharp_member"}


def save_style(style: Style, path, inputs=()) -> None:
    """Write ``style`` to ``path`` (.npz + JSON metadata) atomically."""
    style.validate(path)
    meta = dict(style.metadata)
    meta["schema"] = SCHEMA
    meta["schema_version"] = SCHEMA_VERSION
    arrays = {}
    for name, (kind, _) in ARRAYS.items():
        if name in DERIVED:
            continue
        a = np.asarray(getattr(style, name))
        if name == "member_curves":
            a = a[np.asarray(style.member_twin) < 0]      # mirror images are rebuilt on loading
        arrays[name] = a.astype({"f": np.float32, "h": np.float16}.get(kind, np.int32))
    arrays["metadata"] = np.frombuffer(json.dumps(meta, ensure_ascii=False).encode("utf-8"), dtype=np.uint8)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:   # what np.savez_compressed writes (1980 dates: the same bytes), but ...
        for name, a in arrays.items():
            member = zipfile.ZipInfo(name + ".npy")
            # ... the member curves stored: deflate took their float16s to 81 % of their size in 0.17 s of a
            # warm re-train's 1.3 s (np.load reads either kind of member)
            member.compress_type = zipfile.ZIP_STORED if name in STORED else zipfile.ZIP_DEFLATED
            with zf.open(member, "w", force_zip64=True) as f:
                np.lib.format.write_array(f, a, allow_pickle=False)
    with atomic_write(path, "wb", inputs=inputs) as f:
        f.write(buf.getvalue())


def _check_npz_sizes(path) -> None:
    """Refuse an .npz whose arrays claim more memory than the file can hold (a zip bomb, a forged header).

    np.load allocates what an array header declares before reading; a real style compresses its float
    arrays far less than 20:1, and every array must fit in its member's declared (read-bounded) size.
    """
    limit = 20 * Path(path).stat().st_size + (64 << 20)
    try:
        with zipfile.ZipFile(path) as zf:
            for item in zf.infolist():
                if item.file_size > limit:
                    raise InvalidFileError(path, f"member {item.filename} inflates to {item.file_size} bytes "
                                                 f"from a {Path(path).stat().st_size}-byte file")
                if not item.filename.endswith(".npy"):
                    continue
                with zf.open(item) as f:
                    version = np.lib.format.read_magic(f)
                    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                                   else np.lib.format.read_array_header_2_0)
                    shape, _, dtype = read_header(f)
                need = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
                if need > item.file_size:
                    raise InvalidFileError(path, f"array {item.filename} declares {need} bytes but its member "
                                                 f"holds {item.file_size}")
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        raise InvalidFileError(path, f"not a readable style file (.npz): {exc}") from None


def load_style(path) -> Style:
    """Read a style file, validating schema, version, dtypes and shapes.

    Raises
    ------
    InvalidFileError
        For a missing, truncated or foreign file, another schema version, or inconsistent arrays.
    """
    path = Path(path)
    if path.is_dir():
        raise InvalidFileError(path, "is a directory, not a style file")
    if not path.is_file():
        raise InvalidFileError(path, "style file not found")
    if not zipfile.is_zipfile(path):  # else np.load takes any other bytes for a pickle and says so
        raise InvalidFileError(path, "not a style file (.npz from `gpchoreo train`): not a zip archive")
    _check_npz_sizes(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
            stored = [name for name in ARRAYS if name not in DERIVED and (name in names or name not in OPTIONAL)]
            missing = (set(stored) | {"metadata"}) - names
            if missing:
                raise InvalidFileError(path, f"not a gpchoreo style: missing {', '.join(sorted(missing))}")
            raw = {name: z[name] for name in stored + ["metadata"]}
    except InvalidFileError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
        raise InvalidFileError(path, f"not a readable style file (.npz): {exc}") from None
    try:
        meta = json.loads(raw.pop("metadata").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidFileError(path, f"metadata is not valid JSON: {exc}", "metadata") from None
    if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
        raise InvalidFileError(path, "not a gpchoreo style (wrong schema)", "metadata")
    if meta.get("schema_version") not in READABLE_VERSIONS:
        raise InvalidFileError(
            path, f"style schema version {meta.get('schema_version')!r}; this gpchoreo reads versions "
                  f"{', '.join(map(str, READABLE_VERSIONS))}", "metadata")
    arrays = {}
    for name, (kind, ndim) in ARRAYS.items():
        if name in DERIVED or name not in raw:
            continue
        a = raw[name]
        if a.dtype.kind not in ("f" if kind in "fh" else "iu") or a.ndim != ndim:
            raise InvalidFileError(path, f"array '{name}' has dtype {a.dtype} and {a.ndim} dims", "style arrays")
        arrays[name] = a.astype(np.float64 if kind in "fh" else np.int64)
    arrays["member_curves"] = _with_mirror_images(path, arrays["member_curves"], arrays["member_twin"], meta)
    n_members = arrays["member_curves"].shape[0]
    for name, index in DERIVED.items():
        idx = arrays[index]
        if idx.size and (idx.min() < 0 or idx.max() >= n_members):
            raise InvalidFileError(path, f"{index} refers to a member that does not exist", "style arrays")
        arrays[name] = arrays["member_curves"][idx]
    style = Style(**arrays, metadata=meta)
    style.validate(path)
    return style


def _with_mirror_images(path, stored: np.ndarray, twin: np.ndarray, meta: dict) -> np.ndarray:
    """All N member curves from the N0 stored ones: mirror images are mirrored from their twin."""
    from ..body.mirror import mirror_poses
    from ..body.pose import PoseEncoder

    orig = np.nonzero(twin < 0)[0]
    if stored.shape[0] != len(orig):
        raise InvalidFileError(path, f"array 'member_curves' holds {stored.shape[0]} curves for {len(orig)} "
                                     "members that are no mirror image", "style arrays")
    if np.any(twin >= len(twin)) or np.any(twin[twin >= 0] < 0) or (np.any(twin >= 0) and np.any(twin[twin[twin >= 0]] >= 0)):
        raise InvalidFileError(path, "member_twin must name, for each mirror image, a member that is none",
                               "style arrays")
    full = np.zeros((len(twin),) + stored.shape[1:])
    full[orig] = stored
    mirrored = np.nonzero(twin >= 0)[0]
    if len(mirrored):
        try:
            encoder = PoseEncoder.from_config(meta["encoder"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidFileError(path, f"metadata has no usable encoder configuration: {exc}", "metadata") from None
        if len(encoder.columns_) != stored.shape[2]:
            raise InvalidFileError(path, f"encoder has {len(encoder.columns_)} columns, curves {stored.shape[2]}",
                                   "style arrays")
        full[mirrored] = mirror_poses(encoder, full[twin[mirrored]])
    return full


def default_style_path() -> Path:
    """The built-in style shipped as package data."""
    return Path(__file__).resolve().parent.parent / "styles" / "default.npz"


def load_default_style() -> Style:
    p = default_style_path()
    if not p.is_file():
        raise InvalidFileError(p, "the built-in default style is missing from this installation")
    return load_style(p)


def cluster_poses(style: Style, cluster: int, phases, render: str = "sharp", skeleton=None) -> np.ndarray:
    """World joint positions of a cluster's model at some phases, shape (n_phases, n_bones, 3).

    The bar-normalised poses are decoded to a Motion and run through forward kinematics with
    leg IK (the standard skeleton unless ``skeleton`` is given).
    """
    from ..body.kinematics import forward_kinematics
    from ..body.skeleton import standard_skeleton

    sk = skeleton or standard_skeleton()
    poses = style.renderer(render)(cluster, phases)
    motion = style.encoder().inverse_transform(poses)
    world, _ = forward_kinematics(motion, sk, ik=True)
    return world


def describe_style(path, style: Style | None = None) -> str:
    """A text summary of a style file (``style``: the file already loaded)."""
    style = style if style is not None else load_style(path)
    meta = style.metadata
    support = style.cluster_support()
    sources = meta.get("sources", [])
    lo, hi = style.tempo_range
    lines = [
        f"{path}",
        f"  style:      {meta.get('name', '(unnamed)')} (schema {meta.get('schema')} v{meta.get('schema_version')})",
        f"  clusters:   {style.n_clusters} from {len(style.member_cluster)} bars of {len(sources)} motions"
        + (f" ({int(style.member_mirrored.sum())} of them mirror images)" if style.member_mirrored.any() else ""),
        f"  pose dims:  {style.n_dims} on {len(style.phases)} phases per bar",
        f"  tempo seen: {lo:.0f}-{hi:.0f} BPM",
    ]
    credits = meta.get("credits") or []
    if credits:
        lines.append(f"  credits:    {', '.join(credits)}")
    from .face_stats import face_stats_of
    face = face_stats_of(style)
    expressions = ", ".join(f"{e['name']} {100 * e['share']:.0f} %" for e in face.expressions) or "none"
    lines.append(f"  face:       {'from %d dances' % face.n_dances if face.n_dances else 'neutral (none learned)'}: "
                 f"{face.blinks_per_min:.1f} blinks a minute (CV {face.blink_cv:.2f}), expressions {expressions}")
    lines.append("  sources:")
    for s in sources:
        lines.append(f"    {s.get('path')} ({s.get('dance_id')}, {s.get('tempo_bpm', 0):.1f} BPM, grid from {s.get('grid')})")
    lines.append("  clusters (id: distinct bars, spread, main dances):")
    for k in range(style.n_clusters):
        members = np.nonzero(style.member_cluster == k)[0]
        counts: dict[str, int] = {}
        for j in members:
            did = sources[int(style.member_source[j])].get("dance_id", "?")
            counts[did] = counts.get(did, 0) + 1
        top = ", ".join(f"{d} {n}" for d, n in sorted(counts.items(), key=lambda x: -x[1])[:3])
        flag = "" if support[k] >= 3 else "  (rare: used only when pinned)"
        lines.append(f"    {k:3d}: {support[k]:4d} bars, spread {style.spread[k]:.2f}, {top}{flag}")
    return "\n".join(lines)
