"""A regular install holds every package of the source tree (pyproject lists them by hand).

Found by `.ci/run`'s first README command: `pip install .` left out `windval.campaign.validate`
when it became a package, and the main job failed with ModuleNotFoundError while the editable
install (the tests') worked. The oracle is the file system: every folder of ``windval/`` with an
``__init__.py`` is listed in ``[tool.setuptools] packages``.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_installed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "packages"
    ])  # fmt: skip
    found = {
        ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "windval").rglob("__init__.py")
    }
    assert found - listed == set(), "add these to [tool.setuptools] packages in pyproject.toml"
