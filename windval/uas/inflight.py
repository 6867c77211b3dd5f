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

__all__ = ["NOTE_ATTRS", "EKF_NOT_CORRECTED", "flight_corrections"]

#: The note of each in-flight correction of the ``ekf`` method.
EKF_NOT_CORRECTED = (
    "not applied: the ekf method is the autopilot's own wind, which takes neither the "
    "flight's trim nor its heading offset"
)


def flight_corrections(
    uas: xr.Dataset,
    aircraft: Aircraft,
    method: str = "drbwindpro",
    *,
    trim: bool = True,
    heading: bool = True,
) -> tuple[Aircraft, dict[str, str]]:
    """The aircraft with this flight's own trim and heading offset, and a note per correction.

    Parameters
    ----------
    uas : xarray.Dataset
        The flight's UAS state.
    aircraft : Aircraft
    method : str
        The estimator (:data:`windval.uas.wind.METHODS`): the tilt method keeps its
        calibrated offset (no trim), and ``ekf``, the autopilot's own wind, takes neither
        (each note says so: :data:`EKF_NOT_CORRECTED`).
    trim, heading : bool
        Which corrections to look for.

    Returns
    -------
    (Aircraft, dict)
        The descriptor (a copy where anything was fitted) and ``{"trim": note, "heading":
        note}`` for the corrections asked for (:data:`NOTE_ATTRS` names their attributes).
    """
    if method == "ekf":  # the autopilot's own wind: nothing of ours to correct
        asked = [k for k, on in (("trim", trim), ("heading", heading)) if on]
        return aircraft, dict.fromkeys(asked, EKF_NOT_CORRECTED)
    notes: dict[str, str] = {}
    if trim and method != "tilt":
        aircraft, notes["trim"] = flight_trim(uas, aircraft)
    if heading:
        aircraft, notes["heading"] = flight_heading(uas, aircraft)
    return aircraft, notes
