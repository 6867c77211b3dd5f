"""UTC offsets as users give them: hours, ISO 8601 offsets, zone tokens; invalid ones refused."""

from __future__ import annotations

import os

import pytest
from hypothesis import given
from hypothesis import strategies as st

from windval.errors import ConfigError, FormatError
from windval.io.common import check_regular_file, parse_utc_offset, read_bytes

#: Offsets in use: sign, hours, minutes (quarter hours, as the zones are), within -12..+14 h.
OFFSETS = st.tuples(
    st.sampled_from([1, -1]), st.integers(0, 14), st.sampled_from([0, 15, 30, 45])
).filter(lambda o: -12 <= o[0] * (o[1] + o[2] / 60) <= 14)

PATTERNS = ["{s}{hh:02d}:{mm:02d}", "{s}{hh:02d}{mm:02d}", "UTC{s}{hh:02d}:{mm:02d}"]


@given(OFFSETS, st.sampled_from(PATTERNS))
def test_iso_offsets_round_trip(offset, pattern):
    sign, hh, mm = offset
    text = pattern.format(s="-" if sign < 0 else "+", hh=hh, mm=mm)
    assert parse_utc_offset(text) == pytest.approx(sign * (hh + mm / 60))


@given(st.floats(-12, 14, allow_nan=False))
def test_hours_as_numbers_and_text(hours):
    assert parse_utc_offset(hours) == hours
    assert parse_utc_offset(f"{hours:.3f}") == pytest.approx(hours, abs=5e-4)


@pytest.mark.parametrize(
    ("text", "hours"),
    [
        ("+05:30", 5.5),
        ("-04:00", -4.0),
        ("-4", -4.0),
        ("UTC-04", -4.0),
        ("GMT+1", 1.0),
        ("Z", 0.0),
        ("utc", 0.0),
        ("+0545", 5.75),
        ("-09:30", -9.5),
    ],
)
def test_examples(text, hours):
    assert parse_utc_offset(text) == hours


@pytest.mark.parametrize("bad", ["abc", "100", 100, "+05:75", "1:2", "0530", "-13", "", True, None])
def test_invalid_offsets_are_refused(bad):
    with pytest.raises(ConfigError, match="utc_offset"):
        parse_utc_offset(bad)


@pytest.mark.skipif(not os.path.exists("/dev/null"), reason="no /dev/null on this platform")
def test_a_device_is_refused_not_read_as_empty():
    for call in (read_bytes, check_regular_file):
        with pytest.raises(FormatError, match="is a device, not a regular data file"):
            call("/dev/null")


def test_a_directory_and_a_missing_file_are_refused(tmp_path):
    for call in (read_bytes, check_regular_file):
        with pytest.raises(FormatError, match="is a directory"):
            call(tmp_path)
        with pytest.raises(FormatError, match="file not found"):
            call(tmp_path / "absent.sdr")
