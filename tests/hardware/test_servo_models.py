"""The station's servo models by name (dualdome.hardware.servo_models), and who takes their names."""

import typing

import pytest

from dualdome.errors import DualdomeInputError
from dualdome.hardware.servo_models import SERVO_MODEL_NAMES, SERVO_MODELS, servo_model
from dualdome.sim.scenario import StationConfig


def test_the_two_models_and_what_they_do():
    assert SERVO_MODEL_NAMES == ("model", "perfect")
    assert servo_model("perfect").exact and not servo_model("model").exact
    assert all(m.name == n and m.doc for n, m in SERVO_MODELS.items())


def test_the_scenario_takes_exactly_the_registered_names():
    assert typing.get_args(StationConfig.model_fields["servos"].annotation) == SERVO_MODEL_NAMES


def test_an_unknown_name_is_one_line_naming_the_choices():
    with pytest.raises(DualdomeInputError, match=r"^servos: must be one of 'model', 'perfect', got 'ideal'$"):
        servo_model("ideal")
