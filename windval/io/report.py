"""What a reader kept, flagged and dropped, and why.

Every reader fills a :class:`ReadReport` while it parses, and stores it in the
dataset's global attributes (``windval_records_read`` ...). ``windval info``
prints it; nothing valid is ever dropped without a reason being counted here.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import xarray as xr

__all__ = ["ReadReport"]


@dataclass
class ReadReport:
    """Counts of records read, flagged and dropped by a reader.

    Attributes
    ----------
    path : str
        The file read.
    format : str
        Registered format name of the reader.
    records_read : int
        Records kept in the dataset.
    records_flagged : int
        Kept records with at least one QC test failed.
    dropped : collections.Counter
        Reason -> number of records (or lines) dropped.
    first_line : dict
        Reason -> first line (or byte offset) where it happened.
    notes : list of str
        Other remarks (e.g. content deliberately not read).
    """

    path: str
    format: str
    records_read: int = 0
    records_flagged: int = 0
    dropped: Counter[str] = field(default_factory=Counter)
    first_line: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def drop(self, reason: str, line: int | None = None, count: int = 1) -> None:
        """Count ``count`` records dropped for ``reason`` (first seen at ``line``)."""
        self.dropped[reason] += count
        if line is not None and reason not in self.first_line:
            self.first_line[reason] = line

    @property
    def records_dropped(self) -> int:
        """Total number of dropped records."""
        return sum(self.dropped.values())

    def reasons_text(self) -> str:
        """Drop reasons as ``reason (first at line N): count; ...``."""
        parts = []
        for reason, count in self.dropped.most_common():
            where = (
                f" (first at line {self.first_line[reason]})" if reason in self.first_line else ""
            )
            parts.append(f"{reason}{where}: {count}")
        return "; ".join(parts)

    def to_attrs(self) -> dict[str, object]:
        """Global attributes describing this report."""
        attrs: dict[str, object] = {
            "windval_format": self.format,
            "windval_records_read": int(self.records_read),
            "windval_records_flagged": int(self.records_flagged),
            "windval_records_dropped": int(self.records_dropped),
            "windval_drop_reasons": self.reasons_text() or "none",
        }
        if self.notes:
            attrs["windval_notes"] = " | ".join(self.notes)
        return attrs

    def apply(self, ds: xr.Dataset) -> xr.Dataset:
        """Store the report in ``ds.attrs`` (in place) and return ``ds``."""
        ds.attrs.update(self.to_attrs())
        return ds
