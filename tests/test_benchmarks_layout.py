"""The benchmarks folder stays walkable: at most 12 scripts at its top level, each saying how it is run,
and every benchmark command the README names points at a file that exists (issue 26)."""
from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "benchmarks"
MAX_SCRIPTS = 12
#: a command as the README and the docstrings spell it: ``python benchmarks/NAME.py`` (or under studies/)
COMMAND = re.compile(r"python3? (benchmarks/(?:[\w-]+/)*[\w-]+\.py)")
#: any path to a benchmark script, except one in a ``git show COMMIT:benchmarks/...`` (a script of the past)
PATH = re.compile(r"(?<![\w:/.])(benchmarks/(?:[\w-]+/)*[\w-]+\.py)")


def scripts() -> list[Path]:
    """The top-level scripts: ``benchmarks/*.py`` not starting with an underscore (helper modules)."""
    return sorted(p for p in BENCH.glob("*.py") if not p.name.startswith("_"))


def test_at_most_twelve_top_level_scripts():
    names = [p.name for p in scripts()]
    assert 0 < len(names) <= MAX_SCRIPTS, f"{len(names)} scripts in benchmarks/ (at most {MAX_SCRIPTS}): {names}"


def test_every_script_names_its_own_command():
    for p in scripts():
        doc = ast.get_docstring(ast.parse(p.read_text(encoding="utf-8")))
        assert doc, f"{p.name} has no module docstring"
        own = {m for m in COMMAND.findall(doc)}
        assert f"benchmarks/{p.name}" in own, f"{p.name}'s docstring names no `python benchmarks/{p.name}` command"
        assert "README" in doc, f"{p.name}'s docstring does not say which README figure or table it makes"


def test_readme_names_every_script():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    named = set(COMMAND.findall(readme))
    for p in scripts():
        assert f"benchmarks/{p.name}" in named, f"the README names no `python benchmarks/{p.name}` command"


def test_studies_name_their_command_and_are_indexed():
    index = (BENCH / "studies" / "README.md").read_text(encoding="utf-8")
    for p in sorted((BENCH / "studies").glob("*.py")):
        doc = ast.get_docstring(ast.parse(p.read_text(encoding="utf-8")))
        assert doc and f"benchmarks/studies/{p.name}" in COMMAND.findall(doc), p.name
        assert f"`{p.name}`" in index, f"benchmarks/studies/README.md does not list {p.name}"


def test_readme_and_docs_commands_exist():
    texts = {"README.md": (REPO / "README.md").read_text(encoding="utf-8")}
    texts.update({f"docs/{p.name}": p.read_text(encoding="utf-8") for p in (REPO / "docs").glob("*.md")})
    for name, text in texts.items():
        for rel in PATH.findall(text):
            assert (REPO / rel).is_file(), f"{name} names {rel}, which does not exist"
    # the README's figures name their commands; a regex gone blind would find none
    assert len(set(COMMAND.findall(texts["README.md"]))) >= MAX_SCRIPTS


def test_docs_benchmarks_lists_every_script():
    table = (REPO / "docs" / "benchmarks.md").read_text(encoding="utf-8")
    for p in scripts():
        assert f"benchmarks/{p.name}" in table, f"docs/benchmarks.md does not list {p.name}"
