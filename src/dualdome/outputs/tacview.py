"""Tacview replay: every aircraft of a run log as an ACMI 2.2 text file.

ACMI 2.2 (https://www.tacview.net/documentation/acmi/en/): a header, global properties
on object ``0``, then ``#<time>`` frames with one line per object, ``T=`` giving
longitude | latitude | altitude | roll | pitch | yaw (degrees, metres; longitude and
latitude relative to ``ReferenceLongitude``/``ReferenceLatitude``).

One object per vehicle (ids 101, 102, ... in the log's order). The aircraft of a station
carries its line of sight to the station's target: ``LockedTarget`` (Tacview draws the line
between them) and a ``Label`` with the line of sight in its own body axes (azimuth,
elevation, deg) and the range (ft, the paper's unit); in a two-vehicle log each aircraft
locks the other, station or not. A maneuver phase
change is an ``Event=Message``. Frames are written at ``rate_hz`` (not every frame of
the log) to keep the file small.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from ..frames import euler321_from_quat
from ..units import FOOT
from .report import station_targets_in
from ..sim.channels import LOS_BODY, RANGE, station_path
from ..sim.recorder import n_frames, open_log, read_blocks
from ..sim.runfolder import write_replacing

FIRST_OBJECT_ID = 101                     # the first vehicle's ACMI object id; the next ones count up
COLORS = ("Blue", "Red", "Green", "Orange", "Violet", "Yellow", "Cyan", "Grey")
TACVIEW_NAMES = {"f16": "F-16C"}          # names Tacview has 3-D models for
REFERENCE_TIME = "2026-01-01T12:00:00Z"   # a fixed date: the simulation has no calendar


def _escape(text: str) -> str:
    """``text`` as an ACMI 2.x text property value that cannot break out of its property.

    ACMI separates properties with commas (a literal one is written ``\\,``) and records with
    line ends; a value continues on the next line only when its line ends with a backslash.
    So a line end inside the value is written as backslash + line end, a backslash at the end
    of a line of the value is dropped (it would join the next record), and other control
    characters become spaces. A title cannot forge an object or a time frame.
    """
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    text = "".join(c if c == "\n" or c.isprintable() else " " for c in text)
    lines = [line.rstrip("\\ ").replace(",", "\\,") for line in text.split("\n")]
    return "\\\n".join(lines)


def _vehicle_names(log) -> list[str]:
    names = []
    for key in log:
        if key not in ("time", "status", "events") and "vehicle" in log[key]:
            names.append(key)
    return names


def _locked_targets(log, names: list[str]) -> dict[str, str]:
    """Vehicle -> the vehicle it locks: its station's target; in a two-vehicle log, the other one."""
    locked = station_targets_in(log)
    if len(names) == 2:
        for j, v in enumerate(names):
            locked.setdefault(v, names[1 - j])
    return locked


def _aircraft_names(log, names) -> dict[str, str]:
    try:
        scenario = tomllib.loads(str(log.attrs.get("scenario_toml", "")))
    except tomllib.TOMLDecodeError:
        scenario = {}
    out = {}
    for n in names:
        vehicle = scenario.get("vehicles", {}).get(n, {})
        kind = vehicle.get("kind", "")
        name = vehicle.get("aircraft", "f16") if kind != "prescribed" else "prescribed motion"
        out[n] = TACVIEW_NAMES.get(name, name)
    return out


