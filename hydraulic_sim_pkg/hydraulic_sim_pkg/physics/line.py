"""Transmission lines: the couplings between components (TLM), with fractional delays and
laminar wall friction.

Hydraulic hose, lossless core (Krus, Jansson and Palmberg; Hopsan ``HydraulicTLMlossless``)::

    a   = sqrt(Be_eff / rho)                speed of sound [m/s]
    Zc  = rho * a / A_line                  characteristic impedance [Pa s/m^3]
    T   = L / a                             transit time [s]
    c1(t) = w2(t - T),  w2 = p2 - Zc * q2,  p1 = c1 - Zc * q1    (q positive into the component)

and the same with 1 and 2 exchanged. A port sees, for the whole exchange step ``k``, the wave
its far end sent ``T`` earlier; each direction of a line is a :data:`half line` (a delay ring,
a fractional-delay section and a wall-friction section), stepped by the compiled kernels
:func:`half_arrive` / :func:`half_push`. The in-process loops (``sim.runner``,
``sim.compiled``) and the ROS nodes (``nodes.lockstep``) call the same two kernels, so every
loop runs the same line.

**Fractional delay.** ``T/h = n + alpha`` with ``n = floor(T/h) >= 1`` whole exchange steps
in the ring and ``0 <= alpha < 1``. The far-end wave is interpolated linearly between the two
ring entries around ``T/h``:

    c(k) = (1 - alpha) * w(k - n) + alpha * w(k - n - 1)

Its group delay at low frequency is exactly ``n + alpha`` steps, so the line holds
``A_line * L`` of oil (capacitance ``T / Zc``) and has its own inertance: the quasi-static
behaviour is that of the real hose, where rounding to ``round(T/h)`` steps changed both by
up to half a step (the 1.5 m hoses of the thesis configs are 1.46 ms long: at h = 1 ms
rounding made them 1 ms, a third less oil). The price is at high frequency: the interpolator
``(1 - alpha) + alpha z^-1`` has ``|H| = sqrt(1 - 2 alpha (1 - alpha) (1 - cos wh)) <= 1``, a
numerical damping of the line's ringing (largest at alpha = 1/2 and near the Nyquist
frequency) and a phase delay that departs from ``alpha`` above about ``w h ~ 1``
(dispersion: the higher line modes come out slightly late). It never adds energy (a convex
combination of two waves). A hose shorter than one exchange step (``T < h``) is still
lengthened to one step (``alpha = 0``): it then holds ``A_line * a * h`` of oil instead of
``A_line * L`` (capacitance ``h / Zc``); :meth:`Line.summary` reports it.

**Laminar wall friction** (optional, the ``line_friction`` effect; after Krus, Jansson and
Palmberg, "Fast pipeline models for simulation of hydraulic systems", ASME J. Dyn. Syst. Meas.
Control 116 (1994), whose distributed-friction TLM is Hopsan's ``HydraulicHose``). Two parts:

1. Steady laminar resistance (Hagen-Poiseuille), ``R = f_R * 128 mu L / (pi d^4)``, as
   ``R/2`` in series at each end of the lossless core: the port sees the impedance
   ``Zc + R/2`` and sends the wave ``w = p - (Zc - R/2) q``. In steady flow the pressure drop
   is exactly ``p1 - p2 = R Q``; a quarter-wave mode (a line from a stiff volume to a closed
   end) decays at ``sigma = R / (2 rho L / A_line) = 16 f_R nu / d^2`` (the telegraph line
   with resistance R per length), as ``R/(2 Zc)`` per pass.
2. Frequency-dependent friction: at the line's frequencies the viscous boundary layer is
   thinner than the bore (``omega r^2 / nu >> 1``), the wall shear larger than the steady
   one, and the waves are attenuated more (roughly as ``sqrt(omega nu / 2) / r`` per
   second). The exact laminar propagation constant (Brown, "The transient response of fluid
   lines", J. Basic Eng. 84 (1962); D'Souza and Oldenburger (1964))::

       Gamma(s) = (s / a) / sqrt(1 - 2 I1(k) / (k I0(k))),    k = r sqrt(s / nu)

   and so the decay of the line's first (quarter-wave) mode: the root ``s1 = -sigma1 + j w``
   of ``cosh(Gamma(s) L) = 0`` (a line from a stiff volume to a closed end), which loses
   ``sigma1 T`` [Np] per pass. Each arriving wave goes through Krus' first-order lead-lag
   ``H(s) = (1 + s/W2) / (1 + s/W1)`` with ``W1 = 1 / (kappa T)``, ``kappa = 1.25`` (Krus et
   al.): gain 1 in steady state (the steady drop stays ``R Q``), falling to ``W1/W2`` at high
   frequency. ``W2`` is set so that at the quarter-wave frequency ``omega_1 = pi / (2 T)``
   the filter takes ``f_F * (sigma1 T - R_lam / (2 Zc))``, the part of the laminar mode
   damping that the steady resistance does not already give, less what the linear
   interpolation of the
   fractional delay already takes there (at coarse steps the interpolation alone may damp
   more than the wall: then the filter is off). It is discretised with Tustin's rule prewarped
   at ``omega_1`` (so its gain there is exact; ``|H| <= 1`` at every frequency, so it is
   passive), and its low-frequency group delay is taken off the ring delay, so the hose
   keeps its capacitance. ``f_R`` (``resistance_factor``) and ``f_F``
   (``frequency_factor``) are the effect's parameters; 1 and 1 are laminar flow in a smooth
   hose.

   What it does not do: the attenuation is matched at ``omega_1`` only (the lead-lag is
   first order, the exact one grows as ``sqrt(omega)``); the phase of the lead-lag is less
   than the laminar line's dispersion; turbulent friction (Re > 2300) is not modelled; a line
   closed at both ends is damped by part 2 only (its end resistances carry no flow).

Mechanical rod link: the same law for force and velocity, with ``Zc = A_rod * sqrt(E * rho)``
(a steel rod as an elastic wave guide) and ``T = L / sqrt(E / rho)``; lengthened to ``h`` when
shorter, which makes the link's stiffness ``Zc / h``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from . import kernels as K
from .component import Port

# half-line parameter row (one table row per direction; the kernels take the table and the
# row index, not a row view, which numba would refcount on every call): ring delay n, the
# ring's index mask (its length is the power of two >= n, so a slot is ``k & mask``, not a
# division), fractional-delay section (b0, b1, a1), friction section (b0, b1, a1); each
# section is y = b0 x + b1 x_prev - a1 y_prev, skipped when it is the identity (b0 = 1,
# b1 = a1 = 0: the same number); the fractional delay's a1 is always 0 (``1 - alpha``,
# ``alpha``, 0), so :func:`half_arrive` steps it as the FIR y = b0 x + b1 x_prev (the same
# number: a1 y_prev is a zero; two loads, a product, a difference and a store fewer per
# half line and step) and leaves its y_prev slot unused; which sections are on: ``H_ON``
# (``ON_DELAY + ON_FRICTION``, set by :meth:`Line.half_params`), one test per step instead
# of three per section
H_N, H_MASK, H_B0D, H_B1D, H_A1D, H_B0F, H_B1F, H_A1F, H_ON = range(9)
N_HPAR = 9
ON_DELAY, ON_FRICTION = 1.0, 2.0
# half-line state row: delay-section (x_prev, y_prev), friction-section (x_prev, y_prev),
# then the ring of the far end's outgoing waves (the wave of step j in slot j & mask, read
# at step j + n)
S_XD, S_YD, S_XF, S_YF = range(4)
S_RING = 4
KAPPA = 1.25  # Krus et al.: corner of the friction filter, W1 = 1 / (KAPPA T)


def ring_length(n: int) -> int:
    """The ring's length for a delay of ``n`` steps: the power of two >= n."""
    return 1 << max(0, int(n) - 1).bit_length()


