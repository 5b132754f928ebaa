"""Hidden effects: their parameters (the library's names), plausible ranges, random draws,
and the parameter vector of the generator's laws (:mod:`.parts`).

Each effect is implemented in :mod:`.parts` from its physical meaning (the library's effect
docstrings say what each one is); the names and parameter names are the library's, so a
test can compare a fitted value with the hidden one. ``DEFAULTS`` are the library's
defaults (what a draw keeps away from); ``RANGES`` the plausible span a draw covers for the
seed 000 rig (log-uniform when it spans more than a factor 5, signed where both signs are
physical). Parameters without a range keep the default.

Three effects are not in the library: ``friction_band`` (extra seal friction over part of
the stroke, e.g. a scored tube), ``threshold_leak`` (an external leak that opens above a
pressure, e.g. a weeping fitting), ``position_load`` (a load rising with the stroke from a
position on, e.g. a spring or a lever).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import parts as P
from .rigspec import P_ATM, RigSpec

DEFAULTS: dict[str, dict[str, Any]] = {
    "coulomb_friction": {"coulomb_force": 400.0, "static_force": 500.0},
    "viscous_friction": {"coefficient": 2000.0},
    "stribeck_friction": {"coulomb_force": 300.0, "static_force": 800.0,
                          "stribeck_velocity": 0.01, "viscous_coefficient": 1000.0},
    "lugre_friction": {"coulomb_force": 300.0, "static_force": 600.0, "stribeck_velocity": 0.01,
                       "bristle_stiffness": 1.0e6, "bristle_damping": 1.0e3,
                       "viscous_coefficient": 500.0},
    "seal_pressure_friction": {"base_force": 100.0, "pressure_coefficient": 2.0e-4},
    "internal_leakage": {"coefficient": 2.0e-12, "reference_viscosity": 6.83e-5},
    "external_leakage": {"coefficient_a": 2.0e-12, "coefficient_b": 0.0},
    "pump_volumetric_efficiency": {"efficiency_at_rated": 0.9, "rated_pressure": 200e5},
    "valve_time_constant": {"time_constant": 0.03},
    "valve_dead_time": {"dead_time": 0.05},
    "valve_overlap": {"overlap": 1.0},
    "entrained_air": {"air_fraction": 0.01, "reference_pressure": P_ATM},
    "telescopic_coupling": {"contact_position": 0.02, "stage_areas": (9.5e-3, 2.5e-3, 2.0e-3),
                            "stage_strokes": (0.1, 0.15, 0.15), "return_conductance": 5.3e-8,
                            "back_pressure": 1.0e5, "seal_force": 200.0,
                            "regularisation_velocity": 1e-3},
    "end_cushion": {"length": 0.02, "damping": 2.0e5},
    "sensor_offset": {"offset": 1.0e5},
    "sensor_gain": {"gain_error": 0.05},
    "sensor_lag": {"time_constant": 0.02},
    # not in the library
    "friction_band": {"force": 1500.0, "start": 0.15, "end": 0.22},
    "threshold_leak": {"coefficient": 2.0e-11, "threshold": 60e5},
    "position_load": {"rate": 4.0e4, "start": 0.1},
}

NOT_IN_LIBRARY = ("friction_band", "threshold_leak", "position_load")

#: (low, high, signed): the span hidden values are drawn from
RANGES: dict[str, dict[str, tuple[float, float, bool]]] = {
    "coulomb_friction": {"coulomb_force": (150.0, 900.0, False)},
    "viscous_friction": {"coefficient": (3e3, 2e4, False)},
    "stribeck_friction": {"coulomb_force": (100.0, 400.0, False),
                          "static_force": (600.0, 1500.0, False),
                          "stribeck_velocity": (0.005, 0.03, False)},
    "lugre_friction": {"coulomb_force": (100.0, 400.0, False),
                       "static_force": (600.0, 1500.0, False),
                       "viscous_coefficient": (700.0, 3000.0, False)},
    "seal_pressure_friction": {"base_force": (50.0, 300.0, False),
                               "pressure_coefficient": (5e-5, 3e-4, False)},
    "internal_leakage": {"coefficient": (5e-13, 5e-12, False)},
    "external_leakage": {"coefficient_a": (5e-13, 5e-12, False)},
    "pump_volumetric_efficiency": {"efficiency_at_rated": (0.8, 0.95, False)},
    "valve_time_constant": {"time_constant": (0.01, 0.08, False)},
    "valve_dead_time": {"dead_time": (0.02, 0.15, False)},
    "valve_overlap": {"overlap": (1.3, 4.0, False)},
    "entrained_air": {"air_fraction": (0.005, 0.05, False)},
    "telescopic_coupling": {"contact_position": (0.0, 0.05, False),
                            "return_conductance": (4e-8, 8e-8, False)},
    "end_cushion": {"damping": (5e4, 5e5, False)},
    "sensor_offset": {"offset": (0.3e5, 2e5, True)},
    "sensor_gain": {"gain_error": (0.02, 0.08, True)},
    "sensor_lag": {"time_constant": (0.005, 0.05, False)},
    "friction_band": {"force": (1000.0, 2000.0, False), "start": (0.10, 0.20, False)},
    "threshold_leak": {"coefficient": (1e-11, 4e-11, False), "threshold": (40e5, 120e5, False)},
    "position_load": {"rate": (2e4, 6e4, False), "start": (0.05, 0.2, False)},
}

#: the telescopic cylinder's stage geometry is drawn too (largest, middle, smallest area;
#: three strokes), so the coupling is not at the library's default geometry
_TELE_AREAS = ((7.0e-3, 1.1e-2), (2.2e-3, 3.5e-3), (1.2e-3, 2.0e-3))
_TELE_STROKES = (0.08, 0.16)


def effect_names() -> list[str]:
    return sorted(DEFAULTS)


def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    if lo > 0.0 and hi / lo > 5.0:
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    return float(rng.uniform(lo, hi))


def draw(effect: str, rng: np.random.Generator, geometry: bool = True) -> dict[str, Any]:
    """Random hidden parameters of ``effect`` (the drawn ones; the rest are the defaults),
    each at least 15 % away from the library's default."""
    if effect not in DEFAULTS:
        raise KeyError(f"unknown hidden effect {effect!r}; known: {', '.join(effect_names())}")
    out: dict[str, Any] = {}
    for name, (lo, hi, signed) in RANGES.get(effect, {}).items():
        default = DEFAULTS[effect][name]
        for _ in range(100):
            value = _uniform(rng, lo, hi)
            if signed and rng.random() < 0.5:
                value = -value
            if abs(value - default) > 0.15 * max(abs(default), 1e-30):
                break
        out[name] = value
    if effect == "friction_band":
        out["end"] = out["start"] + float(rng.uniform(0.05, 0.1))
    if effect == "telescopic_coupling" and geometry:
        out["stage_areas"] = tuple(float(rng.uniform(lo, hi)) for lo, hi in _TELE_AREAS)
        out["stage_strokes"] = tuple(float(rng.uniform(*_TELE_STROKES)) for _ in range(3))
    return out


