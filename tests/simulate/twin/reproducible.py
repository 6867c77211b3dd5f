"""A short twin flight and the wind along its track, three ways (for the reproducibility tests).

Run as ``python -m tests.simulate.twin.reproducible OUT.npz`` in a fresh process, or call
:func:`short_flight` in the test's own: the flight's 50 Hz record (the wind it flew in is
computed by the copy of ``wind_point`` compiled into the flight loop), the field's wind at the
same points through :meth:`Atmosphere.wind` (the copy in ``_wind_points``) and through
``wind_point`` called directly (its own compiled code).  It imports only the twin's flight
and atmosphere, so a fresh process costs little more than loading the compiled code.
"""

from __future__ import annotations

import sys

import numpy as np

from windval.simulate.twin.airframe import SOLO
from windval.simulate.twin.atmosphere import Atmosphere, wind_point
from windval.simulate.twin.controller import DEFAULT_GAINS
from windval.simulate.twin.flight import Leg, fly
from windval.simulate.twin.spec import AtmosphereSpec, ScheduleEntry

START = 18 * 3600.0
SECONDS = 30.0  # arming, take-off at 5 s, climbing and holding in turbulent air


def short_flight() -> dict[str, np.ndarray]:
    """The record and the wind along its track: ``record``, ``field``, ``point`` ``(n, 3)``."""
    spec = AtmosphereSpec(
        schedule=[
            ScheduleEntry(
                time="18:00", speed_10m=4.0, direction_10m=290, obukhov_length=-50, variability=1
            )
        ]
    )
    atm = Atmosphere(spec, START - 60.0, START + 120.0, seed=0)
    legs = [Leg(0.0, 0.0, 5.0), Leg(10.0, 2.0, 60.0), Leg(0.0, 1.5, 0.0)]
    record = fly(
        legs,
        airframe=SOLO,
        gains=DEFAULT_GAINS,
        atmosphere=atm,
        start=START,
        duration=SECONDS,
        origin=(40.0, -25.0),
        seed=5,
    )
    east = record.origin[0] + record["pe"]
    north = record.origin[1] + record["pn"]
    up = np.maximum(-record["pd"], 0.0)
    t = START + record["t"]
    field = np.stack(atm.wind(east, north, up, t), axis=1)
    point = np.empty_like(field)
    for i in range(t.size):
        wind_point(east[i], north[i], up[i], t[i], atm.packed, point[i])
    return {"record": record.data, "field": field, "point": point}


if __name__ == "__main__":
    np.savez(sys.argv[1], **short_flight())
