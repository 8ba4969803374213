"""The training package's layering: app → train → parts, resume, records → the samplers.

No module imports one above it, and there is no import circle; the samplers import nothing of
the training code. Imports inside functions count too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import torchrl_select
import torchrl_select.training as training

PACKAGE = Path(training.__file__).parent
#: Each module's layer: a module imports modules of its own layer or below, never above.
LAYERS = {
    "app": 3,
    "train": 2,
    "parts": 1,
    "resume": 1,
    "records": 1,
    "config": 0,
    "slurm": 0,
    "video": 0,
}


def _imports(path: Path, package: str = "torchrl_select.training") -> set[str]:
    """The modules of ``package`` that the file at ``path`` imports ('' for the package)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            if name == package:
                found.add("")
            elif name.startswith(f"{package}."):
                found.add(name.removeprefix(f"{package}.").split(".")[0])
    return found & ({""} | set(LAYERS)) if package.endswith("training") else found


def test_every_module_has_a_layer_and_there_are_at_most_ten():
    modules = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"}
    assert modules == set(LAYERS)
    assert len(modules) + 1 <= 10


@pytest.mark.parametrize("module", sorted(LAYERS))
def test_no_module_imports_one_above_it(module):
    imported = _imports(PACKAGE / f"{module}.py") - {module}
    assert "" not in imported, f"{module} imports the package itself (its __init__ imports all)"
    above = sorted(m for m in imported if LAYERS[m] > LAYERS[module])
    assert not above, f"{module} (layer {LAYERS[module]}) imports {above}"


def test_there_is_no_import_circle():
    graph = {m: _imports(PACKAGE / f"{m}.py") - {m, ""} for m in LAYERS}

    def visit(module: str, path: tuple[str, ...]) -> None:
        assert module not in path, " -> ".join([*path, module])
        for dep in graph[module]:
            visit(dep, (*path, module))

    for module in graph:
        visit(module, ())


def test_the_samplers_import_nothing_of_the_training_code():
    root = Path(torchrl_select.__file__).parent
    for path in sorted(root.glob("*.py")):
        assert not _imports(path), f"{path.name} imports torchrl_select.training"
