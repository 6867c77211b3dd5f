"""The package's layers point down only, and ``import windval`` stays lazy.

The rules are those of ``docs/architecture.md``: a module may import modules of its own
layer or of the layers below it, never above; the DataFlash codec imports nothing of
windval; imports inside functions exist only where they keep start-up cheap (the command
line and the xarray entry point), never to dodge a cycle.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "windval"

#: Layers from the bottom up; a module may import its own layer and those below.
LAYERS = [
    {"windval._version", "windval.errors", "windval._lazy", "windval._numba"},
    # windval.io.atomic (the atomic writer, standard library only) sits low so that every
    # writer can use it, config's aircraft YAML included.
    {"windval.contract", "windval.config", "windval.clock", "windval.io.atomic"},
    {"windval.io"},
    {"windval.state"},
    {"windval.api", "windval.backend"},
    {"windval.uas"},
    {"windval.simulate", "windval.validation", "windval.live"},
    {"windval.campaign"},
    {"windval.cli", "windval"},
]

#: Modules allowed to import inside functions (start-up cost), with the reason.
LAZY_IMPORTERS = {
    "windval.cli": "the command line imports a command's machinery when it runs",
    "windval.backend": "xarray imports every backend entry point when listing engines",
    "windval.io.logs.tabular": "pint, scipy's Rotation and the frames only when a log needs them",
    "windval.io.logs.rosbag": "rosbags and the frames only when a bag is read",
}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> int:
    best, depth = None, -1
    for i, layer in enumerate(LAYERS):
        for prefix in layer:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > depth:
                best, depth = i, len(prefix)
    assert best is not None, f"{module} is in no layer of tests/test_layers.py"
    return best


def _imports(path: Path) -> list[tuple[str, bool]]:
    """(imported windval module, inside a function?) of a source file."""
    tree = ast.parse(path.read_text())
    out: list[tuple[str, bool]] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            nested = in_function or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
            if isinstance(child, ast.Import):
                out.extend((a.name, in_function) for a in child.names)
            elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                out.extend(
                    (
                        f"{child.module}.{a.name}" if child.module == "windval" else child.module,
                        in_function,
                    )
                    for a in child.names
                )
            visit(child, nested)

    visit(tree, False)
    return [(m, f) for m, f in out if m == "windval" or m.startswith("windval.")]


SOURCES = sorted(PACKAGE.rglob("*.py"))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: _module_name(p))
def test_layers_point_down(path):
    module = _module_name(path)
    own = _layer(module)
    for imported, in_function in _imports(path):
        if imported in ("windval._version", "windval.errors"):
            continue
        assert _layer(imported) <= own, f"{module} imports {imported}, a layer above it"
        if in_function:
            assert module in LAZY_IMPORTERS, f"{module} imports {imported} inside a function"
        if module.startswith("windval.io.dataflash"):
            assert imported.startswith("windval.io.dataflash"), (
                f"the DataFlash codec must import nothing of windval ({module}: {imported})"
            )


def test_io_knows_no_state_or_estimation():
    for path in (PACKAGE / "io").rglob("*.py"):
        for imported, _ in _imports(path):
            assert not imported.startswith(
                ("windval.state", "windval.uas", "windval.validation", "windval.campaign")
            ), f"{_module_name(path)} imports {imported}"


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print('\\n'.join(sorted(sys.modules)))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(run.stdout.split())


def test_import_windval_is_lazy():
    loaded = _loaded_after("import windval")
    assert not {"numpy", "pandas", "xarray", "scipy"} & loaded
    assert {m for m in loaded if m.startswith("windval")} <= {
        "windval",
        "windval._version",
        "windval._lazy",
        "windval.errors",
    }


def test_models_import_no_reader_nor_pandas():
    loaded = _loaded_after("import windval.uas.models")
    assert "pandas" not in loaded and "xarray" not in loaded
    # windval.io.atomic (standard library only; config's aircraft YAML is written through it)
    # is the one module of windval.io allowed here.
    allowed = {"windval.io", "windval.io.atomic"}
    assert not any(
        m.startswith(("windval.io", "windval.state")) and m not in allowed for m in loaded
    )
