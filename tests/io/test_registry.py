"""The reader registry: a format name is registered once."""

from __future__ import annotations

import pytest

from windval.errors import ConfigError
from windval.io import READERS
from windval.io.reader import Reader
from windval.io.registry import register

NAME = "test-duplicate-format"


def _reader(description: str) -> Reader:
    return Reader(
        name=NAME,
        description=description,
        sniff=lambda head, path: 0,
        read=lambda path, **options: None,
    )


def test_two_readers_with_one_format_name_are_refused():
    before = dict(READERS)
    assert NAME not in READERS
    first, second = _reader("the first"), _reader("the second")
    try:
        assert register(first) is first
        assert register(first) is first  # the same reader again is no conflict
        with pytest.raises(ConfigError, match=f"a reader named '{NAME}' is already registered"):
            register(second)
        assert READERS[NAME] is first
        assert register(second, replace=True) is second
        assert READERS[NAME] is second
    finally:
        READERS.pop(NAME, None)
    assert dict(READERS) == before  # nothing left registered