def write_acmi(log_path, acmi_path, *, rate_hz: float = 10.0,
               reference_lat_lon_deg: tuple | None = None) -> Path:
    """Write the Tacview replay of the run log ``log_path`` to ``acmi_path``.

    Parameters
    ----------
    log_path : path of a run log.
    acmi_path : path of the ``.txt.acmi`` to write (replaced if it exists).
    rate_hz : frames per second in the replay (at most the log's frame rate).
    reference_lat_lon_deg : reference point, deg; default: the first position of the first aircraft.
    """
    acmi_path = Path(acmi_path)
    with open_log(log_path) as log:
        names = _vehicle_names(log)
        n = n_frames(log)
        time = log["time"]
        dt = float(log.attrs.get("frame_dt_s", time[1] - time[0] if n > 1 else 1.0))
        stride = max(1, int(round(1.0 / (rate_hz * dt))))
        # Only the frames the replay shows are read: every stride-th, and the last one.
        t = _rows(time, n, stride)
        data = {v: _read_vehicle(log, v, n, stride) for v in names}
        aircraft = _aircraft_names(log, names)
        locked = _locked_targets(log, names)
        title = str(log.attrs.get("title", "dualdome run"))
        version = str(log.attrs.get("package_version", ""))
    if reference_lat_lon_deg is None:
        first = data[names[0]]
        reference_lat_lon_deg = (round(first["lat"][0], 1), round(first["lon"][0], 1))
    lat0, lon0 = reference_lat_lon_deg
    ids = {v: str(FIRST_OBJECT_ID + j) for j, v in enumerate(names)}
    header = ["FileType=text/acmi/tacview", "FileVersion=2.2",
              f"0,ReferenceTime={REFERENCE_TIME}", f"0,RecordingTime={REFERENCE_TIME}",
              f"0,Title={_escape(title)}", f"0,DataRecorder=dualdome {version}",
              "0,Author=dualdome", f"0,ReferenceLongitude={lon0:.6f}",
              f"0,ReferenceLatitude={lat0:.6f}"]
    last_phase = {v: None for v in names}

    def write(out) -> None:
        out.write("\n".join(header) + "\n")
        for k in range(len(t)):
            lines = [f"#{t[k]:.3f}"]
            for j, v in enumerate(names):
                d = data[v]
                props = [f"T={d['lon'][k] - lon0:.7f}|{d['lat'][k] - lat0:.7f}|{d['alt'][k]:.2f}|"
                         f"{d['roll'][k]:.3f}|{d['pitch'][k]:.3f}|{d['yaw'][k]:.3f}",
                         f"Label={_escape(_los_label(d, k))}"]
                if v in locked:
                    props.append(f"LockedTarget={ids[locked[v]]}")
                if k == 0:
                    props += ["Type=Air+FixedWing", f"Name={_escape(aircraft[v])}",
                              f"Pilot={v}", f"CallSign={'Sphere ' if d['los'] is not None else ''}{v}",
                              f"Color={COLORS[j % len(COLORS)]}"]
                lines.append(f"{ids[v]}," + ",".join(props))
                phase = d["phase"][k]
                if phase != last_phase[v] and phase:
                    lines.append(f"0,Event=Message|{ids[v]}|{_escape(f'{v}: {phase}')}")
                last_phase[v] = phase
            out.write("\n".join(lines) + "\n")

    return write_replacing(acmi_path, write, encoding="utf-8-sig", what="replay")


def _rows(ds, n: int, stride: int) -> np.ndarray:
    """Rows 0, stride, 2 stride, ... of ``ds`` (first ``n``), and row ``n - 1`` if not among them."""
    if n == 0:
        return np.asarray(ds[0:0])
    # Whole blocks read and thinned here: an HDF5 selection of every stride-th row costs memory
    # in proportion to the rows it selects.
    picked = [block[::stride] for _, block in read_blocks(ds, n, stride * max(1, 16384 // stride))]
    if (n - 1) % stride:
        picked.append(np.asarray(ds[n - 1:n]))
    return np.concatenate(picked)


def _read_vehicle(log, name: str, n: int, stride: int) -> dict:
    g = log[f"{name}/vehicle"]
    quat = _rows(g["quat_body_from_ned"], n, stride)
    euler = np.array([euler321_from_quat(q) for q in quat]) if len(quat) else np.zeros((0, 3))
    d = {"lat": np.degrees(_rows(g["latitude"], n, stride)), "lon": np.degrees(_rows(g["longitude"], n, stride)),
         "alt": _rows(g["altitude"], n, stride), "roll": np.degrees(euler[:, 0]), "pitch": np.degrees(euler[:, 1]),
         "yaw": np.degrees(euler[:, 2]) % 360.0,
         "phase": [p.decode("ascii", "replace") for p in _rows(g["phase"], n, stride)]}
    los_path, range_path = station_path(name, LOS_BODY), station_path(name, RANGE)
    d["los"] = _rows(log[los_path], n, stride) if los_path in log else None
    d["range"] = _rows(log[range_path], n, stride) if range_path in log else None
    return d


def _los_label(d: dict, k: int) -> str:
    if d["los"] is None:
        return "no station"
    x, y, z = d["los"][k]
    az = math.degrees(math.atan2(y, x))
    el = math.degrees(math.atan2(-z, math.hypot(x, y)))
    return f"LOS az {az:+.1f} deg el {el:+.1f} deg range {d['range'][k] / FOOT:.0f} ft"
