"""Readable second versions of the cockpit drives' kernels (dualdome.interface.cockpit), for tests.

Each is written from its textbook form, not from the kernel's: the pitot relations with the
ratio of specific heats spelt out and the calibrated airspeed by a root finder; the heading
straight from the quaternion; the buffet boundary by its own table lookup; the buffet filter
designed and run by scipy.signal; the g meter as running extremes; the g-suit valve as its three
pieces. SI and radians, load factors in g, as the kernels.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, signal

GAMMA = 1.4     # ratio of specific heats of air (dimensionless)


def impact_pressure(mach: float, static_pressure: float) -> float:
    """Pitot impact pressure, Pa: isentropic below Mach 1, behind a normal shock (Rayleigh) above.

    ``mach``: Mach number; ``static_pressure``: Pa.
    """
    g = GAMMA
    if mach <= 1.0:
        total = (1.0 + (g - 1.0) / 2.0 * mach ** 2) ** (g / (g - 1.0))
    else:
        # Rayleigh pitot formula: p_t2 / p = [(g+1)^2 M^2 / (4 g M^2 - 2 (g-1))]^(g/(g-1)) (1 - g + 2 g M^2) / (g+1)
        total = (((g + 1.0) ** 2 * mach ** 2 / (4.0 * g * mach ** 2 - 2.0 * (g - 1.0))) ** (g / (g - 1.0))
                 * (1.0 - g + 2.0 * g * mach ** 2) / (g + 1.0))
    return static_pressure * (total - 1.0)


def calibrated_airspeed(mach: float, static_pressure: float, sea_level_pressure: float,
                        sea_level_sound_speed: float) -> float:
    """Calibrated airspeed, m/s: the sea-level speed with the same impact pressure, by a root finder.

    ``mach``: Mach number; ``static_pressure``, ``sea_level_pressure``: Pa;
    ``sea_level_sound_speed``: m/s.
    """
    qc = impact_pressure(mach, static_pressure)
    if qc == 0.0:
        return 0.0
    m_eq = optimize.brentq(lambda m: impact_pressure(m, sea_level_pressure) - qc, 0.0, 20.0,
                           xtol=1e-15, rtol=1e-15)
    return m_eq * sea_level_sound_speed


def heading(q) -> float:
    """True heading, rad in [0, 2 pi), of the quaternion ``q`` (body from NED, scalar first, unit):
    the 3-2-1 yaw, atan2(2 (q0 q3 + q1 q2), 1 - 2 (q2^2 + q3^2))."""
    q0, q1, q2, q3 = q
    return math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3)) % (2.0 * math.pi)


def g_meter(load_factors, start_g: float = 1.0) -> np.ndarray:
    """(n, 3) reading, minimum, maximum (g) of a g meter shown ``load_factors`` (g) in turn, its
    memory pointers starting at ``start_g`` (g)."""
    n = np.asarray(load_factors, float)
    return np.column_stack([n, np.minimum.accumulate(np.minimum(n, start_g)),
                            np.maximum.accumulate(np.maximum(n, start_g))])


def buffet_severity(angle_of_attack: float, mach: float, table_mach, table_alpha, heavy_delta: float) -> float:
    """Buffet severity (dimensionless, 0..1): how far |alpha| (rad) is past the onset (rad) at
    ``mach`` (Mach number; the table's ends hold beyond it), as a fraction of ``heavy_delta`` (rad)."""
    if mach <= table_mach[0]:
        onset = table_alpha[0]
    elif mach >= table_mach[-1]:
        onset = table_alpha[-1]
    else:
        k = next(i for i in range(1, len(table_mach)) if mach <= table_mach[i])
        w = (mach - table_mach[k - 1]) / (table_mach[k] - table_mach[k - 1])
        onset = (1.0 - w) * table_alpha[k - 1] + w * table_alpha[k]
    past = abs(angle_of_attack) - onset
    if past <= 0.0:
        return 0.0
    if past >= heavy_delta:
        return 1.0
    return past / heavy_delta


def buffet_sos(centre_hz: float, damping_ratio: float, max_hz: float, dt_s: float) -> np.ndarray:
    """scipy second-order sections of the buffet filter: a band-pass resonator at ``centre_hz``
    (Hz, damping ratio ``damping_ratio``) then a 4th-order Butterworth low-pass at ``max_hz``
    (Hz), each by Tustin's method prewarped at its own frequency, for frames of ``dt_s`` (s)."""
    def tustin(num, den, w):
        # Prewarping: the bilinear transform at the sampling rate that maps w to itself.
        fs = w / (2.0 * math.tan(w * dt_s / 2.0))
        b, a = signal.bilinear(num, den, fs)
        return np.concatenate([b / a[0], a / a[0]])

    w0, wc = 2.0 * math.pi * centre_hz, 2.0 * math.pi * max_hz
    sections = [tustin([2 * damping_ratio * w0, 0.0], [1.0, 2 * damping_ratio * w0, w0 * w0], w0)]
    # The Butterworth low-pass as scipy designs it (its analog poles, in conjugate pairs), the
    # better damped pair first.
    poles = signal.butter(4, wc, analog=True, output="zpk")[1]
    for pole in sorted(poles[np.imag(poles) > 0], key=lambda p: np.real(p) / abs(p)):
        den = np.real(np.poly([pole, np.conj(pole)]))
        sections.append(tustin([wc * wc], den, wc))
    return np.array(sections)


def buffet_commands(noise, severity: float, limit: float, peak_factor: float, sos: np.ndarray) -> np.ndarray:
    """Buffet acceleration commands, m/s^2: the unit ``noise`` (dimensionless) through ``sos``,
    scaled so that unit noise gives RMS ``severity limit / peak_factor`` (``severity``,
    ``peak_factor`` dimensionless; ``limit`` m/s^2), clipped to +-``limit``."""
    impulse = signal.sosfilt(sos, np.r_[1.0, np.zeros(4000)])
    gain = 1.0 / math.sqrt(np.sum(impulse ** 2))
    return np.clip(severity * limit / peak_factor * gain * signal.sosfilt(sos, noise), -limit, limit)


def gsuit_pressure(load_factor: float, onset_g: float, slope_pa_per_g: float, max_pa: float) -> float:
    """Anti-g valve, Pa (gauge): closed up to ``onset_g`` (g), then ``slope_pa_per_g`` (Pa/g) per g,
    until relief at ``max_pa`` (Pa); ``load_factor`` in g."""
    if load_factor <= onset_g:
        return 0.0
    relief_g = onset_g + max_pa / slope_pa_per_g
    if load_factor >= relief_g:
        return max_pa
    return slope_pa_per_g * (load_factor - onset_g)
