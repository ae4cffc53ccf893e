"""The package's shape: imports point down the data flow, and argparse stays in the command layer."""

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "src" / "gpchoreo"

# io <- body <- music / learn <- make <- measure / show <- commands, cli, the API. music and learn are
# siblings, but learning a style needs grids (learn -> music), never the other way round.
RANK = {"errors": 0, "io": 1, "body": 2, "music": 3, "learn": 4, "make": 5, "measure": 6, "show": 6,
        "styles": 0, "commands": 7, "cli": 7, "__main__": 8, "__init__": 9}
TOP_LEVEL = {"__init__.py", "__main__.py", "errors.py", "cli.py"}


def _stage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path):
    """(line, absolute gpchoreo module) of every import in a file, lazy ones included."""
    rel = path.relative_to(PKG.parent).with_suffix("")
    pkg = list(rel.parts[:-1]) if rel.name != "__init__" else list(rel.parts[:-1])
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
                names = [mod] if node.module else [f"{mod}.{a.name}" for a in node.names]
            else:
                names = [node.module or ""]
            for m in names:
                yield node.lineno, m
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name


def test_only_the_entry_points_stay_at_the_top_level():
    assert {p.name for p in PKG.glob("*.py")} == TOP_LEVEL


def test_imports_follow_the_data_flow():
    bad = []
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG)
        own = rel.parts[0].removesuffix(".py")
        for line, mod in _imports(path):
            if not mod.startswith("gpchoreo"):
                continue
            target = _stage(mod)
            if target == "__init__" and mod != "gpchoreo":
                continue
            if target in RANK and own in RANK and RANK[target] > RANK[own] and mod != "gpchoreo.__version__":
                bad.append(f"{rel}:{line} imports {mod}")
    assert not bad, "imports against the data flow:\n" + "\n".join(bad)


def test_no_argparse_below_the_command_layer():
    users = []
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG)
        if rel.parts[0] in ("commands", "cli.py"):
            continue
        if any(m == "argparse" for _, m in _imports(path)) or "Namespace" in path.read_text(encoding="utf-8"):
            users.append(str(rel))
    assert not users, f"argparse outside cli/commands: {users}"


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph() -> dict[str, set[str]]:
    """gpchoreo module -> the gpchoreo modules it imports, lazy imports included.

    ``from .pkg import sub`` counts as an import of the submodule ``pkg.sub`` when that is a module, else of
    ``pkg``. Package ``__init__.py`` files are left out as importers: their re-exports are the public API,
    not a dependency between two rooms.
    """
    modules = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        if path.name == "__init__.py":
            continue
        pkg = name.split(".")[:-1]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([node.module] if node.module else [])) \
                    if node.level else (node.module or "")
                for a in node.names:
                    deps.add(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[name] = {d for d in deps if d in modules and d != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_the_import_graph_sees_lazy_imports():
    graph = _import_graph()
    # learn/style.py imports the skeleton only inside cluster_poses
    assert "gpchoreo.body.skeleton" in graph["gpchoreo.learn.style"]


def test_no_import_circles():
    circles = _cycles(_import_graph())
    assert not circles, "modules that import each other (directly or round a loop):\n" + "\n".join(
        " <-> ".join(c) for c in circles)
