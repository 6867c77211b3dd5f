"""The examples in windval's docstrings run and print what they say (numpydoc
``Examples``, as MetPy's are checked).

Every module of the package is imported and its doctests are run by the standard library's
:mod:`doctest`, in a temporary working folder (an example that writes a file writes it
there).  Until this test, the suite did not run them, and one session's example broke a
catalogue test unseen.
"""

from __future__ import annotations

import doctest
import importlib
import io
import pkgutil

import pytest

import windval


def _examples(name: str) -> list[doctest.DocTest]:
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    return [t for t in finder.find(module, name) if t.examples]


#: The modules with examples (every module of the package is imported to find them).
MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(windval.__path__, prefix="windval.")
    if not m.name.endswith("__main__") and _examples(m.name)
)


def test_examples_are_found():
    assert len(MODULES) >= 40  # 48 modules had examples when this test was written


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    tests = _examples(name)
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t, out=out.write)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, out.getvalue()
