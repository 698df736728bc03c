"""Paper Table 2 case (p, q, r) = (6, 3, 0) rad/s with drive law Eq. (4), through the hardware model.

Kinematic commands (angles and rates of the four gimbals) come from the lead's tracker
(dualdome.gimbal.tracker.track_body_rates: constant body rates reached through a
first-order lag, as in the paper's Sec. 8.4, "modified by a first-order lag to control the
onset acceleration"; its 1 s time constant is dualdome's assumption, the paper gives none);
they drive the coupled servo + dynamics model
(dualdome.hardware.ses_gimbals). Printed per gimbal: maximum drive torque, rate,
acceleration, tracking error (command - actual), the deviation from the matched
reference servo (the 25 rad/s, 0.7 ideal servo fed the same commands: what the paper's
synchronization study sees), and the frames spent on the stall and slew limits; then
the yaw (psi) gimbal's commanded rate and acceleration peaks after the fourth-gimbal
onset against the same maneuver with the fourth gimbal frozen.

Independent truths asserted: the torque limits; each servo alone on its design inertia
(no coupling) follows the ideal reference to < 0.3 deg on the same commands, so what the
coupled chain adds where no limit is touched (a few degrees here, bounded at 6 deg) is
the torque coupling between gimbals and the inertia change -- the paper's Fig. 12 finding.
"""

import math

import numpy as np
import pytest

from dualdome.gimbal.drive_laws import Eq4, Frozen
from dualdome.gimbal.dynamics import FourGimbalDynamics
from dualdome.gimbal.tracker import track_body_rates
from dualdome.hardware.servo import P_STALL, SERVO_ROW, IdealSecondOrderServo, servo_row, single_axis_run_nb
from dualdome.hardware import ses_gimbals as ses

RATES = (6.0, 3.0, 0.0)          # Table 2, row 2, rad/s
GAIN = 10.0                      # Eq. (4) K, rad/s
FRAME = 0.002                    # s, tracker step = hardware frame
DURATION = 6.0                   # s
CASES = [(30.0, 0.0), (60.0, 45.0), (45.0, 0.0)]   # (initial aircraft pitch, initial alpha), deg
NAMES = ("alpha", "phi", "theta", "psi")


def run_case(hw, pitch0_deg, alpha0_deg, law):
    tr = track_body_rates(RATES, DURATION, law, dt=FRAME, alpha0=math.radians(alpha0_deg),
                          attitude0=(0.0, math.radians(pitch0_deg), 0.0))
    out = hw.run(tr.angles, tr.rates, frame_dt=FRAME)
    ideal = IdealSecondOrderServo(FRAME)
    ref, _, _ = ideal.run(tr.angles, tr.rates, x0=np.column_stack([tr.angles[0], np.zeros(4)]))
    ref = np.vstack([ref, ref[-1]])      # the ideal servo reports at the frames' starts
    return tr, out, out.angles[:-1] - ref[:-1]


@pytest.fixture(scope="module")
def hw():
    return ses.SesGimbals(dt=0.001)


