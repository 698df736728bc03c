"""Simple stand-ins for the vehicles, and a short recorded run, for the simulator tests.

A :class:`ConstantRateVehicle` turns at constant body rates (reached through a first-order
lag) and flies at constant speed along its body x axis: a closed-form motion the tests
can check against, with no flight model. The motion is in an Earth-fixed tangent plane T
(tests/wgs84_oracle.py); its states carry the exact ECEF position and velocity and the
attitude relative to their own local NED, and ``position_ned`` is the position in T. The
body rates reported are the closed-form ones (relative to T: they differ from the rates
relative to the local NED by the transport rate, 5e-5 rad/s, below what these tests resolve).
"""

from __future__ import annotations

import math

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from wgs84_oracle import TangentPlane  # noqa: E402

from dualdome.frames import dcm_from_quat, quat_exp_step, quat_from_dcm, quat_from_euler321
from dualdome.sim.recorder import Recorder
from dualdome.sim.simulator import Simulator
from dualdome.sim.station import DomeStation
from dualdome.vehicle.state import VehicleState


PLANE = TangentPlane(0.65, -1.33)


class ConstantRateVehicle:
    """Body rates ``omega_final`` (rad/s) after a lag ``lag`` (s); speed ``speed`` (m/s)."""

    def __init__(self, name, omega_final=(0.0, 0.0, 0.0), *, lag=0.5, speed=300.0,
                 position_ned=(0.0, 0.0, -6000.0), euler321=(0.0, 0.0, 0.0),
                 phases=(("straight", 0.0),)):
        self.name = name
        self.omega_final = np.asarray(omega_final, float)
        self.lag = lag
        self.speed = speed
        self.p0 = np.asarray(position_ned, float)
        self.q0 = quat_from_euler321(*euler321)
        self.phase_names = tuple(n for n, _ in phases)
        self._phase_starts = [t for _, t in phases]
        self.steps = 0

    def _rates(self, t):
        if self.lag <= 0.0:
            return self.omega_final.copy(), np.zeros(3)
        e = math.exp(-t / self.lag)
        return self.omega_final * (1.0 - e), self.omega_final * e / self.lag

    def _state(self):
        w, wd = self._rates(self.t)
        c = dcm_from_quat(self.q)
        self.v_t = c.T @ np.array([self.speed, 0.0, 0.0])          # velocity in T
        p = PLANE.place(self.p, self.v_t, omega=w, dcm_body_from_t=c)
        v_ned = p["velocity_ned"]
        return VehicleState(t=self.t, position_ned=self.p.copy(), latitude=p["latitude"],
                            longitude=p["longitude"], altitude=p["altitude"],
                            velocity_ned=v_ned, velocity_body=np.array([self.speed, 0.0, 0.0]),
                            quat_body_from_ned=quat_from_dcm(p["dcm_body_from_ned"]), omega_body=w,
                            omega_dot_body=wd, load_factor_normal=1.0, load_factor_lateral=0.0, mach=0.9,
                            true_airspeed=self.speed, angle_of_attack=0.02, sideslip=0.0,
                            rate_of_climb=-v_ned[2], name=self.name, position_ecef=p["position_ecef"],
                            velocity_ecef=p["velocity_ecef"])

    def initialize(self):
        self.t = 0.0
        self.q = self.q0.copy()
        self.p = self.p0.copy()
        self.state = self._state()
        return self.state

    def step(self, dt, other):
        w_mid, _ = self._rates(self.t + 0.5 * dt)
        v_t = self.v_t
        self.q = quat_exp_step(self.q, w_mid, dt)
        self.p = self.p + v_t * dt
        self.t += dt
        self.steps += 1
        self.state = self._state()
        return self.state

    @property
    def phase(self):
        name = ""
        for n, t0 in zip(self.phase_names, self._phase_starts):
            if self.t >= t0:
                name = n
        return name


SCENARIO_TEXT = 'title = "stand-in run"\n[vehicles.A]\nkind = "stand-in"\n'


def standin_simulator(servos="model", duration=6.0, frame_rate=50.0, order=("A", "B")):
    """Two constant-rate vehicles (A rolls and pulls, B pulls gently 3000 ft behind)."""
    vehicles = {
        "A": ConstantRateVehicle("A", (1.5, 0.6, 0.2), lag=0.5,
                                 phases=(("entry", 0.0), ("roll", 2.0), ("exit", 4.5))),
        "B": ConstantRateVehicle("B", (0.0, 0.15, 0.0), lag=1.0, position_ned=(-900.0, 50.0, -6000.0)),
    }
    stations = [DomeStation("A", frame_dt=1.0 / frame_rate, servos=servos, gain=1.0, substeps=8),
                DomeStation("B", frame_dt=1.0 / frame_rate, servos=servos, gain=1.0, substeps=8)]
    return Simulator([vehicles[n] for n in order], stations, frame_rate_hz=frame_rate,
                     duration_s=duration)


def record(sim, path, flush_interval_s=1.0):
    with Recorder(path, sim.channels(), frame_dt=sim.dt, flush_interval_s=flush_interval_s,
                  attrs={"scenario_toml": SCENARIO_TEXT, "title": "stand-in run"}) as rec:
        stats = sim.run(rec)
    return stats