def full_params(effect: str, given: dict[str, Any]) -> dict[str, Any]:
    unknown = set(given) - set(DEFAULTS[effect])
    if unknown:
        raise KeyError(f"{effect}: unknown parameter(s) {', '.join(sorted(unknown))}; known: "
                       f"{', '.join(DEFAULTS[effect])}")
    return {**DEFAULTS[effect], **given}


def parameter_vector(spec: RigSpec, hidden: dict[str, dict[str, Any]], *,
                     base_air: float = 2e-4) -> np.ndarray:
    """The laws' coefficients for ``spec`` with the ``hidden`` effects switched on.

    ``base_air``: free air fraction at 1 atm in every volume (the oil of a real rig is never
    free of it). The config's own enabled effects (coulomb_friction in thesis_ident) are on;
    a hidden effect of the same name replaces the config's values.
    """
    k = np.zeros(P.N_K)
    k[P.K_AA], k[P.K_AB], k[P.K_S] = spec.area_a, spec.area_b, spec.stroke
    k[P.K_V0A], k[P.K_V0B], k[P.K_M] = spec.dead_volume_a, spec.dead_volume_b, spec.mass
    k[P.K_FCONST] = spec.load_force - spec.mass * P.G * math.sin(math.radians(spec.angle))
    k[P.K_BE], k[P.K_PTANK], k[P.K_PVAP] = spec.bulk_modulus, spec.tank_pressure, 2.0e3
    k[P.K_CV], k[P.K_UMAX], k[P.K_TAU_SPOOL] = (spec.flow_coefficient, spec.max_command,
                                                spec.spool_time_constant)
    k[P.K_DPT] = 5.0e3
    k[P.K_QP], k[P.K_PRELIEF], k[P.K_GRELIEF] = (spec.pump_flow, spec.relief_pressure,
                                                 spec.relief_gradient)
    k[P.K_TSTART], k[P.K_TRAMP] = spec.pump_start, spec.pump_ramp
    k[P.K_XAIR_BASE] = k[P.K_XAIR_CH] = base_air
    k[P.K_PAIR0] = P_ATM
    k[P.K_VBR], k[P.K_VEPS] = 2.0e-3, 1.0e-3
    k[P.K_STOP_K], k[P.K_STOP_C] = 2.0e9, 2.0e5
    k[P.K_TAU_SENS] = 5.0e-4  # transducer response (HDA 4000 data sheet: <= 0.5 ms)
    k[P.K_VH_P], k[P.K_VH_A], k[P.K_VH_B] = spec.hose_p.volume, spec.hose_a.volume, \
        spec.hose_b.volume
    k[P.K_LG_VS] = k[P.K_TC_VR] = 1.0  # unused unless switched on (avoid 0-division)
    effects = {**spec.enabled}
    for name, params in hidden.items():
        effects[name] = params
    for name, given in effects.items():
        if name not in DEFAULTS:
            raise KeyError(f"the truth generator has no effect {name!r}; it has: "
                           f"{', '.join(effect_names())}")
        _apply(k, name, full_params(name, dict(given)), spec)
    return k


