"""The serial executor: tasks in order, the memory each freed released after it."""

from __future__ import annotations

from windval.campaign import executor
from windval.campaign.executor import SerialExecutor


def test_serial_map_gives_each_result_in_order_releasing_memory_after_each(monkeypatch):
    released = []
    monkeypatch.setattr(executor, "release_memory", lambda: released.append(len(released)))
    out = list(SerialExecutor().map(lambda a, b, c: (a, b, c), ("x",), [(1, 2), (3, 4)]))
    assert out == [("x", 1, 2), ("x", 3, 4)]
    assert released == [0, 1]


def test_release_memory_runs_where_there_is_no_malloc_trim(monkeypatch):
    monkeypatch.setattr(executor, "_TRIM", None)
    executor.release_memory()  # nothing to call: no error
