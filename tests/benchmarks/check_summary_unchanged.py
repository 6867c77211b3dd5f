"""Check: two campaign runs' ``summary.json`` are the same, number for number.

Run on demand (not part of the test suite)::

    python tests/benchmarks/check_summary_unchanged.py BEFORE_DIR AFTER_DIR [--ignore KEY ...]

``BEFORE_DIR`` and ``AFTER_DIR`` are campaign output folders (``windval campaign ... --out``)
or ``summary.json`` files. Every value is compared exactly: numbers with ``==`` (an int and
the equal float are different, 1 and 1.0, and so are two floats one ulp apart), strings,
booleans, nulls, list lengths and dictionary keys. Each difference is printed with its JSON
path (``$.comparisons[3].speed_rmse: 0.1 != 0.2``); exit status 0 when none, 1 when any,
2 on bad input.

Ignored by default: ``$.generated_utc`` (the wall-clock time the summary was written). The
summary's other entries are outputs of the run or relative paths inside the output folder,
so they must match; ``--ignore`` adds a top-level key or a JSON path to skip.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

#: JSON paths that legitimately differ between two runs of the same inputs.
IGNORED = ("$.generated_utc",)


def load_summary(path: str | Path) -> Any:
    """The parsed ``summary.json`` of a campaign output folder (or the file itself).

    Parameters
    ----------
    path : str or Path
        An output folder or a ``summary.json`` file.

    Returns
    -------
    Any
        The parsed JSON.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "summary.json"
    return json.loads(path.read_text(encoding="utf-8"))


def _same_number(a: Any, b: Any) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def differences(before: Any, after: Any, path: str = "$", ignored: tuple[str, ...] = IGNORED):
    """Every difference between two JSON values, as ``(json_path, before, after)``.

    Parameters
    ----------
    before, after : Any
        Parsed JSON values.
    path : str
        The JSON path of these values.
    ignored : tuple of str
        JSON paths to skip.

    Returns
    -------
    list of tuple
        ``(path, before, after)``; a key present on one side only has the string
        ``"<absent>"`` on the other.

    Examples
    --------
    >>> differences({"a": [1, 2.0], "t": "x"}, {"a": [1, 2.5], "t": "y"}, ignored=("$.t",))
    [('$.a[1]', 2.0, 2.5)]
    >>> differences({"n": 1}, {"n": 1.0})
    [('$.n', 1, 1.0)]
    """
    if path in ignored:
        return []
    if isinstance(before, dict) and isinstance(after, dict):
        out = []
        for key in list(before) + [k for k in after if k not in before]:
            sub = f"{path}.{key}"
            if key not in after:
                out.append((sub, before[key], "<absent>"))
            elif key not in before:
                out.append((sub, "<absent>", after[key]))
            else:
                out += differences(before[key], after[key], sub, ignored)
        return out
    if isinstance(before, list) and isinstance(after, list):
        out = []
        if len(before) != len(after):
            out.append((f"{path}.length", len(before), len(after)))
        for i, (a, b) in enumerate(zip(before, after, strict=False)):
            out += differences(a, b, f"{path}[{i}]", ignored)
        return out
    return [] if _same_number(before, after) else [(path, before, after)]


def count_numbers(value: Any) -> int:
    """How many numbers (ints and floats, not booleans) a JSON value holds."""
    if isinstance(value, dict):
        return sum(count_numbers(v) for v in value.values())
    if isinstance(value, list):
        return sum(count_numbers(v) for v in value)
    return int(isinstance(value, int | float) and not isinstance(value, bool))


def main(argv: list[str] | None = None) -> int:
    """Compare two summaries; print the differences; 0 same, 1 different, 2 bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--ignore", action="append", default=[], metavar="KEY")
    args = parser.parse_args(argv)
    ignored = (*IGNORED, *(k if k.startswith("$") else f"$.{k}" for k in args.ignore))
    try:
        before, after = load_summary(args.before), load_summary(args.after)
    except (OSError, ValueError) as exc:
        print(f"check_summary_unchanged: error: {exc}", file=sys.stderr)
        return 2
    found = differences(before, after, ignored=ignored)
    for where, a, b in found:
        print(f"{where}: {a!r} != {b!r}")
    print(
        f"{len(found)} difference(s); {count_numbers(before)} numbers before, "
        f"{count_numbers(after)} after; ignored: {', '.join(ignored)}"
    )
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
