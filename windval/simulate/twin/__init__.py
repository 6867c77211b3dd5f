"""The digital twin of the Kentland 2018 campaign: a physical world that writes raw files.

A nonlinear quadrotor (:mod:`.airframe`, :mod:`.dynamics`: RotorPy's aerodynamic model,
compiled) flown by an ArduCopter-like cascaded controller and a pilot (:mod:`.controller`,
:mod:`.flight`, :mod:`.missions`) through a simulated surface layer (:mod:`.atmosphere`),
logged by its autopilot's sensors (:mod:`.sensors`) as ArduCopter DataFlash files, beside a
sonic anemometer and two SoDARs that hear the drone (:mod:`.instruments`) and write their
own formats; every run also writes the truth (:mod:`.truth`).  :func:`run_twin` runs a
:class:`Scenario`; :mod:`windval.campaign.twin` builds one from a campaign file.
See ``docs/twin.md``.

Public names are imported on first use (PEP 562), so importing one module of the twin (the
flight loop, the atmosphere) does not import the whole of it.
"""

from __future__ import annotations

from windval._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "SOLO": "windval.simulate.twin.airframe",
    "Airframe": "windval.simulate.twin.airframe",
    "Atmosphere": "windval.simulate.twin.atmosphere",
    "DEFAULT_GAINS": "windval.simulate.twin.controller",
    "Gains": "windval.simulate.twin.controller",
    "RigidBody": "windval.simulate.twin.dynamics",
    "FlightRecord": "windval.simulate.twin.flight",
    "Leg": "windval.simulate.twin.flight",
    "fly": "windval.simulate.twin.flight",
    "TwinResult": "windval.simulate.twin.run",
    "run_twin": "windval.simulate.twin.run",
    "FlightTask": "windval.simulate.twin.scenario",
    "InstrumentTask": "windval.simulate.twin.scenario",
    "Scenario": "windval.simulate.twin.scenario",
    "SiteFrame": "windval.simulate.twin.scenario",
    "AtmosphereSpec": "windval.simulate.twin.spec",
    "ScheduleEntry": "windval.simulate.twin.spec",
    "TwinSpec": "windval.simulate.twin.spec",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