def _apply(k: np.ndarray, name: str, p: dict[str, Any], spec: RigSpec) -> None:
    if name == "coulomb_friction":
        k[P.K_FC] = p["coulomb_force"]
        k[P.K_FS] = max(p["static_force"], p["coulomb_force"])
    elif name == "viscous_friction":
        k[P.K_B] += p["coefficient"]
    elif name == "stribeck_friction":
        k[P.K_STR_FC], k[P.K_STR_FS], k[P.K_STR_VS] = (p["coulomb_force"], p["static_force"],
                                                       p["stribeck_velocity"])
        k[P.K_B] += p["viscous_coefficient"]
    elif name == "lugre_friction":
        k[P.K_LG_ON] = 1.0
        k[P.K_LG_FC], k[P.K_LG_FS], k[P.K_LG_VS] = (p["coulomb_force"], p["static_force"],
                                                    p["stribeck_velocity"])
        k[P.K_LG_S0], k[P.K_LG_S1], k[P.K_LG_S2] = (p["bristle_stiffness"],
                                                    p["bristle_damping"],
                                                    p["viscous_coefficient"])
    elif name == "seal_pressure_friction":
        k[P.K_SEAL_F0], k[P.K_SEAL_KP] = p["base_force"], p["pressure_coefficient"]
    elif name == "internal_leakage":
        k[P.K_LEAK_I] = p["coefficient"] * p["reference_viscosity"] / spec.kinematic_viscosity
    elif name == "external_leakage":
        k[P.K_LEAK_A], k[P.K_LEAK_B] = p["coefficient_a"], p["coefficient_b"]
    elif name == "pump_volumetric_efficiency":
        k[P.K_KSLIP] = (1.0 - p["efficiency_at_rated"]) * spec.pump_flow / p["rated_pressure"]
    elif name == "valve_time_constant":
        k[P.K_TAU_SPOOL] = p["time_constant"]
    elif name == "valve_dead_time":
        k[P.K_TDEAD] = p["dead_time"]
    elif name == "valve_overlap":
        k[P.K_OVERLAP] = p["overlap"]
    elif name == "entrained_air":
        k[P.K_XAIR_CH] = p["air_fraction"]
        k[P.K_PAIR0] = p["reference_pressure"]
    elif name == "telescopic_coupling":
        areas, strokes = list(p["stage_areas"]), list(p["stage_strokes"])
        if len(areas) != 3 or len(strokes) != 3:
            raise ValueError("telescopic_coupling: the generator handles three stages")
        order = sorted(range(3), key=lambda i: areas[i])  # pushed in smallest first
        ends = np.cumsum([strokes[i] for i in order])
        k[P.K_TC_ON] = 1.0
        k[P.K_TC_X0], k[P.K_TC_KR] = p["contact_position"], p["return_conductance"]
        k[P.K_TC_PB], k[P.K_TC_SEAL] = p["back_pressure"], p["seal_force"]
        k[P.K_TC_VR] = p["regularisation_velocity"]
        k[P.K_TC_A1], k[P.K_TC_A2], k[P.K_TC_A3] = (areas[i] for i in order)
        k[P.K_TC_E1], k[P.K_TC_E2], k[P.K_TC_E3] = ends
        # its chamber: 0.1 L dead volume plus a 1 m, 12 mm return hose
        k[P.K_TC_V0] = 1.0e-4 + math.pi * 0.012**2 / 4.0
    elif name == "end_cushion":
        k[P.K_CU_L], k[P.K_CU_B] = p["length"], p["damping"]
    elif name == "sensor_lag":
        k[P.K_TAU_LAG] = p["time_constant"]
    elif name in ("sensor_offset", "sensor_gain"):
        pass  # applied to the reading by the logger
    elif name == "friction_band":
        k[P.K_BAND_F], k[P.K_BAND_X0], k[P.K_BAND_X1] = p["force"], p["start"], p["end"]
    elif name == "threshold_leak":
        k[P.K_TLEAK_K], k[P.K_TLEAK_P] = p["coefficient"], p["threshold"]
    elif name == "position_load":
        k[P.K_PLOAD_K], k[P.K_PLOAD_X0] = p["rate"], p["start"]
    else:  # pragma: no cover - DEFAULTS and _apply list the same names
        raise KeyError(name)


def reading_transform(hidden: dict[str, dict[str, Any]]) -> tuple[float, float]:
    """(gain error, offset [Pa]) of the P1 transducer from the hidden sensor effects."""
    gain = full_params("sensor_gain", hidden["sensor_gain"])["gain_error"] \
        if "sensor_gain" in hidden else 0.0
    offset = full_params("sensor_offset", hidden["sensor_offset"])["offset"] \
        if "sensor_offset" in hidden else 0.0
    return gain, offset
