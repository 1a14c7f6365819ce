"""Onboard angle-of-attack schedule: the commanded alpha follows the capsule's trim over Mach.

A capsule flies at its aerodynamic trim; the RCS can hold it elsewhere only by fighting the
static moment for the whole flight. The paper commands a constant alpha (its trim, 160 deg), which
is right for a Mach-independent vehicle. A real capsule's trim moves with Mach (Apollo: 160.7 deg
hypersonic, 154 deg near Mach 2, 171 deg at Mach 0.2; MSC Internal Note 69-FM-137, Table I(d),
docs/aerodynamics.md), so the flight software carries a nominal trim schedule alpha(M) and
commands alpha = alpha(M_est), M_est = V_rel / a_std(h): the navigation's relative speed over the
U.S. Standard Atmosphere 1976 speed of sound at the navigation altitude (the onboard Mach
estimate; the true Mach differs by the real temperature, a few per cent).

The schedule is linear in Mach between breakpoints and held beyond them. An empty schedule keeps
the constant alpha of GuidanceConfig.angle_of_attack_rad (the paper's law).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import cast

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

# U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), Table 4: base geopotential altitude [m],
# base temperature [K] and lapse rate [K/m] of the layers up to 84.852 km geopotential.
_US76_BASE_GEOPOTENTIAL_M = (0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0)
_US76_BASE_TEMPERATURE_K = (288.15, 216.65, 216.65, 228.65, 270.65, 270.65, 214.65, 186.946)
_US76_LAPSE_RATE_K_M = (-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002, 0.0)
_US76_EARTH_RADIUS_M = 6356766.0  # r0 of the geopotential altitude, US76 Eq. 18
_US76_GAS_CONSTANT_J_KG_K = 8314.32 / 28.9644  # R* / M0
_US76_GAMMA = 1.4


def standard_speed_of_sound_m_s(altitude_m: ArrayLike) -> FloatArray:
    """US76 speed of sound [m/s] at geometric altitude [m] (Eq. 50, a = sqrt(gamma R T_M)); the
    molecular-scale temperature of Table 4's layers, held at its 84.852 km geopotential value above
    (about 86 km geometric; the schedule is held at its last breakpoint long before)."""
    h = np.asarray(altitude_m, dtype=np.float64)
    geopotential = _US76_EARTH_RADIUS_M * h / (_US76_EARTH_RADIUS_M + h)
    geopotential = np.clip(geopotential, 0.0, _US76_BASE_GEOPOTENTIAL_M[-1])
    layer = np.searchsorted(_US76_BASE_GEOPOTENTIAL_M, geopotential, side="right") - 1
    layer = np.clip(layer, 0, len(_US76_BASE_GEOPOTENTIAL_M) - 1)
    base_h = np.take(_US76_BASE_GEOPOTENTIAL_M, layer)
    temperature = np.take(_US76_BASE_TEMPERATURE_K, layer) + np.take(
        _US76_LAPSE_RATE_K_M, layer
    ) * (geopotential - base_h)
    return cast(FloatArray, np.sqrt(_US76_GAMMA * _US76_GAS_CONSTANT_J_KG_K * temperature))


_US76_BASE_GEOPOTENTIAL = np.array(_US76_BASE_GEOPOTENTIAL_M)
_US76_BASE_TEMPERATURE = np.array(_US76_BASE_TEMPERATURE_K)
_US76_LAPSE_RATE = np.array(_US76_LAPSE_RATE_K_M)


@njit(cache=True, error_model="numpy")
def standard_speed_of_sound_at(altitude_m: float) -> float:
    """:func:`standard_speed_of_sound_m_s` of one geometric altitude [m], scalar (numba kernels)."""
    geopotential = _US76_EARTH_RADIUS_M * altitude_m / (_US76_EARTH_RADIUS_M + altitude_m)
    geopotential = min(max(geopotential, 0.0), _US76_BASE_GEOPOTENTIAL[-1])
    layer = 0
    while layer + 1 < _US76_BASE_GEOPOTENTIAL.shape[0] and (
        _US76_BASE_GEOPOTENTIAL[layer + 1] <= geopotential
    ):
        layer += 1
    temperature = _US76_BASE_TEMPERATURE[layer] + _US76_LAPSE_RATE[layer] * (
        geopotential - _US76_BASE_GEOPOTENTIAL[layer]
    )
    return math.sqrt(_US76_GAMMA * _US76_GAS_CONSTANT_J_KG_K * temperature)


def check_breakpoint_table(
    breakpoints_key: str,
    breakpoints: tuple[float, ...],
    breakpoint_noun: str,
    columns: Sequence[tuple[str, tuple[float, ...], str, Callable[[FloatArray], bool], str]],
) -> None:
    """Raise ValueError unless a breakpoint table of the configuration is empty (every key) or
    has >= 2 strictly increasing, finite, non-negative breakpoints and as many valid values per
    column; columns = (key, values, noun, valid(values as an array), what is allowed after
    "must be finite")."""
    if not breakpoints and not any(values for _, values, *_ in columns):
        return
    lengths = [len(breakpoints), *(len(values) for _, values, *_ in columns)]
    if len(set(lengths)) != 1 or lengths[0] < 2:
        keys = " / ".join([breakpoints_key, *(key for key, *_ in columns)])
        nouns = [breakpoint_noun, *(noun for _, _, noun, *_ in columns)]
        msg = (
            f"{keys}: need the same number (>= 2) of {', '.join(nouns[:-1])} and {nouns[-1]}, "
            f"got {', '.join(str(n) for n in lengths[:-1])} and {lengths[-1]}"
        )
        raise ValueError(msg)
    x = np.asarray(breakpoints, dtype=np.float64)
    if not (np.all(np.isfinite(x)) and x[0] >= 0.0 and np.all(np.diff(x) > 0.0)):
        msg = f"{breakpoints_key} = {list(breakpoints)}: must be finite, >= 0, increasing"
        raise ValueError(msg)
    for key, values, _, valid, allowed in columns:
        v = np.asarray(values, dtype=np.float64)
        if not (np.all(np.isfinite(v)) and valid(v)):
            raise ValueError(f"{key} = {list(values)}: must be finite{allowed}")


def check_schedule(mach: tuple[float, ...], angle_of_attack_rad: tuple[float, ...]) -> None:
    """Raise ValueError unless the schedule is empty or has >= 2 strictly increasing, finite,
    non-negative Mach breakpoints and as many finite angles in (90 deg, 180 deg]."""
    check_breakpoint_table(
        "angle_of_attack_schedule_mach", mach, "Mach numbers",
        [(
            "angle_of_attack_schedule_rad", angle_of_attack_rad, "angles",
            lambda a: bool(np.all(a > 0.5 * math.pi) and np.all(a <= math.pi)),
            ", in (pi/2, pi] (heat shield forward)",
        )],
    )  # fmt: skip


def scheduled_angle_of_attack_rad(
    speed_relative_m_s: ArrayLike,
    altitude_m: ArrayLike,
    mach: tuple[float, ...],
    angle_of_attack_rad: tuple[float, ...],
) -> FloatArray:
    """Commanded alpha [rad] at the onboard Mach estimate V_rel / a_std(h) (module docstring),
    linear in Mach between the breakpoints, held beyond them."""
    estimate = np.asarray(speed_relative_m_s, dtype=np.float64) / standard_speed_of_sound_m_s(
        altitude_m
    )
    return cast(FloatArray, np.interp(estimate, np.asarray(mach), np.asarray(angle_of_attack_rad)))


def check_trim_aero_schedule(
    mach: tuple[float, ...], lift_to_drag: tuple[float, ...], drag_coefficient: tuple[float, ...]
) -> None:
    """Raise ValueError unless the onboard trim-aerodynamics schedule (trim_aero_schedule_mach,
    trim_lift_to_drag_schedule, trim_drag_coefficient_schedule) is empty (all three) or has >= 2
    strictly increasing, finite, non-negative Mach breakpoints and as many finite, positive L/D
    and CD values."""

    def positive(v: FloatArray) -> bool:
        return bool(np.all(v > 0.0))

    check_breakpoint_table(
        "trim_aero_schedule_mach", mach, "Mach numbers",
        [
            ("trim_lift_to_drag_schedule", lift_to_drag, "L/D", positive, " and > 0"),
            ("trim_drag_coefficient_schedule", drag_coefficient, "CD values", positive, " and > 0"),
        ],
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def trim_aero_ratios(
    mach: float, reference_mach: float, schedule: tuple[NDArray[np.float64], ...]
) -> tuple[float, float]:
    """(L/D(M) / L/D(M_ref), CD(M) / CD(M_ref)) of the onboard trim-aerodynamics schedule
    schedule = (Mach breakpoints, L/D, CD), linear in Mach between breakpoints and held beyond;
    (1, 1) for an empty schedule."""
    breakpoints, lift_to_drag, drag_coefficient = schedule
    if breakpoints.shape[0] == 0:
        return 1.0, 1.0
    ld = np.interp(mach, breakpoints, lift_to_drag) / np.interp(
        reference_mach, breakpoints, lift_to_drag
    )
    cd = np.interp(mach, breakpoints, drag_coefficient) / np.interp(
        reference_mach, breakpoints, drag_coefficient
    )
    return ld, cd


def trim_aero_schedule_arrays(
    mach: tuple[float, ...] | None,
    lift_to_drag: tuple[float, ...] | None,
    drag_coefficient: tuple[float, ...] | None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The schedule as the kernels take it: three contiguous float64 arrays (empty = none)."""
    return tuple(  # type: ignore[return-value]
        np.ascontiguousarray(x or (), dtype=np.float64)
        for x in (mach, lift_to_drag, drag_coefficient)
    )


NO_TRIM_AERO_SCHEDULE: tuple[FloatArray, FloatArray, FloatArray] = (np.zeros(0),) * 3

__all__ = [
    "NO_TRIM_AERO_SCHEDULE",
    "check_breakpoint_table",
    "check_schedule",
    "check_trim_aero_schedule",
    "scheduled_angle_of_attack_rad",
    "standard_speed_of_sound_at",
    "standard_speed_of_sound_m_s",
    "trim_aero_ratios",
    "trim_aero_schedule_arrays",
]
