"""load_yaml refuses hostile files (issue 15) before any validation, at their line."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
import yaml

from windval.config import yamlfile
from windval.config.yamlfile import MAX_BYTES, MAX_DEPTH, MAX_NODES, load_yaml
from windval.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]


def _write(tmp_path: Path, text: str, name: str = "f.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _refused(path: Path, match: str) -> ConfigError:
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=match) as err:
        load_yaml(path)
    # well under a second on an idle machine; generous for a loaded one
    assert time.perf_counter() - start < 5.0
    assert "\n" not in str(err.value)
    return err.value


def _laughs(levels: int = 9) -> str:
    """The 'billion laughs': each level an anchored list of nine aliases of the last."""
    lines = ["reader:", '  a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels + 1):
        lines.append(f"  a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_shipped_files_load_as_plain_pyyaml_does():
    # the oracle: PyYAML's own safe loader on every YAML file windval ships
    files = [*ROOT.glob("campaigns/*.yaml"), *ROOT.glob("instruments/*.yaml")]
    files += list((ROOT / "windval" / "contract" / "variables").glob("*.yaml"))
    assert len(files) > 5
    for path in files:
        data, node = load_yaml(path)
        assert data == yaml.safe_load(path.read_text(encoding="utf-8")), path
        assert node is not None


def test_line_numbers_and_merge_keys_still_work(tmp_path):
    path = _write(tmp_path, "base: &b {x: 1, y: 2}\n# note\nc:\n  <<: *b\n  y: 3\n")
    data, node = load_yaml(path)
    assert data == {"base": {"x": 1, "y": 2}, "c": {"x": 1, "y": 3}}
    assert yamlfile.line_of(node, ("c", "y")) == 5


def test_alias_bomb_is_refused_at_the_alias(tmp_path):
    # 9 levels x 9: about 4.3e8 nodes once expanded; refused where the count passes MAX_NODES
    path = _write(tmp_path, _laughs())
    err = _refused(path, r"aliases expand to more than")
    # by hand: a0 is 10 nodes, a(k) 1 + 9 * a(k-1): 91, 820, 7381, 66430; with the mapping
    # and its keys the document stands for 8309 nodes after a3 (line 5), a4 (line 6) passes
    assert MAX_NODES == 20_000
    assert err.line == 6


def test_small_aliases_are_fine(tmp_path):
    path = _write(tmp_path, _laughs(levels=2))
    data, _ = load_yaml(path)
    assert data["reader"]["a2"] == [[["lol"] * 9] * 9] * 9


def test_recursive_alias_is_refused(tmp_path):
    err = _refused(_write(tmp_path, "a: 1\nb: &x [1, *x]\n"), r"alias \*x inside its own anchor")
    assert err.line == 2


def test_a_file_too_large_is_refused_before_reading(tmp_path):
    # the reviewer's 20 MiB title; the limit is one byte past MAX_BYTES
    path = _write(tmp_path, 'title: "' + "x" * (MAX_BYTES - 9) + '"\n')
    assert path.stat().st_size == MAX_BYTES + 1
    _refused(path, rf"reads at most {MAX_BYTES}")


def test_a_long_scalar_is_refused_at_its_line(tmp_path):
    path = _write(tmp_path, "a: 1\ntitle: " + "x" * (yamlfile.MAX_SCALAR + 1) + "\n")
    assert _refused(path, r"YAML value of 65537 characters").line == 2


@pytest.mark.parametrize("opening,closing", [("[", "]"), ("{a: ", "}")])
def test_deep_nesting_is_refused(tmp_path, opening, closing):
    path = _write(tmp_path, "x: 1\ny: " + opening * 5000 + "1" * (opening != "[") + closing * 5000)
    err = _refused(path, r"nest")
    assert err.line == 2


def test_nesting_up_to_the_limit_is_read(tmp_path):
    path = _write(tmp_path, "[" * MAX_DEPTH + "]" * MAX_DEPTH)
    data, _ = load_yaml(path)
    for _ in range(MAX_DEPTH - 1):
        data = data[0]
    assert data == []


def test_a_5000_digit_number_is_refused(tmp_path):
    path = _write(tmp_path, "a: 1\nperiod: " + "9" * 5000 + "\n")
    assert _refused(path, r"a number of 5000 characters").line == 2


def test_a_quoted_long_digit_string_is_a_string(tmp_path):
    data, _ = load_yaml(_write(tmp_path, 'a: "' + "9" * 500 + '"\n'))
    assert data == {"a": "9" * 500}


def test_too_many_nodes(tmp_path):
    path = _write(tmp_path, "a: [" + ", ".join(["0"] * (MAX_NODES + 10)) + "]\n")
    _refused(path, rf"more than {MAX_NODES} nodes")


def test_a_duplicate_key_names_both_lines(tmp_path):
    path = _write(tmp_path, "a: 1\nb:\n  c: 2\n  d: 3\n  c: 4\n")
    err = _refused(path, r"duplicate key 'c' \(lines 3 and 5\)")
    assert err.line == 5


def test_a_bad_value_is_an_error_at_its_line(tmp_path):
    # PyYAML's constructor raises ValueError for an impossible date: no line, no ConfigError
    err = _refused(_write(tmp_path, "a: 1\ndate: 2018-13-45\n"), r"month must be in 1\.\.12")
    assert err.line == 2


def test_python_tags_are_refused(tmp_path):
    path = _write(tmp_path, 'a: !!python/object/apply:os.system ["true"]\n')
    assert _refused(path, r"could not determine a constructor").line == 1


def test_a_folder_is_refused(tmp_path):
    _refused(tmp_path, r"cannot read YAML file: a folder")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    _refused(fifo, r"not a regular file")


def test_a_device_is_refused():
    if not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero")
    _refused(Path("/dev/zero"), r"not a regular file")
