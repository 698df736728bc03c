"""One station (sphere): the interface computing and the hardware twin wired into one frame.

The station builds the records its kernels need from the data files (:mod:`dualdome.records`:
memory, parameters, the lens chain) and, each frame, calls two kernels on one :data:`FRAME`
record, then hands the values to the recorder by the paths the record declares:

1. **Interface computing** (:func:`dualdome.interface.frame.commands_frame_nb`, what the
   paper's central computer ran): from the own and the other aircraft's states at the end of
   the frame, the geometry (line of sight from the pilot's eye, range, range rate, LOS rate),
   the fourth-axis angle alpha following the drive law (integrated at the frame step), the
   sky-Earth gimbal angles, their rate and acceleration commands and the lamp-drive position
   for correct mapping, the target mirror angles and rates, the model-gimbal angles, the zoom
   and focus drives.
2. **Hardware twin** (:func:`dualdome.hardware.twin.twin_frame_nb`), from the commands sent at
   the start of the frame (they ramp at their rate within it): the four sky-Earth gimbals as
   rate-augmented servos on the torque-coupled dynamics (RK4 at ``frame_dt / substeps``), the
   lamp drive and the two mirror drives as the ideal 25 rad/s, zeta 0.7 second-order servos
   (exact over the frame); then the optics from the *actual* hardware state: the horizon ray
   V0 and the target image ray B seen from the eye (where the buffet mechanism put it,
   :mod:`dualdome.hardware.buffet_motion`, under the buffet command sent at the frame's start;
   the interface computing aims from the design eye point, as the facility's did:
   docs/projection.md), their component differences B - V0 (the paper's Delta X, Y, Z of
   Fig. 10, rad to first order) and the rotation vector taking V0 into B (rad), both on sphere
   axes. ``servos="perfect"`` puts every drive exactly on its command at the end of the frame;
   the sky-Earth drive torques are then the inverse dynamics (the torque a drive would need to
   follow exactly).
3. **Cockpit drives** (:class:`dualdome.interface.cockpit.CockpitDrives`): instruments,
   attitude-indicator gimbals, buffet and g-suit commands (their own record).

The fourth axis starts at ``alpha0``, by default the alpha minimising |theta| for the own
aircraft's initial attitude. Frames whose commanded angles are within the gimbal-lock margin
(``|cos theta| < LOCK_MARGIN_COS``; the rates there come from the bounded regularised inverse)
are flagged in ``ses/lock_flag``; the rate commands fed to the sky-Earth servos are clipped to
the drives' slew rates. One isfinite pass over the frame's float fields (commands, geometry,
hardware state, optics) ends each frame: a NaN or infinity raises
:class:`dualdome.errors.NonFiniteError` naming its field's channel from the declaration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, NonFiniteError, require_in_range, require_positive
from ..facility.lenses import TargetImageChain
from ..facility.projectors import PROJECTORS, SkyEarthGeometry, TargetProjectorGeometry, projectors_record
from ..frames import dcm_from_quat
from ..geometry import GEOMETRY
from ..gimbal.drive_laws import make_law
from ..hardware.servo_models import servo_model
from ..gimbal.kinematics import LOCK_MARGIN_COS, dcm_transparency_from_mount_nb, min_theta_nb
from ..hardware.buffet_motion import BuffetEyeMotion
from ..hardware.servo import REFERENCE_WN, REFERENCE_ZETA, ideal_discretization
from ..hardware.twin import TWIN_FIELDS, TWIN_PARAMS, twin_frame_nb, twin_on_commands_nb
from ..interface.cockpit import COCKPIT
from ..interface.frame import COMMANDS, INTERFACE_PARAMS, MEMORY, commands_frame_nb
from ..interface.target import CHAIN, TargetInterface
from ..paper_tables import OFFSET_BETA
from ..records import ALL_FINITE, Record, first_nonfinite_nb
from ..vehicle.state import VehicleState
from .recorder import Channel

SERVO_SOURCE = "servo data file (data/ses_servos.toml)"



# One frame of a station: the interface's commands and the twin's hardware state and optics.
# Declared once: the log channels, the values by path and the names in the non-finite check
# come from here. The float fields are in the order the frame is computed, so the first
# non-finite one names where it began.
FRAME = Record("station_frame", COMMANDS + TWIN_FIELDS)
# Globals, for the kernels: the records that travel as float64 words.
FRAME_DTYPE, MEMORY_DTYPE, INTERFACE_PARAMS_DTYPE, PROJECTORS_DTYPE, CHAIN_DTYPE, TWIN_PARAMS_DTYPE = (
    r.dtype for r in (FRAME, MEMORY, INTERFACE_PARAMS, PROJECTORS, CHAIN, TWIN_PARAMS))
FRAME_FLOAT_WORDS = FRAME.float_words

# What station_frame_nb returns besides the index of the first non-finite float word of the frame.
FRAME_OK = ALL_FINITE
FRAME_NO_LINE_OF_SIGHT = -2


@njit(cache=True)
def station_frame_nb(own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos, other_vel,
                     other_q, dt, memory, interface_params, projectors, chain, ses, ses_params, ideal_state,
                     twin_params, inertias, start, eye, words, on_commands, perfect) -> int:
    """One whole frame: the interface's commands, then the twin (the one compiled entry point).

    With ``on_commands`` False the servo models move the hardware over the frame on the commands
    of ``start`` (:func:`dualdome.hardware.twin.twin_frame_nb`); with it True every drive is put on
    this frame's commands (:func:`dualdome.hardware.twin.twin_on_commands_nb`: the first frame,
    and every frame with ``perfect`` servos, whose torques are then the inverse dynamics). One
    entry point for both, because numba optimises each entry point's whole call tree again: two
    more for the first frame cost several seconds of a first run.

    Returns ``FRAME_OK``; ``FRAME_NO_LINE_OF_SIGHT`` (nothing but the geometry and alpha moved); or
    the index of the first non-finite word (one isfinite pass over commands, geometry, hardware
    state and optics).

    Parameters
    ----------
    own_pos, other_pos : ndarray
        ECEF positions of the own and the other aircraft's CG (WGS-84), m, shape (3,).
    own_vel, other_vel : ndarray
        Their velocities relative to the Earth, ECEF components, m/s, shape (3,).
    own_q, other_q : ndarray
        Their attitudes: scalar-first quaternions of ``dcm_body_from_ned`` (each relative to its
        own local NED), shape (4,).
    own_omega : ndarray
        Own body rates relative to the local NED, body axes, rad/s, shape (3,).
    own_omega_dot : ndarray
        Own body angular accelerations, body axes, rad/s^2, shape (3,).
    own_eye : ndarray
        Own pilot's eye point from the CG, body axes, m, shape (3,).
    dt : float
        The frame step, s (0 at the first frame: alpha does not move).
    memory, interface_params, projectors, chain, twin_params : ndarray
        The float64 words of the station's :data:`MEMORY` (updated), :data:`INTERFACE_PARAMS`,
        :data:`PROJECTORS`, :data:`CHAIN` and :data:`TWIN_PARAMS` records (SI, as declared).
    ses : ndarray
        The sky-Earth gimbals' state (:mod:`dualdome.hardware.ses_gimbals`), advanced in place.
    ses_params : ndarray
        The sky-Earth gimbals' plain ``params`` array (:mod:`dualdome.hardware.ses_gimbals`).
    ideal_state : ndarray
        (5, 2) positions (m, rad) and rates of the lamp and mirror drives, advanced in place.
    inertias : ndarray
        The four gimbals' inertia rows, kg m^2 (:class:`dualdome.hardware.ses_gimbals.SesGimbalParams`;
        read only for ``perfect`` servos' inverse dynamics).
    start : ndarray
        The previous frame's :data:`FRAME` words: its commands drive the twin over this frame
        (:func:`dualdome.hardware.twin.twin_frame_nb`).
    eye : ndarray
        The pilot's eye at the frame's end, m, sphere axes.
    words : ndarray
        The float64 words of the :data:`FRAME` record to fill.
    on_commands : bool
        Put every drive on this frame's commands instead of moving it over the frame.
    perfect : bool
        Perfect servos (with ``on_commands``): the drive torques are the inverse dynamics, the
        rates not clipped to the slew rates.
    """
    frame = words.view(FRAME_DTYPE)
    mounts = projectors.view(PROJECTORS_DTYPE)
    if not commands_frame_nb(own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos,
                             other_vel, other_q, dt, memory.view(MEMORY_DTYPE),
                             interface_params.view(INTERFACE_PARAMS_DTYPE), mounts, chain.view(CHAIN_DTYPE),
                             frame):
        return FRAME_NO_LINE_OF_SIGHT
    if on_commands:
        twin_on_commands_nb(ses, ses_params, ideal_state, twin_params.view(TWIN_PARAMS_DTYPE), mounts, eye, frame,
                            perfect, inertias)
    else:
        twin_frame_nb(start.view(FRAME_DTYPE), ses, ses_params, ideal_state, twin_params.view(TWIN_PARAMS_DTYPE),
                      mounts, eye, frame)
    return first_nonfinite_nb(words, FRAME_FLOAT_WORDS)


class DomeStation:
    """Interface computing, hardware twin and optics of one sphere.

    Parameters
    ----------
    name : str
        The vehicle (and sphere) it belongs to.
    frame_dt : float
        Frame period, s (the simulator's); the hardware steps at ``frame_dt / substeps``.
    beta : float
        Fourth-axis offset, rad (paper: 30 deg).
    law : str
        Fourth-axis drive law (``eq4``, ``eq3``, ``eq2``, ``eq2c``, ``frozen``).
    gain : float or None
        Drive-law gain K, rad/s; None: the law's default (data/station_defaults.toml).
    servos : str
        A servo model of :data:`dualdome.hardware.servo_models.SERVO_MODELS` (``model``: the
        hardware servo models; ``perfect``: every drive exactly on its command).
    substeps : int
        Hardware integration steps per frame (the sky-Earth gimbal RK4; a count).
    alpha0 : float or None
        Initial fourth-axis angle, rad. None (the default): the alpha that minimises
        |theta| for the own vehicle's initial attitude (``min_theta_nb``), computed in
        :meth:`initialize`; the start is then as far from gimbal lock as the attitude allows.
    ses_params : SesGimbalParams, optional
        Inertias, drives and gains of the sky-Earth gimbals (default: the data files).
    projection : dict, optional
        Projection data (default: ``data/projection.toml``).
    """

    def __init__(self, name: str, *, frame_dt: float, beta: float = OFFSET_BETA,
                 law: str = "eq4", gain: float | None = None, servos: str = "model", substeps: int = 4,
                 alpha0: float | None = None, ses_params=None, projection: dict | None = None):
        from ..hardware.ses_gimbals import STATE_SIZE, SesGimbalParams, check_params_array, check_step

        self.name = name
        self.frame_dt = require_positive("frame_dt", frame_dt)
        self.beta = require_in_range("beta", beta, 0.0, 0.5 * math.pi, lo_open=True)
        if self.beta >= 0.5 * math.pi:
            raise DualdomeInputError("beta: must be < 90 deg: at 90 deg the drive laws' cone (90 deg - beta) "
                                     "is 0, where Eqs. (3) and (4) are not defined")
        self.law = make_law(law, None if gain is None else require_positive("gain", gain, allow_zero=True),
                            0.5 * math.pi - self.beta)
        self.servo_model = servo_model(servos)
        self.perfect = self.servo_model.exact
        if not isinstance(substeps, int) or substeps < 1:
            raise DualdomeInputError(f"substeps: must be an integer >= 1, got {substeps!r}")
        self.substeps = substeps
        self.alpha0 = None if alpha0 is None else float(require_in_range("alpha0", alpha0, -4 * math.pi,
                                                                          4 * math.pi))
        # Geometry of both projectors, with this station's beta.
        self.ses_geometry = SkyEarthGeometry.from_data(projection, beta=self.beta)
        self.target_geometry = TargetProjectorGeometry.from_data(projection)
        self.target_interface = TargetInterface(self.target_geometry, TargetImageChain.from_data(projection))
        # Hardware: sky-Earth gimbals and the ideal servos of lamp (3) and mirror (2) drives.
        self.ses_params = ses_params or SesGimbalParams.design(beta=self.beta)
        self._params = check_params_array(self.ses_params.to_array())
        self._inertias = np.ascontiguousarray(self.ses_params.inertias, dtype=float)
        self.hw_dt = self.frame_dt / self.substeps
        if not self.perfect:
            try:
                check_step(self.hw_dt, self._params)
            except DualdomeInputError as exc:
                raise DualdomeInputError(f"hardware_substeps: {substeps} per {self.frame_dt:g} s frame "
                                         f"gives a step of {self.hw_dt:g} s; {exc}") from None
        self._state_size = STATE_SIZE
        # Lamp and mirror drives: the ideal second-order servo of Sec. 8.2, exact over a frame.
        self._ideal = ideal_discretization(REFERENCE_WN, REFERENCE_ZETA, self.frame_dt)
        from ..interface.cockpit import CockpitDrives

        self.cockpit = CockpitDrives(self.frame_dt)
        # The buffet mechanism moves the pilot's eye (sphere axes) on its arm about the screen.
        self.buffet_eye = BuffetEyeMotion(self.frame_dt, self.ses_geometry.screen_radius)
        g, tg = self.ses_geometry, self.target_geometry
        shared = {"beta": self.beta, "screen_radius": g.screen_radius, "transparency_radius": g.transparency_radius,
                  "separation": g.separation, "lens_to_mirror": tg.lens_to_mirror}
        self._par = _record_of(INTERFACE_PARAMS, law=self.law.code, gain=self.law.gain, cone=self.law.cone,
                               **shared)
        ad, b0, b1 = self._ideal
        self._twin_par = _record_of(TWIN_PARAMS, hw_dt=self.hw_dt, substeps=self.substeps, ideal_ad=ad,
                                    ideal_b0=b0, ideal_b1=b1, **shared)
        self._projectors = projectors_record(g, tg, self.target_interface.chain.dcm_k_from_model_mount)
        self._mem = MEMORY.new()
        self._read_frame = FRAME.reader(name)
        self._read_cockpit = COCKPIT.reader(name)

    # ------------------------------------------------------------------ channels

    def channels(self) -> list[Channel]:
        """Every channel this station records (full log paths)."""
        slew = tuple(d.slew_rate for d in self.ses_params.drives)
        stall = tuple(d.stall_torque for d in self.ses_params.drives)
        how = "every drive on its command (perfect servos)" if self.perfect else \
            "rate-augmented servos on the coupled gimbal dynamics"
        torque_note = "inverse dynamics: torque needed to follow exactly" if self.perfect else "drive torque"
        slew_limit = {"limit": slew, "limit_source": SERVO_SOURCE + ", slew rates"}
        # What the frame's declaration cannot know: limits from the servo file, the servo mode.
        overrides = {
            "gimbal_rates": slew_limit,
            "ses_angles": {"description": f"actual gimbal angles ({how})"},
            "ses_rates": slew_limit,
            "ses_torques": {"description": f"sky-Earth {torque_note}", "limit": stall,
                            "limit_source": SERVO_SOURCE + ", stall torques"},
            "lock_flag": {"extra": {"lock_margin_cos": LOCK_MARGIN_COS}},
        }
        return [Channel(path, **kw) for path, kw in FRAME.channels(self.name, overrides)
                + COCKPIT.channels(self.name)]

    # ------------------------------------------------------------------ stepping

    def initialize(self, own: VehicleState, other: VehicleState) -> dict:
        """Commands at t = 0; the hardware starts on them (rates as commanded, within the slew rates).

        With ``alpha0`` None the fourth axis starts at the alpha minimising |theta| for
        ``own``'s attitude (:attr:`alpha_start` holds the angle used). ``own``: this station's
        vehicle at t = 0; ``other``: the other aircraft it sees. Returns the frame's values by
        channel path.
        """
        mem = self._mem = MEMORY.new()
        g = self.ses_geometry
        if self.alpha0 is None:
            c = dcm_transparency_from_mount_nb(dcm_from_quat(np.asarray(own.quat_body_from_ned, float)),
                                               g.dcm_body_from_mount, g.dcm_t_from_ned)
            self.alpha_start = float(min_theta_nb(c, self.beta)[1])
        else:
            self.alpha_start = self.alpha0
        mem[0]["alpha"] = self.alpha_start
        self.target_interface.reset()
        self.cockpit.attitude_indicator.reset()
        self.cockpit.g_meter.reset()
        self._eye = self.buffet_eye.reset()
        self._buffet_accel = 0.0
        self._ses = np.zeros(self._state_size)
        self._ideal_state = np.empty((5, 2))
        # The arguments of station_frame_nb that stay the same object every frame (the
        # arrays are updated in place), bound once.
        self._frame_args = (mem.view(np.float64), self._par.view(np.float64), self._projectors.view(np.float64),
                            self.target_interface.chain_record.view(np.float64), self._ses, self._params,
                            self._ideal_state, self._twin_par.view(np.float64), self._inertias)
        self._start = np.empty(FRAME.words)              # not read on a frame put on its commands
        words = self._frame(own, other, 0.0, on_commands=True)
        frame, cockpit = self._advance(words, own)
        return self._read_cockpit(cockpit, self._read_frame(frame))

    def step(self, own: VehicleState, other: VehicleState, dt: float) -> dict:
        """Advance the hardware over one frame, then make the commands for the next one.

        Parameters
        ----------
        own : VehicleState
            This station's vehicle at the frame's end.
        other : VehicleState
            The other aircraft at the frame's end (the target seen).
        dt : float
            The frame step, s: must be the ``frame_dt`` the station was built for.

        Returns
        -------
        dict
            The frame's values by channel path.
        """
        frame, cockpit = self.step_words(own, other, dt)
        return self._read_cockpit(cockpit, self._read_frame(frame))

    def step_words(self, own: VehicleState, other: VehicleState, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` without the dict: the frame's :data:`FRAME` and :data:`COCKPIT` words.

        The simulator's per-frame path: it copies the logged fields into the log's row by
        :meth:`log_records` (the arrays are fresh each frame; the station keeps the frame's).
        ``own``, ``other`` as in :meth:`step`; ``dt``: the frame step, s.
        """
        if abs(dt - self.frame_dt) > 1e-12 * self.frame_dt:
            raise DualdomeInputError(f"dt: station {self.name} was built for frames of "
                                     f"{self.frame_dt:g} s, got {dt:g} s")
        # The cockpit moves under the buffet command sent at the frame's start.
        self._eye = self.buffet_eye.step(self._buffet_accel)
        if self.perfect:
            self._ses[20:24] = 0.0
        return self._advance(self._frame(own, other, dt, on_commands=self.perfect), own)

    def _check_finite(self, code: int, own: VehicleState) -> None:
        """Raise :class:`NonFiniteError` naming the field of the frame's float word ``code`` (``FRAME_OK``: nothing)."""
        if code != FRAME_OK:
            raise NonFiniteError(f"{self.name}/{FRAME.name_of_word(code)}", own.t)

    def _frame(self, own: VehicleState, other: VehicleState, dt: float, *, on_commands: bool) -> np.ndarray:
        """One :func:`station_frame_nb` call for ``own`` seeing ``other``: a fresh frame's float64 words.

        ``on_commands``: every drive put on this frame's commands (the first frame, perfect servos)
        instead of moved over the frame by the servo models. Raises on a non-finite value or a
        missing line of sight.
        """
        words = np.empty(FRAME.words)
        code = station_frame_nb(own.position_ecef, own.velocity_ecef, own.quat_body_from_ned, own.omega_body,
                                own.omega_dot_body, own.eye_body, other.position_ecef, other.velocity_ecef,
                                other.quat_body_from_ned, dt, *self._frame_args, self._start, self._eye, words,
                                on_commands, self.perfect)
        if code == FRAME_NO_LINE_OF_SIGHT:
            self._no_line_of_sight(own, other, words)
        if code != FRAME_OK:
            self._check_finite(code, own)
        return words

    def _no_line_of_sight(self, own: VehicleState, other: VehicleState, words: np.ndarray):
        # A non-finite geometry is a non-finite state, not a missing line of sight.
        # (only the geometry is set when there is no line of sight; the rest is uninitialised)
        bad = first_nonfinite_nb(words[_GEOMETRY_WORDS], _GEOMETRY_WORDS.stop - _GEOMETRY_WORDS.start)
        self._check_finite(FRAME_OK if bad == FRAME_OK else _GEOMETRY_WORDS.start + bad, own)
        raise DualdomeInputError(f"vehicles: no line of sight from {own.name} to {other.name} "
                                 f"at t = {own.t:g} s (range {float(words[_W['range']][0])!r} m)")

    def _advance(self, words: np.ndarray, own: VehicleState) -> tuple[np.ndarray, np.ndarray]:
        """Keep the frame for the next frame's hardware; step the cockpit; the frame's and the cockpit's words."""
        self._start = words
        ck_words = self.cockpit.step_words(own)
        self._buffet_accel = float(ck_words[_BUFFET_ACCEL_WORD])     # sent to the buffet mechanism next frame
        return words, ck_words

    def log_records(self) -> tuple[tuple[Record, str], tuple[Record, str]]:
        """The records :meth:`step_words` returns, in its order, each with its channels' prefix."""
        return (FRAME, self.name), (COCKPIT, self.name)


def _record_of(record: Record, **values) -> np.ndarray:
    """A one-element ``record`` array holding ``values`` (field name -> value)."""
    buf = record.new()
    for name, value in values.items():
        buf[name] = value
    return buf


# The channel paths of the frame's fields under their old names (the report reads some).
SES_ERRORS, SES_FLAGS, SES_COS_THETA, SES_LOCK_FLAG, LAMP_COMMANDED, LAMP, MIRROR_COMMANDED, MIRROR, \
    MODEL_ANGLES, ZOOM, FOCUS, THROW, RANGE_FLAGS, V0, B, ASPECT = (
        FRAME[n].path for n in ("tracking_errors", "ses_limit_flags", "cos_theta", "lock_flag", "lamp_position",
                                "lamp", "mirror_angles", "mirror", "model_angles", "zoom", "focus_extension",
                                "throw", "range_flags", "v0", "b", "aspect_ata"))
# The float64 words of the frame's float fields, by name (Python reads the frame's words).
_W = {f.name: FRAME.words_of(f.name) for f in FRAME.fields if f.dtype == "f8"}
# The buffet acceleration command in the cockpit's record, as a float64 word.
_BUFFET_ACCEL_WORD = COCKPIT.words_of("buffet").start + 1
# The frame's geometry fields, as float64 words (for the check of a frame without a line of sight).
_GEOMETRY_WORDS = slice(FRAME.offsets[GEOMETRY.fields[0].name] // 8,
                        FRAME.offsets[GEOMETRY.fields[-1].name] // 8 + GEOMETRY.fields[-1].size)
