"""Events of a run: things that happen once, at one instant, to one vehicle or station.

An :class:`Event` has a time (s), a source (the vehicle's or station's name), a kind and a
one-line message for people. The simulator detects them after the vehicles step (see
:mod:`dualdome.sim.simulator`), the recorder stores them in the log's ``/events`` table at
every flush (:mod:`dualdome.sim.recorder`), the report lists them and ``dualdome run`` prints
them in its summary.

Kinds:

* ``ground_impact``: the vehicle touched the ground (``VehicleState.on_ground``): a JSBSim
  aircraft when a contact point of its file (gear, wing tip, radome) touches JSBSim's terrain
  or its CG is at or below it; a prescribed vehicle when its height above the WGS-84 ellipsoid
  is <= 0. Once per vehicle.
* ``fuel_starvation``: a JSBSim aircraft's fuel is gone (``propulsion/total-fuel-lbs`` 0): its
  engines flame out. Once per vehicle.

The log's table is a fixed-width HDF5 compound dataset (``EVENT_DTYPE``), created with the
log (SWMR needs every dataset before it starts) and grown at each flush, so a run killed by
SIGKILL keeps the events up to its last flush.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GROUND_IMPACT = "ground_impact"
FUEL_STARVATION = "fuel_starvation"
KINDS = (GROUND_IMPACT, FUEL_STARVATION)

EVENTS_DATASET = "events"
SOURCE_LEN, KIND_LEN, MESSAGE_LEN = 32, 32, 240     # bytes (UTF-8); a longer message is cut
EVENT_DTYPE = np.dtype([("t", "f8"), ("source", f"S{SOURCE_LEN}"), ("kind", f"S{KIND_LEN}"),
                        ("message", f"S{MESSAGE_LEN}")])


@dataclass(frozen=True)
class Event:
    """One event of a run.

    Attributes
    ----------
    t : float
        Simulation time of the event, s.
    source : str
        Name of the vehicle (or station) it happened to.
    kind : str
        One of :data:`KINDS`.
    message : str
        One line for people (no newline).
    """

    t: float
    source: str
    kind: str
    message: str

    def line(self) -> str:
        """The event as one line: ``t = 12.23 s  A: ground impact ...``."""
        return f"t = {self.t:.2f} s  {self.source}: {self.message}"


def _cut(text: str, n: int) -> bytes:
    data = text.replace("\n", " ").encode("utf-8")[:n]
    return data.decode("utf-8", "ignore").encode("utf-8")     # never half a character


def to_records(events) -> np.ndarray:
    """The :class:`Event` list ``events`` as rows of :data:`EVENT_DTYPE`."""
    rows = np.zeros(len(events), dtype=EVENT_DTYPE)
    for i, e in enumerate(events):
        rows[i] = (e.t, _cut(e.source, SOURCE_LEN), _cut(e.kind, KIND_LEN), _cut(e.message, MESSAGE_LEN))
    return rows


def events_from_log(log) -> list[Event]:
    """The events stored in the open run ``log`` (``[]`` for a log written before events existed)."""
    ds = log.get(EVENTS_DATASET)
    if ds is None:
        return []
    rows = ds[:]
    return [Event(float(r["t"]), r["source"].decode("utf-8", "replace"), r["kind"].decode("utf-8", "replace"),
                  r["message"].decode("utf-8", "replace")) for r in rows]
