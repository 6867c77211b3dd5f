"""No module of windval imports another module's private (underscore) names.

Shared code has a public name in the module that owns it, listed in its ``__all__``; a name
with a leading underscore is its module's own business.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "windval"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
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