def half_arrive(st: np.ndarray, par: np.ndarray, i: int, k: int) -> float:
    """The wave that reaches the end of half line ``i`` (row ``i`` of ``st``/``par``) during
    step ``k``: the far end's wave of step ``k - n``, interpolated with the one before it,
    through the wall-friction filter. Call once per step."""
    d = st[i, S_RING + ((k - int(par[i, H_N])) & int(par[i, H_MASK]))]
    on = par[i, H_ON]
    if on == 0.0:  # whole steps, no friction: the ring's wave itself
        return d
    y = d
    if on != ON_FRICTION:  # the fractional delay: an FIR section (its a1 is 0, no y_prev)
        y = par[i, H_B0D] * d + par[i, H_B1D] * st[i, S_XD]
        st[i, S_XD] = d
    c = y
    if on != ON_DELAY:  # the wall friction
        c = par[i, H_B0F] * y + par[i, H_B1F] * st[i, S_XF] - par[i, H_A1F] * st[i, S_YF]
        st[i, S_XF] = y
        st[i, S_YF] = c
    return c


def half_push(st: np.ndarray, par: np.ndarray, i: int, k: int, wave: float) -> None:
    """Store in half line ``i`` the far end's outgoing wave of step ``k`` (``w = e - zs f``
    at that end); it arrives at step ``k + n``."""
    st[i, S_RING + (k & int(par[i, H_MASK]))] = wave


