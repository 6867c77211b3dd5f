"""``windval.io.combine.file_labels``: names that tell an archive's files apart."""

from __future__ import annotations

from pathlib import PurePosixPath

from hypothesis import given
from hypothesis import strategies as st

from windval.io.combine import file_labels

_PARTS = st.sampled_from(["2018", "2019", "sodar", "a", "0605.sdr", "0606.sdr"])
_PATHS = st.lists(st.lists(_PARTS, min_size=1, max_size=4).map("/".join), max_size=8)


@given(_PATHS)
def test_labels_are_the_shortest_tails_that_tell_the_paths_apart(paths):
    labels = file_labels(paths)
    assert len(labels) == len(paths)
    # distinct paths, distinct labels; one path given twice, one label (its whole text)
    assert len(set(labels)) == len(set(paths))
    assert len(set(zip(paths, labels, strict=True))) == len(set(paths))
    for path, label in zip(paths, labels, strict=True):
        own, tail = PurePosixPath(path).parts, PurePosixPath(label).parts
        assert own[-len(tail) :] == tail  # a tail of the path, ending in its name
        others = [PurePosixPath(p).parts for p in paths if p != path]
        # no shorter tail would do: another path ends with it (a path given twice has no
        # tail of its own)
        shorter = own[-len(tail) + 1 :] if len(tail) > 1 and paths.count(path) == 1 else None
        assert shorter is None or any(o[-len(shorter) :] == shorter for o in others)


def test_unique_names_are_their_own_labels():
    assert file_labels(["x/0605.sdr", "y/0606.sdr"]) == ["0605.sdr", "0606.sdr"]
    assert file_labels(["lr/2018/0605.sdr", "lr/2019/0605.sdr"]) == [
        "2018/0605.sdr",
        "2019/0605.sdr",
    ]
    assert file_labels([]) == []
