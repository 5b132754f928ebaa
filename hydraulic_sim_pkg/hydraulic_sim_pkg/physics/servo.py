"""Valve-controlled cylinder with mechanical lever feedback (seed 002, Table I).

Equations (seed 002, eq. 1-4), SI units throughout:

    Q  = Kq x1 - KL pL                                   (1) valve flow, linearised
    Q  = A dy/dt + V0/(2 beta) dpL/dt + Km pL            (2) cylinder continuity
    A pL = m d2y/dt2 + B dy/dt + Ff                      (3) piston and load (Newton)
    x1 = b/(a+b) x - a/(a+b) y                           (4) lever: input x, feedback y

Q load flow [m^3/s], x1 spool opening [m], pL load pressure [Pa], y piston position [m],
x lever input [m]; Kq flow gain [m^2/s], KL flow-pressure coefficient and Km total leakage
coefficient [m^3/(Pa s)], V0 total volume of the two chambers [m^3], beta bulk modulus [Pa],
A piston area [m^2], m moving mass [kg], B viscous damping [N s/m], Ff load force [N].
Eq. (5)-(6) of the seed are the Laplace form of the same four equations.

State space, with C_h = V0/(2 beta) [m^3/Pa] and Kc = KL + Km::

    state  s = [y, v, pL]          inputs u = [x, Ff]
    dy/dt  = v
    dv/dt  = (A pL - B v - Ff) / m
    dpL/dt = (Kq (b x - a y)/(a+b) - A v - Kc pL) / C_h
    outputs  [y, v, pL, Q, x1],  Q = Kq x1 - KL pL

Closed-loop characteristic polynomial (cubic)::

    m C_h s^3 + (B C_h + m Kc) s^2 + (A^2 + B Kc) s + A Kq a/(a+b) = 0

With Table I this has a real pole at -23.4 1/s, near the loop gain Kv = Kq a/((a+b) A) =
23.1 1/s, and a pair at omega_n = 60.3 rad/s, zeta = 0.27 (-16.4 +- 58.0j), near the
hydraulic frequency. The pair decays a little more slowly, but its residue in y is small:
the step response is nearly first order, with 0.6 % overshoot and a 2 % settling time of
0.166 s.

Friction Ff. The seed's eq. (3) and (6) use Ff as a load force on the piston ("coulomb
friction ... neglected"), so the default model (``friction="load"``) is linear: Ff is a
constant force applied with the step, opposing positive motion. It shifts the final position
by the droop derived from the steady state (v = 0, dpL/dt = 0): A pL = Ff and
Kq x1 = Kc pL, so

    y_final = (b/a) x_step - (a+b)/(a Kq) * Kc Ff / A

For comparison, ``friction="coulomb"`` treats Ff as Coulomb friction opposing the motion,
regularised as ``Ff tanh(v / coulomb_velocity)`` and integrated with ``solve_ivp`` (LSODA,
rtol 1e-10). Its friction vanishes at rest, so it settles to (b/a) x_step; a true
(unregularised) Coulomb friction would instead stop the piston anywhere within
+-(a+b)/(a Kq) Kc Ff / A of that, the same size as the linear droop.

Table I's omega_n = 26.9 rad/s and xi = 1.05 are kept as reported values
(``paper_omega_n``, ``paper_xi``); the model does not use them. The paper gives no formula
for them, and none of the usual reduced-order ones (hydraulic natural frequency
sqrt(2 beta A^2/(V0 m)) = 60.7 rad/s, or 4 beta for Merritt's V_t = 85.8 rad/s, with
damping 0.3-0.54) gives them; xi > 1 would also rule out the oscillation the paper shows.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import ConfigError
from .params import ParamSet, nonneg, param, positive

FrictionModel = Literal["load", "coulomb"]

#: Seed 002, Fig. 4 and 5: the settling ("response") times the paper reports [s].
PAPER_SETTLING_TIMES: dict[str, float] = {"table_1": 0.45, "v0_0.00191": 0.32, "kq_0.1054": 0.36}


@dataclass(frozen=True)
class ServoParams(ParamSet):
    """Table I of seed 002, plus the step input and the integration settings."""

    section = "servo"
    lever_a: float = positive(0.5, "m", "lever arm a, on the piston-feedback side (eq. 4)")
    lever_b: float = positive(0.5, "m", "lever arm b, on the input side (eq. 4)")
    flow_gain: float = positive(0.124, "m^2/s", "valve flow gain Kq near the operating point")
    flow_pressure_coefficient: float = nonneg(2.04e-11, "m^3/(Pa s)",
                                              "valve flow-pressure coefficient KL")
    leakage_coefficient: float = nonneg(1.495e-11, "m^3/(Pa s)",
                                        "total leakage coefficient Km of the cylinder")
    total_volume: float = positive(0.00273, "m^3", "total volume V0 of the two chambers")
    bulk_modulus: float = positive(1.4e9, "Pa", "effective bulk modulus beta of the oil")
    viscous_damping: float = nonneg(40000.0, "N s/m", "viscous damping B of piston and load")
    mass: float = positive(2000.0, "kg", "total mass m of piston and load")
    area: float = positive(0.00268, "m^2", "effective piston area A")
    friction_force: float = nonneg(300.0, "N", "load force Ff on the piston (eq. 3)")
    x_step: float = param(0.01, "m", "amplitude of the step in the lever input x at t = 0")
    duration: float = positive(1.0, "s", "simulated time")
    time_step: float = positive(1e-4, "s", "output sample interval of the simulation")
    coulomb_velocity: float = positive(1e-3, "m/s",
                                       "velocity scale of the tanh-regularised Coulomb friction")
    paper_omega_n: float = positive(26.9, "rad/s", "omega_n reported in Table I (not used)")
    paper_xi: float = positive(1.05, "1", "xi reported in Table I (not used)")

    @property
    def capacitance(self) -> float:
        """Hydraulic capacitance C_h = V0 / (2 beta) [m^3/Pa] (eq. 2)."""
        return self.total_volume / (2.0 * self.bulk_modulus)

    @property
    def total_flow_pressure_coefficient(self) -> float:
        """Kc = KL + Km [m^3/(Pa s)]."""
        return self.flow_pressure_coefficient + self.leakage_coefficient

    @property
    def feedback_gain(self) -> float:
        """a/(a+b): spool opening per metre of piston travel (eq. 4)."""
        return self.lever_a / (self.lever_a + self.lever_b)

    @property
    def input_gain(self) -> float:
        """b/(a+b): spool opening per metre of lever input (eq. 4)."""
        return self.lever_b / (self.lever_a + self.lever_b)


def params_from_config(raw: dict[str, Any], source: str) -> ServoParams:
    """ServoParams from a config's ``servo:`` mapping; a top-level ``duration`` fills it in."""
    section = raw.get("servo")
    if section is not None and not isinstance(section, dict):
        raise ConfigError(f"expected a mapping, got {type(section).__name__}", source=source,
                          key="servo")
    p = ServoParams.from_mapping(section, source=source, section="servo")
    if "duration" in raw and "duration" not in (section or {}):
        spec = ServoParams.specs()["duration"][0]
        duration = spec.check("duration", raw["duration"], source=source, key="duration")
        p = dataclasses.replace(p, duration=duration)
    return p