def line_arrive(st: np.ndarray, par: np.ndarray, k: int) -> tuple[float, float]:
    """Both ends of one line (rows 0: towards end a, 1: towards end b) at step ``k``."""
    return half_arrive(st, par, 0, k), half_arrive(st, par, 1, k)


def line_push(st: np.ndarray, par: np.ndarray, k: int, e_a: float, f_a: float, e_b: float,
              f_b: float, zs: float) -> None:
    """The waves both ends send at the end of step ``k`` (to a from b, to b from a)."""
    half_push(st, par, 0, k, e_b - zs * f_b)
    half_push(st, par, 1, k, e_a - zs * f_a)


if K.JIT:
    half_arrive = K.jit(half_arrive)
    half_push = K.jit(half_push)
    line_arrive = K.jit(line_arrive)
    line_push = K.jit(line_push)


@dataclass
class Line:
    """A TLM line between two ports.

    ``zc`` is the impedance a port sees, ``zs`` the one its outgoing wave is formed with
    (equal for a lossless line; ``Zc -+ R/2`` with wall friction); ``delay_steps`` the whole
    steps in the ring (the lookahead a graph node has), ``frac`` the interpolated part.
    """

    name: str
    zc: float
    delay_steps: int
    physical_delay: float
    frac: float = 0.0
    zs: float = 0.0
    friction: tuple[float, float, float] = (1.0, 0.0, 0.0)  # b0, b1, a1 of the wall filter
    resistance: float = 0.0  # steady resistance R [Pa s/m^3]
    exchange_step: float = 0.0
    notes: list[str] = field(default_factory=list)
    volume: float = 0.0  # oil the hose holds, A_line * L [m^3] (0: a rod link)

    def __post_init__(self) -> None:
        if not (self.zc > 0.0 and math.isfinite(self.zc)):
            raise ValueError(f"line {self.name}: characteristic impedance must be > 0")
        if self.delay_steps < 1:
            raise ValueError(f"line {self.name}: delay must be at least one exchange step")
        if not 0.0 <= self.frac < 1.0:
            raise ValueError(f"line {self.name}: fractional delay {self.frac} not in [0, 1)")
        if self.zs == 0.0:
            self.zs = self.zc
        if not 0.0 < self.zs <= self.zc:
            raise ValueError(f"line {self.name}: send impedance {self.zs} not in (0, Zc]")

    @property
    def delay(self) -> float:
        """The line's delay [exchange steps] at low frequency (ring, interpolation, filter)."""
        return self.delay_steps + self.frac + _group_delay(*self.friction)

    def attach(self, end_a: Port, end_b: Port, initial_effort: float) -> None:
        """Set both ends' impedance and a quiescent initial state (e = p0, f = 0)."""
        for port in (end_a, end_b):
            port.zc = self.zc
            port.c = initial_effort
            port.e = initial_effort
            port.f = 0.0
            port.connected = True
            port.line_volume = self.volume

    def half_params(self) -> np.ndarray:
        """The parameters of one direction, as a one-row table (both directions alike)."""
        b0, b1, a1 = self.friction
        mask = ring_length(self.delay_steps) - 1
        on = ((ON_DELAY if self.frac != 0.0 else 0.0)
              + (ON_FRICTION if (b0, b1, a1) != (1.0, 0.0, 0.0) else 0.0))
        return np.array([[self.delay_steps, mask, 1.0 - self.frac, self.frac, 0.0, b0, b1,
                          a1, on]])

    def half_state(self, wave: float) -> np.ndarray:
        """A quiescent one-row state table of one direction: every stored wave ``wave``."""
        return np.full((1, S_RING + ring_length(self.delay_steps)), wave, dtype=float)

    def state(self, wave_to_a: float, wave_to_b: float) -> tuple[np.ndarray, np.ndarray]:
        """(state, params) tables of both directions, rows 0: towards a, 1: towards b."""
        st = np.vstack([self.half_state(wave_to_a), self.half_state(wave_to_b)])
        par = np.vstack([self.half_params(), self.half_params()])
        return st, par

    def summary(self) -> str:
        h = self.exchange_step
        text = (f"{self.name}: T = {self.physical_delay * 1e3:.4g} ms, delay "
                f"{self.delay:.4g} steps" + (f" of {h * 1e3:g} ms" if h else ""))
        if self.resistance:
            text += f", R = {self.resistance:.3g} Pa s/m^3"
        return "; ".join([text, *self.notes])


