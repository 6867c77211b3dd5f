"""The package's layers point down only, and ``import windval`` stays lazy.

The rules are those of ``docs/architecture.md``: a module may import modules of its own
floor or of the floors below it, never above; no two parts of the package (the units of
:data:`FLOORS`) import each other, even within a floor; the DataFlash codec imports nothing
of windval; the estimator (``windval.uas``) opens no files; imports inside functions exist
only where they keep start-up cheap (:data:`LAZY_IMPORTERS`: the command line, the xarray
entry point, the aircraft descriptor's writer), never to dodge a cycle.

The import graph is built from the source (``ast`` over every module of ``windval/``), so
that no way of importing walks around it: absolute and relative imports, imports inside
functions, ``importlib.import_module`` calls with a literal name, and the lazy-export
tables of :func:`windval._lazy.lazy_exports` (an entry is an import of its module).
``test_layer_check_catches_mutations`` applies forbidden imports to a copy of the package
and expects the check to fail for each.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "windval"

#: Floors from the bottom up; a module may import its own floor and those below.  Each entry
#: is a unit (a module or package, the longest prefix wins); units import each other in one
#: direction only.
FLOORS = [
    {"windval._version", "windval.errors", "windval._lazy", "windval._numba"},
    # windval.io.atomic (the atomic writer, standard library only) sits low so that every
    # writer can use it, config's aircraft YAML included.
    {"windval.contract", "windval.config", "windval.clock", "windval.io.atomic"},
    {"windval.io"},
    {"windval.state"},
    # the one reading core of api and backend (any file -> dataset)
    {"windval.reading"},
    {"windval.validation"},
    {"windval.uas"},
    {"windval.api", "windval.backend", "windval.accessor"},
    {"windval.simulate", "windval.live"},
    {"windval.campaign"},
    {"windval.cli", "windval"},
]

#: Modules allowed to import inside functions (start-up cost), with the reason.
LAZY_IMPORTERS = {
    "windval.cli": "the command line imports a command's machinery when it runs",
    "windval.backend": "xarray imports every backend entry point when listing engines",
    "windval.io.logs.tabular": "pint, scipy's Rotation and the frames only when a log needs them",
    "windval.io.logs.rosbag": "rosbags and the frames only when a bag is read",
    "windval.config.aircraft": "the writer is loaded when a descriptor is saved, not loaded",
}

#: The only modules of windval.io the estimator may use: it takes datasets, opens no file.
UAS_IO = {
    "windval.io.atomic": "the atomic writer (descriptors and reports are written through it)",
    "windval.io.common": "the name of the options-not-applied attribute it carries over",
}


@dataclass(frozen=True)
class Arrow:
    """One import of a windval module by another."""

    source: str
    target: str
    line: int
    how: str  # "import", "function" (inside a function), "import_module", "lazy table"

    def __str__(self) -> str:
        return f"{self.source}:{self.line} imports {self.target} ({self.how})"


def _module_name(path: Path, package: Path) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Every module of the package: dotted name -> source file."""
    return {_module_name(p, package): p for p in sorted(package.rglob("*.py"))}


def _resolve(name: str, known: dict[str, Path]) -> str:
    """The module a dotted name imports (``windval.io.read`` -> ``windval.io``)."""
    while name not in known and "." in name:
        name = name.rpartition(".")[0]
    return name


def _lazy_tables(tree: ast.Module) -> Iterator[tuple[int, str]]:
    """(line, module) of every entry of a table given to ``lazy_exports``."""
    tables: dict[str, ast.Dict] = {}
    for node in tree.body:
        target = None
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
        elif isinstance(node, ast.AnnAssign):
            target = node.target
        if isinstance(target, ast.Name) and isinstance(node.value, ast.Dict):
            tables[target.id] = node.value
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and _called(node) == "lazy_exports"):
            continue
        for arg in node.args[1:2]:
            table = tables.get(arg.id) if isinstance(arg, ast.Name) else arg
            assert isinstance(table, ast.Dict), f"line {node.lineno}: a lazy table not found"
            for value in table.values:
                if isinstance(value, ast.Constant) and isinstance(value.value, str):
                    yield value.lineno, value.value


