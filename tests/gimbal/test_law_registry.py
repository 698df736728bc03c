"""The drive-law registry (dualdome.gimbal.laws): every law found, coded, dispatched to its own kernel.

Truths: each law module's kernel (called directly, in Python) against the dispatch the frame
kernels call; the paper's formulas written out here for the magnitudes.
"""

import math

import pytest

from dualdome.data_files import station_defaults_file
from dualdome.errors import DualdomeInputError
from dualdome.gimbal.drive_laws import LAW_CODES, LAWS, default_gain, drive_magnitude_nb, make_law
from dualdome.gimbal.laws import GAIN

CONE = math.radians(60.0)
FORMULAS = {                                  # f(theta) written out from the paper (theta_min = 0)
    "frozen": lambda k, t: 0.0,
    "eq2": lambda k, t: k * abs(math.sin(t)),
    "eq2c": lambda k, t: k * abs(math.sin(t)),
    "eq3": lambda k, t: k if abs(t) >= CONE else 0.0,
    "eq4": lambda k, t: k * math.sin(abs(t) - CONE) if abs(t) >= CONE else 0.0,
}


def test_every_shipped_law_is_registered_once_with_its_own_code():
    assert set(FORMULAS) <= set(LAWS)
    assert sorted(LAW_CODES.values()) == list(range(len(LAWS)))
    for name, spec in LAWS.items():
        assert spec.name == name and spec.formula and spec.doc


@pytest.mark.parametrize("name", sorted(FORMULAS))
def test_the_dispatch_reaches_each_law_and_gives_its_formula(name):
    for theta in (-1.4, -1.1, -0.3, 0.0, 0.5, 1.05, 1.2, 1.5):
        got = drive_magnitude_nb(LAW_CODES[name], 2.0, CONE, theta, 0.0)
        assert got == LAWS[name].magnitude_nb.py_func(2.0, CONE, theta, 0.0)
        assert got == pytest.approx(FORMULAS[name](2.0, theta), abs=1e-15)


def test_a_code_without_a_law_gives_nan_not_zero():
    assert math.isnan(drive_magnitude_nb(len(LAWS), 2.0, CONE, 1.2, 0.0))
    assert math.isnan(drive_magnitude_nb(-1, 2.0, CONE, 1.2, 0.0))


def test_the_default_gain_is_the_stations_and_a_law_without_a_gain_gets_zero():
    assert default_gain() == station_defaults_file().drive_gain_per_s
    for name, spec in LAWS.items():
        assert make_law(name).gain == (default_gain() if GAIN in spec.parameters else 0.0)
    assert make_law("EQ4", 3.0).gain == 3.0
    with pytest.raises(DualdomeInputError, match="^law: unknown drive law 'eq9'; choose one of eq2"):
        make_law("eq9")
    with pytest.raises(DualdomeInputError, match="^law: unknown"):
        make_law(None)