def _group_delay(b0: float, b1: float, a1: float) -> float:
    """Low-frequency group delay [steps] of ``(b0 + b1 z^-1) / (1 + a1 z^-1)``."""
    return b1 / (b0 + b1) - a1 / (1.0 + a1)


def _split_delay(name: str, t_phys: float, exchange_step: float, fractional: bool,
                 extra: float = 0.0) -> tuple[int, float, list[str]]:
    """(whole steps n >= 1, fraction) for a delay of ``t_phys`` of which ``extra`` steps are
    taken by a filter; a note when the line had to be lengthened."""
    d = t_phys / exchange_step - extra
    notes = []
    if d < 1.0:
        notes.append(f"lengthened from {t_phys / exchange_step + 0.0:.3g} to {1.0 + extra:.3g} "
                     f"exchange steps (shorter than one step)")
        return 1, 0.0, notes
    if not fractional:
        return max(1, round(d)), 0.0, notes
    n = math.floor(d)
    frac = d - n
    if frac >= 1.0 - 1e-12:
        n, frac = n + 1, 0.0
    return n, frac, notes


def laminar_attenuation(omega: float, length: float, radius: float, nu: float,
                        a: float) -> complex:
    """``Gamma(j omega) * L`` of a laminar line (Brown 1962): real part the attenuation per
    pass [Np], imaginary part the phase [rad]."""
    from scipy.special import ive  # lazy: only friction lines need it

    s = 1j * omega
    k = radius * np.sqrt(s / nu)
    ratio = ive(1, k) / ive(0, k)  # I1/I0, exponentially scaled alike
    return complex((s / a) / np.sqrt(1.0 - 2.0 * ratio / k) * length)


@functools.lru_cache(maxsize=256)
def quarter_wave_mode(length: float, radius: float, nu: float, a: float) -> complex:
    """The first mode ``s1 = -sigma + j omega`` [1/s] of a laminar line from a stiff volume
    to a closed end: the root of ``cosh(Gamma(s) L) = 0`` next to ``j pi a / (2 L)``
    (complex Newton iteration on ``Gamma(s) L = j pi / 2``). Kept per line (a pure
    function of the four; a fit rebuilds the rig for every point with the same hoses)."""
    s = 0.5j * math.pi * a / length
    for _ in range(30):
        f = laminar_attenuation(s / 1j, length, radius, nu, a) - 0.5j * math.pi
        ds = 1e-7 * abs(s)
        slope = (laminar_attenuation((s + ds) / 1j, length, radius, nu, a)
                 - laminar_attenuation(s / 1j, length, radius, nu, a)) / ds
        step = f / slope
        s -= step
        if abs(step) < 1e-10 * abs(s):
            break
    return s


def interpolation_attenuation(frac: float, omega: float, h: float) -> float:
    """Attenuation [Np] of the linear interpolator ``(1 - frac) + frac z^-1`` at ``omega``."""
    gain2 = 1.0 - 2.0 * frac * (1.0 - frac) * (1.0 - math.cos(omega * h))
    return -0.5 * math.log(gain2)


