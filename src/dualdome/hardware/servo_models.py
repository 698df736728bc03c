"""The station's servo models, by name: how the hardware twin's drives follow their commands.

A scenario's ``servos`` field and the ``run --servos`` option choose one of :data:`SERVO_MODELS`:

* ``model``: every sky-Earth gimbal a rate-augmented position servo (:mod:`dualdome.hardware.servo`)
  on the torque-coupled four-gimbal dynamics (:mod:`dualdome.hardware.ses_gimbals`); the
  lamp and mirror drives the paper's ideal 25 rad/s, zeta 0.7 second-order servo (Sec. 8.2).
* ``perfect``: every drive exactly on its command at the end of the frame; the sky-Earth
  drive torques are the inverse dynamics (the torque a drive would need to follow exactly).
  What the interface computing asks for, without the servos' lag: the twin's reference.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import DualdomeInputError


@dataclass(frozen=True)
class ServoModel:
    """One servo model of a station.

    Attributes
    ----------
    name : str
        The name scenarios and the CLI use.
    doc : str
        One line: what the drives do.
    exact : bool
        True if every drive is put on its command (no servo state is integrated), the sky-Earth
        torques then being the inverse dynamics; False if the servos are integrated.
    """

    name: str
    doc: str
    exact: bool


SERVO_MODELS: dict[str, ServoModel] = {m.name: m for m in (
    ServoModel("model", "rate-augmented servos on the coupled gimbal dynamics; ideal 25 rad/s lamp and "
                        "mirror servos", exact=False),
    ServoModel("perfect", "every drive exactly on its command; sky-Earth torques from the inverse dynamics",
               exact=True),
)}

SERVO_MODEL_NAMES = tuple(SERVO_MODELS)     # for a Literal or argparse choices


def servo_model(name: str) -> ServoModel:
    """The servo model named ``name``; a :class:`DualdomeInputError` naming the choices otherwise."""
    try:
        return SERVO_MODELS[name]
    except (KeyError, TypeError):
        raise DualdomeInputError(f"servos: must be one of {', '.join(map(repr, SERVO_MODELS))}, got {name!r}") \
            from None