def _called(call: ast.Call) -> str | None:
    func = call.func
    return func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)


def arrows(package: Path = PACKAGE) -> list[Arrow]:
    """Every import of a windval module in the package's source, however it is written."""
    known = modules(package)
    top = package.name
    out: list[Arrow] = []
    for module, path in known.items():
        tree = ast.parse(path.read_text(), str(path))
        here = module if path.name == "__init__.py" else module.rpartition(".")[0]

        def add(name: str, line: int, how: str, module: str = module) -> None:
            if name == top or name.startswith(top + "."):
                out.append(Arrow(module, _resolve(name, known), line, how))

        def visit(node: ast.AST, in_function: bool, here: str = here) -> None:
            for child in ast.iter_child_nodes(node):
                how = "function" if in_function else "import"
                if isinstance(child, ast.Import):
                    for alias in child.names:
                        add(alias.name, child.lineno, how)
                elif isinstance(child, ast.ImportFrom):
                    base = child.module or ""
                    if child.level:
                        parts = here.split(".")[: len(here.split(".")) - child.level + 1]
                        base = ".".join([*parts, *([child.module] if child.module else [])])
                    for alias in child.names:
                        full = f"{base}.{alias.name}"
                        add(full if full in known else base, child.lineno, how)
                elif isinstance(child, ast.Call) and _called(child) in (
                    "import_module",
                    "__import__",
                ):
                    first = child.args[0] if child.args else None
                    if isinstance(first, ast.Constant) and isinstance(first.value, str):
                        add(first.value, child.lineno, "import_module")
                nested = in_function or isinstance(
                    child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda
                )
                visit(child, nested)

        visit(tree, False)
        for line, target in _lazy_tables(tree):
            add(target, line, "lazy table")
    return out


def unit(module: str) -> str:
    """The unit of :data:`FLOORS` a module belongs to (the longest prefix)."""
    found = [p for floor in FLOORS for p in floor if module == p or module.startswith(p + ".")]
    assert found, f"{module} is in no floor of tests/test_layers.py"
    return max(found, key=len)


def floor(module: str) -> int:
    """The floor of a module (0 = bottom)."""
    own = unit(module)
    return next(i for i, f in enumerate(FLOORS) if own in f)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return sorted(found)


def unit_cycles(package: Path = PACKAGE, found: list[Arrow] | None = None) -> list[list[str]]:
    """Cycles between units (parts of the package that import each other)."""
    graph: dict[str, set[str]] = {}
    for a in arrows(package) if found is None else found:
        if unit(a.source) != unit(a.target):
            graph.setdefault(unit(a.source), set()).add(unit(a.target))
    return _cycles(graph)


def module_cycles(package: Path = PACKAGE) -> list[list[str]]:
    """Cycles between modules (a package's ``__init__`` importing its own modules excepted:
    Python runs it before any of them, so an import of the package by them is no cycle)."""
    graph: dict[str, set[str]] = {}
    for a in arrows(package):
        if not a.source.startswith(a.target + "."):
            graph.setdefault(a.source, set()).add(a.target)
    return _cycles(graph)


def layer_violations(package: Path = PACKAGE) -> list[str]:
    """Every broken rule of the module docstring, one line each."""
    problems: list[str] = []
    found = arrows(package)
    for a in found:
        if a.target in ("windval._version", "windval.errors"):
            continue
        if floor(a.target) > floor(a.source):
            problems.append(f"{a}: a floor above it")
        if a.how == "function" and a.source not in LAZY_IMPORTERS:
            problems.append(f"{a}: inside a function")
        if a.source.startswith("windval.io.dataflash") and not a.target.startswith(
            "windval.io.dataflash"
        ):
            problems.append(f"{a}: the DataFlash codec must import nothing of windval")
        if a.source.startswith("windval.io") and a.target.startswith(
            ("windval.state", "windval.uas", "windval.validation", "windval.campaign")
        ):
            problems.append(f"{a}: io knows no state, estimation or validation")
        if unit(a.source) == "windval.uas" and (
            a.target.startswith(("windval.api", "windval.backend", "windval.campaign"))
            or (unit(a.target) == "windval.io" and a.target not in UAS_IO)
        ):
            problems.append(f"{a}: the estimator takes datasets and opens no file")
    problems.extend(
        f"units import each other: {' <-> '.join(c)}" for c in unit_cycles(package, found)
    )
    return problems