@pytest.mark.parametrize("pitch0, alpha0", CASES)
def test_table2_roll6_pitch3_with_eq4(hw, pitch0, alpha0):
    tr, out, sync = run_case(hw, pitch0, alpha0, Eq4(GAIN))
    m = out.maxima()
    p = hw.params_array
    stall = np.array([p[ses.I_SERVOS + SERVO_ROW * i + P_STALL] for i in range(4)])
    assert np.all(m["torque"] <= stall * (1 + 1e-12))
    sync_max = np.max(np.abs(sync), axis=0)
    # fourth-gimbal onsets: |alpha_dot| command rising through 0.05 rad/s (theta crossing the cone)
    active = np.abs(tr.rates[:, 0]) > 0.05
    onsets = np.nonzero(active[1:] & ~active[:-1])[0] + 1
    window = np.zeros(tr.t.size, bool)
    for k in onsets:
        window |= (tr.t >= tr.t[k] - 0.1) & (tr.t <= tr.t[k] + 0.3)
    t_on = ", ".join(f"{tr.t[k]:.2f}" for k in onsets) or "none"
    frozen, _, _ = run_case(hw, pitch0, alpha0, Frozen())
    onset_psi = [np.max(np.abs(arr[sel, 3])) if sel.any() else 0.0
                 for sel in (window, ~window) for arr in (tr.rates, tr.accels)]
    hw_psi = [np.max(np.abs(arr[sel, 3])) if sel.any() else 0.0
              for sel in (window, ~window) for arr in (out.rates[:-1], out.accels[:-1])]
    # inverse dynamics: the torques that would follow the commands exactly (the design figure)
    needed = FourGimbalDynamics(hw.params.inertias, hw.params.beta).inverse_history(tr.angles, tr.rates, tr.accels)
    needed_max = np.max(np.abs(needed), axis=0)
    lines = [f"\nTable 2 (p, q, r) = {RATES} rad/s, Eq. (4) K = {GAIN:g} rad/s, initial pitch {pitch0:g} deg, "
             f"alpha0 {alpha0:g} deg; fourth-gimbal onsets at t = {t_on} s",
             f"{'gimbal':>7} {'torque N m':>11} {'rate rad/s':>11} {'acc rad/s2':>11} {'track err deg':>14} "
             f"{'vs ref deg':>11} {'stall fr':>9} {'slew fr':>8} {'inverse-dyn N m':>16} {'stall N m':>10}"]
    for i, g in enumerate(NAMES):
        lines.append(f"{g:>7} {m['torque'][i]:11.1f} {m['rate'][i]:11.2f} {m['accel'][i]:11.1f} "
                     f"{math.degrees(m['error'][i]):14.2f} {math.degrees(sync_max[i]):11.3f} "
                     f"{m['stall_frames'][i]:9d} {m['slew_frames'][i]:8d} {needed_max[i]:16.1f} {stall[i]:10.1f}")
    fz = frozen.maxima()
    lines.append(f"  psi commanded: rate/accel {onset_psi[0]:.2f} rad/s, {onset_psi[1]:.1f} rad/s^2 within "
                 f"-0.1..+0.3 s of an onset; {onset_psi[2]:.2f}, {onset_psi[3]:.1f} elsewhere; "
                 f"alpha frozen: {fz['psi_rate']:.2f}, {fz['psi_accel']:.1f}")
    lines.append(f"  psi hardware:  rate/accel {hw_psi[0]:.2f} rad/s, {hw_psi[1]:.1f} rad/s^2 near onsets; "
                 f"{hw_psi[2]:.2f}, {hw_psi[3]:.1f} elsewhere")
    print("\n".join(lines))
    if m["stall_frames"].sum() == 0 and m["slew_frames"].sum() == 0:
        # no limit touched: the deviation from the matched reference is the coupling (bounded) ...
        assert np.max(sync_max) < math.radians(6.0)
        # ... because each servo alone, on its design inertia, is the reference
        for i in range(4):
            drive, gains = hw.params.drives[i], hw.params.gains[i]
            pos = np.repeat(tr.angles[:, i], 2) + np.tile([0.0, 0.001], tr.t.size) * np.repeat(tr.rates[:, i], 2)
            alone = single_axis_run_nb(np.array([tr.angles[0, i], 0.0, 0.0]), pos, np.repeat(tr.rates[:, i], 2),
                                       gains.design_inertia, servo_row(drive, gains), 0.001)
            assert np.max(np.abs(alone[:-1:2, 0][:-1] - (out.angles[:-1, i] - sync[:, i])[:-1])) < math.radians(0.3)
    # The paper's finding (Sec. 8.4): the psi gimbal's peak rates and accelerations come with the
    # onset of fourth-gimbal motion. Asserted where the run has an onset: the commanded psi peaks
    # inside the onset windows are at least those outside them.
    if onsets.size:
        assert onset_psi[0] >= onset_psi[2] and onset_psi[1] >= onset_psi[3]
    # A run that sits on a limit is one the exact-following torques (inverse dynamics) say the drives
    # cannot follow: some axis needs more than its stall torque.
    if m["stall_frames"].sum() or m["slew_frames"].sum():
        assert np.any(needed_max > stall)