def state_space(p: ServoParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the linear model: state [y, v, pL], inputs [x, Ff],
    outputs [y, v, pL, Q, x1] (see the module docstring)."""
    ch, kc = p.capacitance, p.total_flow_pressure_coefficient
    kq, fa, fb = p.flow_gain, p.feedback_gain, p.input_gain
    a_mat = np.array([
        [0.0, 1.0, 0.0],
        [0.0, -p.viscous_damping / p.mass, p.area / p.mass],
        [-kq * fa / ch, -p.area / ch, -kc / ch],
    ])
    b_mat = np.array([
        [0.0, 0.0],
        [0.0, -1.0 / p.mass],
        [kq * fb / ch, 0.0],
    ])
    c_mat = np.array([
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [-kq * fa, 0.0, -p.flow_pressure_coefficient],
        [-fa, 0.0, 0.0],
    ])
    d_mat = np.array([
        [0.0, 0.0],
        [0.0, 0.0],
        [0.0, 0.0],
        [kq * fb, 0.0],
        [fb, 0.0],
    ])
    return a_mat, b_mat, c_mat, d_mat


def characteristic_polynomial(p: ServoParams) -> np.ndarray:
    """Coefficients, highest power first, of the closed-loop cubic (module docstring)."""
    ch, kc = p.capacitance, p.total_flow_pressure_coefficient
    m, b_v, area = p.mass, p.viscous_damping, p.area
    return np.array([m * ch, b_v * ch + m * kc, area**2 + b_v * kc,
                     area * p.flow_gain * p.feedback_gain])


def final_position(p: ServoParams, friction: FrictionModel = "load") -> float:
    """Steady-state y [m] of the step response: (b/a) x_step minus the load droop."""
    y = p.lever_b / p.lever_a * p.x_step
    if friction == "load":
        y -= p.total_flow_pressure_coefficient * p.friction_force / (
            p.area * p.flow_gain * p.feedback_gain)
    return y


def characteristics(p: ServoParams) -> dict[str, Any]:
    """Poles of the closed loop and what they mean.

    ``omega_n``/``zeta``: the complex pair of the cubic; ``real_pole`` [1/s]; ``dominant``
    names the one that decays more slowly (smaller |Re|; with Table I the pair, whose
    residue in y is however small). ``hydraulic_omega``/``hydraulic_zeta``: the
    second-order valve-cylinder-mass part alone (eq. 2-3, lever open), and
    ``reduced_omega``/``reduced_zeta`` its usual simplification sqrt(2 beta A^2/(V0 m)),
    Kc/(2A) sqrt(2 beta m/V0) + B/(2A) sqrt(V0/(2 beta m)); ``velocity_gain`` Kv [1/s].
    """
    coeffs = characteristic_polynomial(p)
    poles = np.roots(coeffs)
    complex_poles = poles[np.abs(poles.imag) > 1e-9 * np.abs(poles)]
    real_poles = poles[np.abs(poles.imag) <= 1e-9 * np.abs(poles)].real
    out: dict[str, Any] = {
        "polynomial": coeffs.tolist(),
        "poles": sorted(poles.tolist(), key=lambda z: (z.real, z.imag)),
        "velocity_gain": p.flow_gain * p.feedback_gain / p.area,
        "paper_omega_n": p.paper_omega_n,
        "paper_xi": p.paper_xi,
    }
    if complex_poles.size:
        pole = complex_poles[np.argmax(complex_poles.imag)]
        out["omega_n"] = float(abs(pole))
        out["zeta"] = float(-pole.real / abs(pole))
        out["pair"] = complex(pole)
    else:
        out["omega_n"] = out["zeta"] = math.nan
        out["pair"] = None
    out["real_pole"] = float(real_poles.max()) if real_poles.size else math.nan
    slow_pair = -complex_poles.real.max() if complex_poles.size else math.inf
    slow_real = -out["real_pole"] if real_poles.size else math.inf
    out["dominant"] = "real" if slow_real < slow_pair else "pair"

    ch, kc, m, b_v, area = (p.capacitance, p.total_flow_pressure_coefficient, p.mass,
                            p.viscous_damping, p.area)
    w_h = math.sqrt((area**2 + b_v * kc) / (m * ch))
    out["hydraulic_omega"] = w_h
    out["hydraulic_zeta"] = (b_v / m + kc / ch) / (2.0 * w_h)
    beta, v0 = p.bulk_modulus, p.total_volume
    out["reduced_omega"] = math.sqrt(2.0 * beta * area**2 / (v0 * m))
    out["reduced_zeta"] = (kc / (2 * area) * math.sqrt(2 * beta * m / v0)
                           + b_v / (2 * area) * math.sqrt(v0 / (2 * beta * m)))
    return out


def simulate(p: ServoParams, friction: FrictionModel = "load") -> dict[str, np.ndarray]:
    """Step response from rest: x = x_step and Ff applied at t = 0.

    ``"load"``: the linear model through ``scipy.signal.lsim`` (exact for a step input at the
    sample points). ``"coulomb"``: Ff tanh(v/coulomb_velocity) opposing motion, solve_ivp
    LSODA with rtol 1e-10. Returns t, y, v, pL, Q, x1 (SI).
    """
    # scipy here only: the module is imported for ``settling_time`` by the seed 004
    # testbed's metrics (``sim.hil``), and ``scipy.signal`` alone took ~1.2 s to import
    from scipy import integrate, signal

    n = round(p.duration / p.time_step)
    t = np.linspace(0.0, n * p.time_step, n + 1)
    a_mat, b_mat, c_mat, d_mat = state_space(p)
    if friction == "load":
        u = np.column_stack([np.full_like(t, p.x_step), np.full_like(t, p.friction_force)])
        _, out, _ = signal.lsim((a_mat, b_mat, c_mat, d_mat), u, t)
        out = np.atleast_2d(out)
    elif friction == "coulomb":
        b_in = b_mat[:, 0] * p.x_step
        f_col = b_mat[:, 1]

        def rhs(_t: float, s: np.ndarray) -> np.ndarray:
            ff = p.friction_force * math.tanh(s[1] / p.coulomb_velocity)
            return a_mat @ s + b_in + f_col * ff

        sol = integrate.solve_ivp(rhs, (0.0, float(t[-1])), np.zeros(3), method="LSODA",
                                  t_eval=t, rtol=1e-10, atol=[1e-12, 1e-12, 1e-3])
        if not sol.success:
            raise RuntimeError(f"servo simulation failed: {sol.message}")
        out = (c_mat @ sol.y + d_mat[:, :1] * p.x_step).T
    else:
        raise ValueError(f"friction must be 'load' or 'coulomb', got {friction!r}")
    return {"t": t, "y": out[:, 0], "v": out[:, 1], "pL": out[:, 2], "Q": out[:, 3],
            "x1": out[:, 4]}


def settling_time(t: np.ndarray, y: np.ndarray, band: float = 0.02,
                  final: float | None = None) -> float:
    """Time after which y stays within +-band*|final| of ``final`` (default: the last sample).

    The crossing into the band is interpolated linearly between samples, so the result does
    not jump by whole sample intervals. 0.0 if y never leaves the band.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    y_final = float(y[-1]) if final is None else float(final)
    tol = band * abs(y_final)
    excess = np.abs(y - y_final) - tol
    outside = np.flatnonzero(excess > 0.0)
    if outside.size == 0:
        return float(t[0])
    i = int(outside[-1])
    if i == len(t) - 1:
        return math.inf
    e0, e1 = excess[i], excess[i + 1]
    return float(t[i] + (t[i + 1] - t[i]) * e0 / (e0 - e1))


def report(p: ServoParams | None = None) -> dict[str, Any]:
    """Settling times (2 %) of Table I and of the paper's two variants, beside the paper's."""
    p = p or ServoParams()
    cases = {
        "table_1": p,
        "v0_0.00191": dataclasses.replace(p, total_volume=0.00191),
        "kq_0.1054": dataclasses.replace(p, flow_gain=0.1054),
    }
    rows: dict[str, dict[str, Any]] = {}
    for name, q in cases.items():
        ch = characteristics(q)
        res = simulate(q)
        coul = simulate(q, "coulomb")
        rows[name] = {
            "settling_time": settling_time(res["t"], res["y"]),
            "settling_time_coulomb": settling_time(coul["t"], coul["y"]),
            "paper_settling_time": PAPER_SETTLING_TIMES[name],
            "overshoot": float(res["y"].max() / res["y"][-1] - 1.0),
            "omega_n": ch["omega_n"],
            "zeta": ch["zeta"],
            "real_pole": ch["real_pole"],
        }
    base, v0, kq = (rows[k]["settling_time"] for k in cases)
    c_base, c_v0, c_kq = (rows[k]["settling_time_coulomb"] for k in cases)
    t1 = rows["table_1"]

    def trend(value: float, ref: float) -> str:
        return "faster" if value < ref else "slower"

    text = (
        f"Eq. (1)-(4) with Table I give a real pole at {t1['real_pole']:.1f} 1/s (near the "
        f"loop gain Kv = Kq a/((a+b)A)) and a pair at omega_n = {t1['omega_n']:.1f} rad/s, "
        f"zeta = {t1['zeta']:.2f} whose residue is small: the step is nearly first order "
        f"({100 * t1['overshoot']:.1f} % overshoot) and settles (2 %) in {base:.3f} s, not "
        f"the paper's 0.45 s. V0 = 0.00191 m^3 stiffens the oil column: {v0:.3f} s "
        f"({trend(v0, base)}; paper 0.32 s, faster). Kq = 0.1054 m^2/s lowers the loop gain "
        f"and the real pole: {kq:.3f} s ({trend(kq, base)}), where the paper reports 0.36 s, "
        f"faster. With Ff as tanh-regularised Coulomb friction instead of a constant load: "
        f"{c_base:.3f} / {c_v0:.3f} / {c_kq:.3f} s, still well under the paper's, still "
        f"{trend(c_kq, c_base)} for the lower Kq, and {trend(c_v0, c_base)} for the smaller "
        f"V0. Table I's omega_n = 26.9 rad/s and xi = 1.05 follow from no usual formula on "
        f"its own values, and xi > 1 would exclude the oscillation of Fig. 4."
    )
    return {"cases": rows, "characteristics": characteristics(p), "text": text}
