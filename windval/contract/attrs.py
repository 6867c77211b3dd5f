"""Global attributes every windval dataset carries, and its history.

Every time stamp windval writes into an output (``history``, the campaign report's
``generated_utc``, an identified descriptor's date) comes from :func:`now_utc`, which
honours ``SOURCE_DATE_EPOCH`` (https://reproducible-builds.org/specs/source-date-epoch/):
with it set, the same inputs, options and seed give the same bytes.
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Sequence

import xarray as xr

from windval._version import __version__
from windval.contract.catalogue import CONVENTIONS, REFERENCES
from windval.errors import ConfigError

#: The environment variable that fixes the time stamps written into outputs.
SOURCE_DATE_EPOCH = "SOURCE_DATE_EPOCH"


def now_utc() -> _dt.datetime:
    """The time to stamp outputs with: ``SOURCE_DATE_EPOCH`` when set, else the clock.

    Returns
    -------
    datetime.datetime
        UTC, whole seconds.

    Raises
    ------
    ConfigError
        When ``SOURCE_DATE_EPOCH`` is set but not a whole number of seconds since
        1970-01-01 00:00 UTC (the convention says to fail rather than guess).

    Examples
    --------
    >>> import os
    >>> os.environ["SOURCE_DATE_EPOCH"] = "1528212000"
    >>> now_utc().isoformat()
    '2018-06-05T15:20:00+00:00'
    >>> del os.environ["SOURCE_DATE_EPOCH"]
    """
    value = os.environ.get(SOURCE_DATE_EPOCH)
    if value is None or value == "":
        return _dt.datetime.now(_dt.UTC).replace(microsecond=0)
    try:
        seconds = int(value.strip())
        if seconds < 0:
            raise ValueError(value)
        return _dt.datetime.fromtimestamp(seconds, _dt.UTC)
    except (ValueError, OverflowError, OSError):
        raise ConfigError(
            f"{SOURCE_DATE_EPOCH}={value!r} is not a whole number of seconds since "
            "1970-01-01 00:00 UTC; set it to e.g. $(git log -1 --format=%ct), or unset it"
        ) from None


def utc_stamp() -> str:
    """:func:`now_utc` as ``YYYY-MM-DDTHH:MM:SSZ`` (the form of ``history`` lines)."""
    return now_utc().strftime("%Y-%m-%dT%H:%M:%SZ")


def global_attrs(
    *,
    title: str,
    source: str,
    raw_files: Sequence[str],
    history: str,
    featureType: str | None = None,  # noqa: N803 (CF attribute name)
    institution: str = "unknown",
    **extra: object,
) -> dict[str, object]:
    """Build the global attributes every windval dataset carries.

    Parameters
    ----------
    title, source, institution : str
        CF/ACDD descriptive attributes (``source`` names instrument/firmware).
    raw_files : sequence of str
        Names of the raw files the data were read from.
    history : str
        What windval did (one line; a UTC time stamp and version are prepended).
    featureType : str, optional
        CF discrete sampling geometry (``timeSeries`` or ``timeSeriesProfile``).
    **extra
        Further attributes.

    Returns
    -------
    dict
    """
    attrs: dict[str, object] = {
        "Conventions": CONVENTIONS,
        "title": title,
        "institution": institution,
        "source": source,
        "history": _history_line(history),
        "references": REFERENCES,
        "raw_files": "; ".join(raw_files),
    }
    if featureType:
        attrs["featureType"] = featureType
    attrs.update(extra)
    return attrs


def _history_line(text: str) -> str:
    return f"{utc_stamp()} windval {__version__}: {text}"


def append_history(ds: xr.Dataset, text: str) -> xr.Dataset:
    """Append one time-stamped line to the ``history`` attribute (in place).

    Parameters
    ----------
    ds : xarray.Dataset
    text : str
        What was done.

    Returns
    -------
    xarray.Dataset
        ``ds``.
    """
    old = str(ds.attrs.get("history", ""))
    line = _history_line(text)
    ds.attrs["history"] = f"{old}\n{line}" if old else line
    return ds
