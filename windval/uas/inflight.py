"""A flight's own corrections: its attitude trim and its compass error, from its manoeuvres.

The one path of the campaign runner (``estimation.trim`` / ``estimation.heading``) and of
``windval estimate --in-flight`` (``estimate_winds(..., corrections=flight_corrections)``):
the trim from a trim sweep (:mod:`windval.uas.trim`), then the heading offset from a heading
check (:mod:`windval.uas.heading`); each is kept from the descriptor, with a note saying so,
where the flight did not fly its manoeuvre.
"""

from __future__ import annotations

import xarray as xr

from windval.config.aircraft import Aircraft
from windval.uas.heading import flight_heading
from windval.uas.trim import flight_trim
from windval.uas.wind import NOTE_ATTRS

__all__ = ["NOTE_ATTRS", "flight_corrections"]


def flight_corrections(
    uas: xr.Dataset, aircraft: Aircraft, *, trim: bool = True, heading: bool = True
) -> tuple[Aircraft, dict[str, str]]:
    """The aircraft with this flight's own trim and heading offset, and a note per correction.

    Parameters
    ----------
    uas : xarray.Dataset
        The flight's UAS state.
    aircraft : Aircraft
    trim, heading : bool
        Which corrections to look for.

    Returns
    -------
    (Aircraft, dict)
        The descriptor (a copy where anything was fitted) and ``{"trim": note, "heading":
        note}`` for the corrections asked for (:data:`NOTE_ATTRS` names their attributes).
    """
    notes: dict[str, str] = {}
    if trim:
        aircraft, notes["trim"] = flight_trim(uas, aircraft)
    if heading:
        aircraft, notes["heading"] = flight_heading(uas, aircraft)
    return aircraft, notes
