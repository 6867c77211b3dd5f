"""Figures written in a second process: the same bytes as matplotlib's own savefig."""

from __future__ import annotations

import io
import re

import pytest
from matplotlib.figure import Figure

from windval.campaign.render import BackgroundFigures, write_figure


def _figure(label: str = "wind speed (m s$^{-1}$)") -> Figure:
    fig = Figure(figsize=(4, 3), layout="constrained")
    ax = fig.add_subplot()
    ax.plot([0, 1, 2, 3], [1.0, 2.5, 2.0, 3.2], marker="o")
    ax.set_ylabel(label)
    return fig


def _savefig(fig: Figure, fmt: str, dpi: int) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return buf.getvalue()


def _undated(data: bytes) -> bytes:
    """An SVG without the date and the random element ids matplotlib writes into it (each
    rendering salts them anew); a PNG as it is."""
    data = re.sub(rb"<dc:date>[^<]*</dc:date>", b"", data)
    return re.sub(rb"\b[mp][0-9a-f]{10}\b", b"id", data)


@pytest.mark.parametrize("fmt", ["png", "svg"])
def test_a_figure_written_in_the_background_is_what_savefig_writes(tmp_path, fmt) -> None:
    here, there = tmp_path / f"here.{fmt}", tmp_path / f"there.{fmt}"
    write_figure(here, _figure(), fmt, 80)
    renderer = BackgroundFigures()
    try:
        with renderer.active():
            write_figure(there, _figure(), fmt, 80)
        assert there.is_file()  # written when the block ends
    finally:
        renderer.close()
    expected = _savefig(_figure(), fmt, 80)
    assert _undated(here.read_bytes()) == _undated(expected)
    assert _undated(there.read_bytes()) == _undated(here.read_bytes())


def test_a_failing_figure_is_named_and_nothing_is_left_half_written(tmp_path) -> None:
    renderer = BackgroundFigures()
    target = tmp_path / "bad.png"
    try:
        with pytest.raises(RuntimeError, match=r"rendering .*bad\.png"), renderer.active():
            write_figure(target, _figure(r"$\frac{1}$"), "png", 80)  # mathtext fails to draw
    finally:
        renderer.close()
    assert list(tmp_path.iterdir()) == []


def test_no_figure_starts_no_process() -> None:
    renderer = BackgroundFigures()
    with renderer.active():
        pass
    assert renderer._pool is None
    renderer.close()
