"""The station sees V0 and B from the eye where the buffet mechanism put it.

A known buffet command (1 g at 12 Hz, forced into the cockpit's output) drives one station;
a twin station without buffet flies the same states. Independent truths: the eye travel from
scipy's own zero-order-hold discretization of the centring loop (command sent at a frame's
start acts over that frame), put on the arc about the screen point ahead; and the parallax
of the images seen from that eye, -(u x e) / R, on the twin's rays; and the hardware and
commands of both stations are the same (the interface computing aims from the design eye).
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from dualdome.interface.cockpit import COCKPIT
from dualdome.sim.station import DomeStation
from dualdome.units import G0

sys.path.insert(0, str(Path(__file__).parent))
from standins import ConstantRateVehicle  # noqa: E402

DT = 0.02
N = 100


def states():
    a = ConstantRateVehicle("A", (0.3, 0.2, 0.1), lag=0.5)
    b = ConstantRateVehicle("B", (0.0, 0.0, 0.0), position_ned=(900.0, 200.0, -6100.0))
    out = [(a.initialize(), b.initialize())]
    for _ in range(N):
        sa, sb = out[-1]
        out.append((a.step(DT, sb), b.step(DT, sa)))
    return out


def fly(servos, accel=None):
    st = DomeStation("A", frame_dt=DT, servos=servos, gain=10.0)
    if accel is not None:
        frame = iter(range(N + 1))
        plain = st.cockpit.step_words

        def forced(state):
            words = plain(state)
            words.view(COCKPIT.dtype)[0]["buffet"][1] = accel[next(frame)]     # the buffet acceleration command
            return words
        st.cockpit.step_words = forced
    rows = []
    seq = states()
    values = st.initialize(*seq[0])
    rows.append({k: np.array(v, copy=True) for k, v in values.items()})
    for own, other in seq[1:]:
        values = st.step(own, other, DT)
        rows.append({k: np.array(v, copy=True) for k, v in values.items()})
    return st, {k: np.array([r[k] for r in rows]) for k in rows[0]}


ACCEL = G0 * np.sin(2 * np.pi * 12.0 * DT * np.arange(N + 1))


@pytest.mark.parametrize("servos", ["perfect", "model"])
def test_eye_travel_and_parallax_in_the_station(servos):
    st, log = fly(servos, ACCEL)
    _, twin = fly(servos)
    m = st.buffet_eye
    wc, zc, radius = m.centring_frequency, m.centring_damping, m.radius
    a_mat = np.array([[0.0, 1.0], [-wc * wc, -2 * zc * wc]])
    ad, bd, *_ = signal.cont2discrete((a_mat, np.array([[0.0], [1.0]]), np.eye(2), np.zeros((2, 1))), DT, "zoh")
    x = np.zeros(2)
    arc = [0.0]
    for k in range(N):                       # frame k+1 moves under the command of frame k
        x = ad @ x + bd[:, 0] * ACCEL[k]
        arc.append(x[0])
    arc = np.array(arc)
    eye = log["A/cockpit/eye"]
    np.testing.assert_allclose(eye[:, 2], radius * np.sin(arc / radius), rtol=0, atol=1e-12)
    np.testing.assert_allclose(eye[:, 0], radius * (1 - np.cos(arc / radius)), rtol=0, atol=1e-12)
    assert np.abs(eye[:, 1]).max() == 0.0
    # after the start-up drift has settled on the centring loop: about |a| / w^2 = 1.7 mm at 12 Hz
    assert 1.0e-3 < np.abs(eye[N // 2:, 2]).max() < 2.5e-3
    assert np.abs(twin["A/cockpit/eye"]).max() == 0.0
    # The rays seen from the moved eye: the twin's turned by the parallax -(u x e)/R.
    u = twin["A/display/b"]
    for key in ("A/display/v0", "A/display/b"):
        turn = np.cross(twin[key], log[key])                 # small-angle rotation vectors
        parallax = -np.cross(u, eye) / radius
        err = np.linalg.norm(turn - parallax, axis=1)
        assert err.max() < 0.03 * np.linalg.norm(parallax, axis=1).max()
    # The interface computing aims from the design eye (the buffet does not reach the commands):
    # both stations drove the same hardware.
    for key in ("A/ses/commanded_angles", "A/target/commanded_mirror", "A/ses/angles", "A/target/mirror"):
        np.testing.assert_array_equal(log[key], twin[key])
    # Delta: the parallax is common to both images, so it leaves Delta (zero with perfect servos);
    # a separation the servos leave changes as the distance to the screen, by <= |e|/R of itself.
    d, d_twin = log["A/display/delta_rotation"], twin["A/display/delta_rotation"]
    if servos == "perfect":
        assert np.abs(d).max() < 1e-9
    else:
        assert np.linalg.norm(d_twin, axis=1).max() > 1e-3
    change = np.linalg.norm(d - d_twin, axis=1)
    e_over_r = np.linalg.norm(eye, axis=1) / radius
    assert np.all(change <= 1.5 * e_over_r * np.linalg.norm(d_twin, axis=1) + 1e-12)
