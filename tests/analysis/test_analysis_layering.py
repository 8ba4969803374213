"""The analysis package has no import circle (imports inside functions count too): only the entry
point imports :mod:`.cli`; the old ``python -m torchrl_select.analysis.export`` and ``.results``
run the package's entry point (``runpy``, at run time), so their modules import no CLI."""

import ast
from pathlib import Path

import torchrl_select.analysis as analysis

PACKAGE = Path(analysis.__file__).parent


def _imports(path: Path) -> set[str]:
    """The modules of the analysis package that the file at ``path`` imports."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            names = [node.module or ""] if node.level == 0 else []
            if node.level == 1:  # from . import x / from .x import y
                names = [f"torchrl_select.analysis.{node.module or a.name}" for a in node.names]
        else:
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
        found |= {n.split(".")[2] for n in names if n.startswith("torchrl_select.analysis.")}
    return found


def test_there_is_no_import_circle():
    graph = {p.stem: _imports(p) - {p.stem} for p in PACKAGE.glob("*.py") if p.stem != "__init__"}

    def visit(module: str, path: tuple[str, ...]) -> None:
        assert module not in path, " -> ".join([*path, module])
        for dep in graph.get(module, ()):
            visit(dep, (*path, module))

    assert graph["cli"] >= {"export", "results"}  # the graph is read, not empty
    for module in graph:
        visit(module, ())


def test_only_the_entry_points_import_the_cli():
    importers = sorted(m for p in PACKAGE.glob("*.py") if "cli" in _imports(p) for m in [p.stem])
    assert importers == ["__main__"]