def test_modules_are_in_floors():
    for module in modules():
        unit(module)


#: Known breaks of the rules (source, target), each removed by the change that mends it.
KNOWN: list[tuple[str, str]] = []


def _known(problem: str) -> bool:
    return any(problem.startswith(a) and b in problem for a, b in KNOWN)


def test_layers_point_down():
    assert [p for p in layer_violations() if not _known(p)] == []


def test_no_module_cycles():
    assert module_cycles() == []


def test_arrows_of_every_kind_are_seen():
    """The graph holds each kind of import the package uses (a guard on the parser)."""
    seen = {(a.source, a.target, a.how) for a in arrows()}
    assert ("windval", "windval.api", "lazy table") in seen
    assert ("windval.uas", "windval.uas.wind", "lazy table") in seen
    assert any(how == "function" and src == "windval.cli" for src, _, how in seen)


def _append(relative: str, text: str) -> Callable[[Path], str]:
    def mutate(copy: Path) -> str:
        path = copy / relative
        path.write_text(path.read_text() + text)
        return _module_name(path, copy)

    return mutate


def _lazy_entry(copy: Path) -> str:
    path = copy / "uas" / "__init__.py"
    source = path.read_text()
    assert '    "drbwindpro": ' in source
    path.write_text(
        source.replace(
            '    "drbwindpro": ',
            '    "run": "windval.campaign.runner",\n' + '    "drbwindpro": ',
            1,
        )
    )
    return "windval.uas"


#: Forbidden imports that a mutation review added to a copy of the package.
MUTATIONS = {
    "relative": _append("state/segments.py", "\nfrom ..campaign import plan  # noqa\n"),
    "import_module": _append(
        "io/netcdf.py",
        "\nimport importlib\n\n_RUNNER = importlib.import_module('windval.campaign.runner')\n",
    ),
    "lazy table": _lazy_entry,
    "validation -> uas": _append(
        "validation/metrics.py", "\nfrom windval.uas.wind import estimate_wind  # noqa\n"
    ),
    "absolute": _append("contract/checks.py", "\nimport windval.cli  # noqa\n"),
}


@pytest.mark.parametrize("name", MUTATIONS)
def test_layer_check_catches_mutations(name, tmp_path):
    copy = tmp_path / "windval"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    mutated = MUTATIONS[name](copy)
    problems = layer_violations(copy)
    assert problems, f"the {name} mutation of {mutated} passed the layer check"
    assert any(p.startswith(mutated + ":") for p in problems), problems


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
    # nothing of io, not even the atomic writer (config.aircraft loads it when it saves)
    assert not any(m.startswith(("windval.io", "windval.state")) for m in loaded)


def test_saving_a_descriptor_loads_only_the_atomic_writer():
    loaded = _loaded_after(
        "import tempfile, pathlib; from windval.config.aircraft import load_aircraft, "
        "save_aircraft; save_aircraft(load_aircraft('3dr-solo-2018'), "
        "pathlib.Path(tempfile.mkdtemp()) / 'a.yaml')"
    )
    assert {m for m in loaded if m.startswith("windval.io")} == {"windval.io", "windval.io.atomic"}


def test_the_estimator_loads_no_reader():
    """``windval.uas`` takes datasets: importing its dataset API, the calibration and the
    system identification loads no reader, no ``api``, ``backend`` or ``campaign``."""
    loaded = _loaded_after(
        "import windval.uas.wind, windval.uas.calibration, windval.uas.sysid.identification"
    )
    io = {m for m in loaded if m.startswith("windval.io")}
    assert io <= {"windval.io", *UAS_IO, "windval.io.report"}, io
    assert not any(
        m.startswith(("windval.api", "windval.backend", "windval.campaign", "windval.state.build"))
        for m in loaded
    )
