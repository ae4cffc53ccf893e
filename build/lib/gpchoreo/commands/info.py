"""``gpchoreo info FILE``: what is inside a .vmd motion, a .pmx/.pmd model or a style file (.npz)."""

from __future__ import annotations

from pathlib import Path

from ..errors import InvalidFileError, ParameterError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "info", help="describe a .vmd motion, a .pmx/.pmd model or a style file",
        description="Print the contents of a motion (.vmd: model name, format, section counts, duration, "
                    "bones with key counts), a model (.pmx/.pmd: bone tree) or a style file (.npz).")
    p.add_argument("file", metavar="FILE", help=".vmd, .pmx, .pmd or style .npz")
    p.add_argument("--plot", metavar="PNG", help="style files: plot the clusters to this PNG")
    p.set_defaults(func=run)


def _print(text: str) -> None:
    """Print a description with every line readable (control characters and undecodable bytes escaped)."""
    from ..io.paths import printable

    print("\n".join(printable(line) for line in text.split("\n")))


def run(args) -> int:
    from ..io.paths import check_name_length

    path = Path(args.file)
    check_name_length(path)
    if path.is_dir():
        raise InvalidFileError(path, "is a directory, not a file")
    if not path.exists():
        raise InvalidFileError(path, "no such file")
    ext = path.suffix.lower()
    if args.plot is not None and ext != ".npz":
        raise ParameterError(f"--plot draws the clusters of a style file (.npz); {path} is not one")
    if ext == ".vmd":
        _print(describe_vmd(path))
    elif ext in (".pmx", ".pmd"):
        _print(describe_model(path))
    elif ext == ".npz":
        from ..learn.style import describe_style, load_style
        if args.plot:
            from ..io.atomic import check_output_path
            check_output_path(args.plot, [path])   # before the work, and before a bad style's error
        style = load_style(path)
        _print(describe_style(path, style))
        if args.plot:
            from ..show.style_plot import plot_style_clusters
            plot_style_clusters(style, args.plot, name=str(path), inputs=[path])
            _print(f"  wrote {args.plot}")
    else:
        raise ParameterError(f"{path}: unknown file type {ext or '(none)'!r}; expected .vmd, .pmx, .pmd or .npz")
    return 0


def describe_vmd(path) -> str:
    """A text description of a .vmd file (several lines)."""
    from ..body.bones import ALIASES
    from ..io.paths import printable
    from ..io.vmd import read_vmd

    vmd = read_vmd(path)
    version = ("Vocaloid Motion Data 0002" if vmd.version == "0002" else "Vocaloid Motion Data file (old)")
    lines = [f"{path}",
             f"  format:      {version}",
             f"  model name:  {printable(vmd.model_name) or '(none)'}",
             f"  duration:    {vmd.duration:.2f} s ({vmd.n_frames} frames at 30 fps, last key at frame "
             f"{vmd.last_frame})"]
    for name, count in vmd.counts().items():
        lines.append(f"  {name + ':':23s}{'absent' if count is None else count}")
    counts = vmd.bone_key_counts()
    lines.append(f"  bones with keys ({len(counts)}):")
    for name, n in counts.items():
        alias = ALIASES.get(name, "")
        lines.append(f"    {printable(name)}{' (' + alias + ')' if alias else ''}: {n}")
    return "\n".join(lines)


def describe_model(path) -> str:
    """Model name, bone count and the bone tree (children indented under parents)."""
    from ..body.skeleton import load_skeleton
    from ..io.paths import printable

    sk = load_skeleton(path)
    names = [printable(n) for n in sk.names]
    english = [printable(n) for n in getattr(sk, "english_names", [""] * len(names))]
    parents = [int(p) for p in sk.parents]
    children = {i: [] for i in range(-1, len(names))}
    for i, p in enumerate(parents):
        children[p if 0 <= p < len(names) and p != i else -1].append(i)
    lines = [f"{path}", f"  model name: {printable(sk.model_name) or '(none)'}", f"  bones: {len(names)}",
             f"  IK chains: {len(getattr(sk, 'ik_chains', []))}", "  bone tree:"]
    seen = set()
    stack = [(i, 0) for i in reversed(children[-1])]
    while stack:                                 # iterative: a deep or cyclic tree cannot recurse away
        i, depth = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        en = english[i] if i < len(english) else ""
        lines.append(f"    {'  ' * depth}{names[i]}{' (' + en + ')' if en else ''}")
        stack.extend((c, depth + 1) for c in reversed(children[i]))
    for i in range(len(names)):                  # bones in a parent cycle
        if i not in seen:
            lines.append(f"    {names[i]} (parent cycle)")
    return "\n".join(lines)
