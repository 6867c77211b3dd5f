"""No module of windval imports another module's private (underscore) names, or reaches
one as an attribute of another module (``import windval.x as m; m._f``).

Shared code has a public name in the module that owns it, listed in its ``__all__``; a name
with a leading underscore is its module's own business.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "windval"


def _module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def private_imports(package: Path = PACKAGE) -> list[str]:
    """``<module>:<line> imports <name> from <module>`` for every private name imported from
    another windval module (relative imports resolved)."""
    found = []
    for path in sorted(package.rglob("*.py")):
        module = _module_name(path)
        here = module if path.name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not isinstance(node, ast.ImportFrom):
                continue
            base = node.module or ""
            if node.level:
                parts = here.split(".")[: len(here.split(".")) - node.level + 1]
                base = ".".join([*parts, *([node.module] if node.module else [])])
            if base != "windval" and not base.startswith("windval."):
                continue
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    found.append(f"{module}:{node.lineno} imports {alias.name} from {base}")
    return found


def _resolve_from(node: ast.ImportFrom, here: str) -> str:
    """The absolute module name of a ``from ... import`` (relative levels resolved)."""
    base = node.module or ""
    if node.level:
        parts = here.split(".")[: len(here.split(".")) - node.level + 1]
        base = ".".join([*parts, *([node.module] if node.module else [])])
    return base


def _is_module(name: str, package: Path) -> bool:
    """Whether ``name`` (``windval.x.y``) is a module or package of the source tree."""
    path = package.parent.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _owner(name: str, package: Path) -> str:
    """The module that defines ``name``: itself when a module, else its longest module prefix."""
    while name and not _is_module(name, package):
        name = name.rpartition(".")[0]
    return name


def _dotted(node: ast.expr) -> list[str] | None:
    """``a.b.c`` as ``["a", "b", "c"]`` (None for anything but names and attributes)."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id, *reversed(parts)]


def private_attribute_uses(package: Path = PACKAGE) -> list[str]:
    """``<module>:<line> uses <module>.<name>`` for every private name reached as an
    attribute of another windval module: ``import windval.x as m; m._f``,
    ``from windval import x; x._f``, ``from . import x; x._f`` and ``windval.x._f``, and
    a class's private name reached from another module (``from windval.x import C; C._f``).

    Names bound to a module anywhere in a file (imports at the top or inside functions)
    count for the whole file, which may over-report a shadowed name but misses none.
    """
    found = []
    for path in sorted(package.rglob("*.py")):
        module = _module_name(path, package)
        here = module if path.name == "__init__.py" else module.rpartition(".")[0]
        tree = ast.parse(path.read_text(), str(path))
        bound: dict[str, str] = {}  # local name -> windval module
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name == "windval" or alias.name.startswith("windval."):
                        if alias.asname:
                            bound[alias.asname] = alias.name
                        else:
                            bound["windval"] = "windval"
            elif isinstance(node, ast.ImportFrom):
                base = _resolve_from(node, here)
                if base != "windval" and not base.startswith("windval."):
                    continue
                for alias in node.names:
                    bound[alias.asname or alias.name] = f"{base}.{alias.name}"
        for node in ast.walk(tree):
            if not isinstance(node, ast.Attribute):
                continue
            if not node.attr.startswith("_") or node.attr.startswith("__"):
                continue
            chain = _dotted(node.value)
            if chain is None or chain[0] not in bound:
                continue
            target = bound[chain[0]]
            for part in chain[1:]:  # windval.x.y: follow the submodules
                if not _is_module(target, package):
                    break
                target = f"{target}.{part}"
            if _owner(target, package) != module:
                found.append(f"{module}:{node.lineno} uses {target}.{node.attr}")
    return found


def test_no_private_name_is_reached_as_an_attribute_of_another_module():
    assert private_attribute_uses() == []


def test_the_attribute_check_catches_each_way_of_reaching_a_private_name(tmp_path):
    """The check finds ``module._name`` however the module was imported, and
    ``Class._name`` of a class imported from another module (a small package with each
    form; the owner's own use is allowed)."""
    package = tmp_path / "windval"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("")
    (package / "sub" / "owner.py").write_text(
        "def _helper():\n    return 1\n\n\nclass Thing:\n    _cache = {}\n\n\n"
        "def own():\n    return Thing._cache, _helper()\n"
    )
    (package / "sub" / "user.py").write_text(
        "import windval.sub.owner as m\n"
        "import windval.sub.owner\n"
        "from windval.sub import owner\n"
        "from . import owner as rel\n"
        "\n"
        "def f():\n"
        "    from windval.sub import owner as late\n"
        "    return m._helper(), windval.sub.owner._helper(), owner._helper(), rel._helper(), "
        "late._helper(), owner.__name__\n"
        "\n"
        "def g():\n"
        "    from windval.sub.owner import Thing\n"
        "    return Thing._cache\n"
    )
    found = private_attribute_uses(package)
    assert sorted(found) == sorted(
        [f"windval.sub.user:{line} uses windval.sub.owner._helper" for line in [8] * 5]
        + ["windval.sub.user:12 uses windval.sub.owner.Thing._cache"]
    ), found


def test_no_private_name_is_imported_from_another_module():
    assert private_imports() == []


def test_the_shared_names_are_public_and_listed():
    """The names the ASC readers and the estimator's modules share are in their owners'
    ``__all__`` (they were private names until issue 16)."""
    shared = {
        "windval.io.ground.asc_common": ["strict_number", "load", "to_utc", "KIND_SDR"],
        "windval.uas.schedule": ["translation_flags", "grid_interval", "schedule_flight"],
        "windval.uas.result": ["as_array", "resolve_aircraft", "trimmed_attitude"],
        "windval.config.yamlfile": ["line_of"],
    }
    for module, names in shared.items():
        owner = importlib.import_module(module)
        for name in names:
            assert name in owner.__all__ and hasattr(owner, name), (module, name)