def friction_filter(zc: float, r_lam: float, frequency_factor: float, t_line: float,
                    h: float, length: float, radius: float, nu: float, a: float,
                    frac: float = 0.0) -> tuple[tuple[float, float, float], float]:
    """The wall-friction lead-lag (module docstring, part 2): its (b0, b1, a1), and the delay
    [exchange steps] the ring and the interpolation must have for the first mode to ring at
    the laminar line's frequency. ``frac``: the interpolation's fraction (its attenuation at
    the mode frequency is taken off the filter's)."""
    omega0 = math.pi / (2.0 * t_line)
    s1 = quarter_wave_mode(length, radius, nu, a)
    steady = 0.5 * math.log((zc + r_lam / 2.0) / (zc - r_lam / 2.0))  # per pass [Np]
    excess = max(0.0, -s1.real * t_line - steady)
    omega_t = omega0 + frequency_factor * (s1.imag - omega0)  # the mode to reproduce
    if t_line < h:  # lengthened to one step: its own quarter-wave frequency
        omega_t = math.pi / (2.0 * h)
    target = frequency_factor * excess - interpolation_attenuation(frac, omega_t, h)
    filt = (1.0, 0.0, 0.0)
    if target > 0.0:
        w1 = 1.0 / (KAPPA * max(t_line, h))
        x2 = (omega_t / w1) ** 2
        g2 = (math.exp(-2.0 * target) * (1.0 + x2) - 1.0) / x2  # |H(j w_t)| = exp(-target)
        w2 = w1 / math.sqrt(max(g2, 1e-6))
        kk = omega_t / math.tan(omega_t * h / 2.0)  # Tustin, prewarped at omega_t
        den = 1.0 + kk / w1
        filt = ((1.0 + kk / w2) / den, (1.0 - kk / w2) / den, (1.0 - kk / w1) / den)
    if t_line < h:
        return filt, 1.0
    z = complex(math.cos(omega_t * h), -math.sin(omega_t * h))  # z^-1 at omega_t
    lag = -math.atan2(((filt[0] + filt[1] * z) / (1.0 + filt[2] * z)).imag,
                      ((filt[0] + filt[1] * z) / (1.0 + filt[2] * z)).real)
    return filt, (0.5 * math.pi - lag) / (omega_t * h)


def hose(name: str, length: float, bore: float, density: float, bulk_modulus: float,
         exchange_step: float, *, fractional: bool = True, viscosity: float | None = None,
         resistance_factor: float = 1.0, frequency_factor: float = 1.0) -> Line:
    """A hydraulic hose of ``length`` [m] and inner diameter ``bore`` [m].

    ``viscosity`` (kinematic [m^2/s]) switches the wall friction on, scaled by
    ``resistance_factor`` (steady) and ``frequency_factor`` (frequency-dependent part);
    ``fractional=False`` rounds the delay to whole steps (the former line).
    """
    if length <= 0.0 or bore <= 0.0:
        raise ValueError(f"hose {name}: length and bore must be > 0 (got {length}, {bore})")
    a = math.sqrt(bulk_modulus / density)
    area = math.pi * bore * bore / 4.0
    zc = density * a / area
    t_phys = length / a
    h = exchange_step
    if viscosity is None:
        n, frac, notes = _split_delay(name, t_phys, h, fractional)
        return Line(name, zc, n, t_phys, frac, zc, exchange_step=h, notes=notes,
                    volume=area * length)
    r_lam = 128.0 * density * viscosity * length / (math.pi * bore ** 4)
    r = resistance_factor * r_lam
    if r / 2.0 >= 0.5 * zc:
        raise ValueError(f"hose {name}: steady resistance {r:.3g} Pa s/m^3 is not small "
                         f"against the line impedance {zc:.3g} (a capillary, not a hose)")
    frac = 0.0
    for _ in range(3):  # the filter's attenuation depends on the interpolation, and back
        filt, delay = friction_filter(zc, r_lam, frequency_factor, t_phys, h, length,
                                      bore / 2.0, viscosity, a, frac)
        n, frac, notes = _split_delay(name, t_phys, h, fractional, t_phys / h - delay)
    volume = (n + frac + _group_delay(*filt)) * h / t_phys
    if abs(volume - 1.0) > 1e-3:
        notes = [*notes, f"holds {volume:.4g} times the hose's oil at low frequency (the "
                 "friction filter's delay)"]
    return Line(name, zc + r / 2.0, n, t_phys, frac, zc - r / 2.0, filt, r, h, notes,
                volume=area * length)


def rod_link(name: str, length: float, diameter: float, exchange_step: float,
             youngs_modulus: float = 210e9, density: float = 7850.0, *,
             fractional: bool = True) -> Line:
    """A steel rod as a mechanical TLM link."""
    if length <= 0.0 or diameter <= 0.0:
        raise ValueError(f"rod {name}: length and diameter must be > 0")
    area = math.pi * diameter * diameter / 4.0
    zc = area * math.sqrt(youngs_modulus * density)
    t_phys = length / math.sqrt(youngs_modulus / density)
    n, frac, notes = _split_delay(name, t_phys, exchange_step, fractional)
    return Line(name, zc, n, t_phys, frac, zc, exchange_step=exchange_step, notes=notes)
