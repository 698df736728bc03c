"""The sky-Earth hardware twin's RK4 at 200 Hz (4 steps a 50 Hz frame) against 400 Hz (8 steps).

Source of the reference: the same model (dualdome.hardware.ses_gimbals) integrated at half the
step, the default before the integrator study (docs/dynamics.md, 5a); RK4's error falls as h^4,
so the 400 Hz run is 16 times closer to the exact solution than the 200 Hz one and stands for it.
The stated accuracy (docs/dynamics.md, 5a): the peaks of the paper's Delta X, Y, Z and of the
gimbal rates, accelerations and drive torques within 1 %, asserted on reduced maneuver cases of
the paper's study (part (b): the 4 g loop and split S, Eq. (3) and Eq. (4), the study's gains,
10 s). Measured over the study's nine profiles at full length: Delta peaks within 2.0e-3, rates
3.8e-4, accelerations 1.6e-3, torques 2.6e-3.

The step bound: RK4 at the accepted step is stable for every mode of the model's own Jacobian
(numerical, at random states), a second derivation of the linearised system the bound comes from.
"""

import numpy as np
import pytest

from dualdome.hardware import ses_gimbals as ses
from dualdome.studies.maneuver_errors import error_statistics, fly, scenario_for

RUNS = {"loop_4g": 10.0, "split_s_4g": 10.0}      # case -> run length, s
GAINS = {"eq3": 10.0, "eq4": 40.0}                # rad/s, the study's (part (a) optimum)
REFERENCE_SUBSTEPS = 8                            # 400 Hz at 50 Hz frames: the step before
SUBSTEPS = 4                                      # 200 Hz: the default's
ACCURACY = 0.01                                   # relative, on every peak
PEAKS = ("peak_all_deg", "peak_rate", "peak_accel", "peak_torque")


@pytest.fixture(scope="module")
def peaks(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("integrator")
    out = {}
    for case, duration in RUNS.items():
        for law, gain in GAINS.items():
            for n in (REFERENCE_SUBSTEPS, SUBSTEPS):
                log = tmp / f"{case}_{law}_{n}.h5"
                fly(scenario_for(case, law, gain, duration=duration, substeps=n, work_dir=tmp), log)
                stats = error_statistics(log)
                out[case, law, n] = {k: np.asarray(stats[k], float) for k in PEAKS}
    return out


@pytest.mark.parametrize("case", RUNS)
@pytest.mark.parametrize("law", GAINS)
def test_peaks_at_200_hz_are_those_at_400_hz(peaks, case, law):
    ref, got = peaks[case, law, REFERENCE_SUBSTEPS], peaks[case, law, SUBSTEPS]
    for key in PEAKS:
        rel = np.abs(got[key] - ref[key]) / np.abs(ref[key])
        print(f"{case} {law} {key}: worst relative difference {rel.max():.2e}")
        assert np.all(rel < ACCURACY), (key, rel)
    assert np.all(ref["peak_torque"] > 0.0) and np.all(ref["peak_all_deg"] > 0.0)


def _jacobian(x, cmd, params):
    jac = np.empty((ses.N_X, ses.N_X))
    for j in range(ses.N_X):
        e = 1e-7 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += e
        xm[j] -= e
        jac[:, j] = (ses.ses_derivative_nb(xp, cmd[:4], cmd[4:], params)
                     - ses.ses_derivative_nb(xm, cmd[:4], cmd[4:], params)) / (2.0 * e)
    return jac


def test_rk4_at_the_accepted_step_is_stable_for_the_models_own_modes():
    params = ses.SesGimbals(dt=0.005).params_array
    h = ses.max_step(params)
    assert 0.005 <= h < 0.01                     # 200 Hz accepted at 50 Hz frames, 100 Hz refused
    rng = np.random.default_rng(12)
    fastest = 0.0
    for trial in range(150):
        x = np.zeros(ses.N_X)
        x[:4] = rng.uniform(-np.pi, np.pi, 4)
        x[4:8] = rng.choice([0.0, 1e-3, 0.5, 5.0]) * rng.standard_normal(4)
        x[8:] = rng.choice([0.0, 30.0]) * rng.standard_normal(4)
        cmd = np.concatenate([x[:4] + rng.choice([1e-3, 1.0]) * rng.standard_normal(4), x[4:8]])
        lam = np.linalg.eigvals(_jacobian(x, cmd, params))
        lam = lam[lam.real < -1e-6 * np.abs(lam).max()]        # the decaying modes
        z = h * lam
        assert np.all(np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24) <= 1.0), (trial, lam)
        fastest = max(fastest, np.abs(lam).max())
    assert fastest > 250.0        # the sample reached the stiff modes (psi's torque lag and friction)


def test_the_bound_is_rk4s_stability_limit():
    # on the negative real axis RK4 is stable up to h |lambda| = 2.7853 (the real root of |R| = 1)
    assert ses.rk4_stable_step(np.array([-1.0 + 0j]))[0] == pytest.approx(2.78529356, rel=1e-7)
    # on the imaginary axis up to 2 sqrt(2)
    assert ses.rk4_stable_step(np.array([-1e-12 + 1j]))[0] == pytest.approx(2 * np.sqrt(2), rel=1e-6)
