"""Per-frame cost of the projection code (issue 4): interface computing and optics.

Run on demand: ``python3 benchmarks/bench_projection.py``. Times the numba kernels the
simulator calls per frame against the same kernels with their top level interpreted
(``.py_func``; the small rotation helpers they call stay compiled, so this understates
a fully interpreted version), and the checked class wrappers, on the default station
geometry. Prints microseconds per call; the machine is shared, so take ratios, not
absolute figures.
"""

import time

import numpy as np

from dualdome.frames import dcm_from_quat
from dualdome.hardware.optics import Optics, ProjectionHardwareState, projection_errors_nb
from dualdome.interface.sky_earth import SKY_EARTH, SkyEarthInterface, sky_earth_commands_nb
from dualdome.interface.target import TARGET, TargetInterface, target_commands_nb
from dualdome.units import FOOT


def per_call_us(fn, n):
    fn()                                  # compile / warm up
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return 1e6 * (time.perf_counter() - t0) / n


def main():
    optics = Optics()
    ses = SkyEarthInterface(optics.sky_earth)
    tgt = TargetInterface(optics.target)
    se, tp, ch = optics.sky_earth, optics.target, tgt.chain_record
    # The kernels fill one-element record arrays; the interpreted .py_func gets recarrays
    # (their elements take attribute reads and writes, as numba's records do).
    s, t = SKY_EARTH.new(), TARGET.new()
    s_py, t_py, ch_py = s.view(np.recarray), t.view(np.recarray), ch.view(np.recarray)
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q /= np.linalg.norm(q)
    c_bn = dcm_from_quat(q)
    w = np.array([1.0, 0.5, 0.2])
    los = np.array([0.8, 0.3, -0.2])
    los /= np.linalg.norm(los)
    los_dot = np.array([0.0, 0.1, 0.05])
    c_tb = np.eye(3)

    def ses_kernel(f=sky_earth_commands_nb, out=s):
        return f(c_bn, w, 0.2, 0.0, 0.0, 0.0, False, se.gimbal_centre, se.dcm_body_from_mount, se.dcm_t_from_ned,
                 se.beta, se.screen_radius, se.transparency_radius, se.separation, out)

    def tgt_kernel(f=target_commands_nb, chain=ch, out=t):
        return f(los, los_dot, 3000 * FOOT, c_tb, 0.0, False, 0.0, False, 0.0, 0.0, False, tp.mirror_centre,
                 tp.dcm_sphere_from_q, tp.lens_to_mirror, tp.screen_radius, chain, tgt.chain.dcm_k_from_model_mount,
                 out)

    ses_kernel()
    tgt_kernel()
    angles, lamp, mirror = s[0]["gimbal_angles"].copy(), s[0]["lamp_position"].copy(), t[0]["mirror_angles"].copy()

    def optics_kernel(f=projection_errors_nb):
        return f(angles, lamp, mirror, c_bn.T @ los, np.zeros(3), se.gimbal_centre, se.dcm_body_from_mount,
                 se.dcm_t_from_ned, se.beta, se.transparency_radius, se.separation, tp.mirror_centre,
                 tp.dcm_sphere_from_q, tp.lens_to_mirror, se.screen_radius)

    state = ProjectionHardwareState(angles.copy(), lamp.copy(), mirror.copy())
    rows = [
        ("sky-Earth interface", per_call_us(ses_kernel, 20000),
         per_call_us(lambda: ses_kernel(sky_earth_commands_nb.py_func, s_py), 2000),
         per_call_us(lambda: ses.compute(q, w, 0.2), 5000)),
        ("target interface", per_call_us(tgt_kernel, 20000),
         per_call_us(lambda: tgt_kernel(target_commands_nb.py_func, ch_py, t_py), 2000),
         per_call_us(lambda: tgt.compute(los, 3000 * FOOT, np.eye(3), c_bn, los_dot=los_dot), 5000)),
        ("optics (V0, B, Delta)", per_call_us(optics_kernel, 20000),
         per_call_us(lambda: optics_kernel(projection_errors_nb.py_func), 2000),
         per_call_us(lambda: optics.observe(state, c_bn.T @ los), 5000)),
    ]
    print(f"{'per frame':24s} {'numba us':>10s} {'py_func us':>10s} {'ratio':>7s} {'checked class us':>17s}")
    for name, nb, py, cls in rows:
        print(f"{name:24s} {nb:10.2f} {py:10.1f} {py / nb:7.0f} {cls:17.1f}")


if __name__ == "__main__":
    main()
