"""The lumped-parameter (LP) model of a hydraulic engine mount (DESIGN section 4.2).

Conventions (SI throughout): x(t) is the prescribed displacement of the mount top [m], positive in
compression; P1, P2 are the gauge pressures of the upper and lower chamber [Pa]; Qi, Qd the volume
flows through the inertia track and past the decoupler plate, positive from chamber 1 to chamber 2
[m^3/s]; xd the decoupler plate position [m] (0 = centred, free travel |xd| < gap); F the force the
mount transmits [N], positive in compression.

Equations implemented (x prescribed)::

    C1 dP1/dt = Ap dx/dt - Qi - Qd                 C2 dP2/dt = Qi + Qd
    P1 - P2   = Ii dQi/dt + (Ri1 + Ri2 |Qi|) Qi                           (inertia track)
    P1 - P2   = Id dQd/dt + (Rd1 + Rd2 |Qd| + Rinf) Qd + Pc,  dxd/dt = Qd / Ad   (decoupler)
    contact "stop":       Rinf = 0,  Pc = sign(xd) (E p/gap + c dp/dt) where the plate
                          penetrates its cage, p = |xd| - gap > 0, never pulling, smoothed over
                          the first 0.1 % of the gap (`_stop_pressure`); else Pc = 0.
                          c = 2 gamma sqrt(Id Ad E/gap)  (E in Pa, gamma the damping ratio)
    contact "resistance": Rinf = E |xd/gap|^gamma, Pc = 0            (E in N s/m^5)
    contact "spring":     Rinf = 0,  Pc = E (xd/gap)^gamma, gamma odd (E in Pa)
    F = Kr x + Br dx/dt + Ap P1                                                    |xd| >= gap
    F = Kr x + Br dx/dt + (Ap - Ad)(P1 - P2) + Ap P2 + Ad (Rd1 + Rd2 |Qd|) Qd      |xd| <  gap

The stop is the physical cage: a stiff spring-damper that acts only beyond the gap and never
pulls (no tension), so the plate meets the grid, the flow past it stops (Qd = Ad dxd/dt), and it
leaves as soon as P1 - P2 turns round. On the stop (Qd = sign(xd) Ad dp/dt),
    Id Ad p'' + (c + (Rd1 + Rd2 |Qd|) Ad) p' + (E/gap) p = sign(xd) (P1 - P2):
a plate of mass Id Ad [Pa s^2/m] on a spring E/gap [Pa/m], damped at the ratio gamma by the stop
(1: critical, no bounce). At rest on the stop the penetration is p/gap = |P1 - P2| / E;
`stop_defaults` gives the default constants. The "resistance" law is the paper's Eq. (12) as printed; it resists the
plate's return as much as its advance, so the plate sticks to and creeps beyond its cage.

Both readings of DESIGN 4.2 are used: Rinf takes |xd/gap| (non-negative on both sides) and the
free-plate force takes (Ap - Ad)(P1 - P2) (continuous in P, not counting P2 twice). Without a
decoupler Qd = 0 and F = Kr x + Br dx/dt + Ap P1.

The sum C1 P1 + C2 P2 - Ap x is conserved by the equations (its time derivative is zero). It fixes
the mean pressure level, which the periodic problem leaves free; this module sets it to zero
(mean gauge pressure level zero), so P2 = (Ap x - C1 P1) / C2 and the state is (P1, Qi[, Qd, xd]).

Cavitation (`cavitation`, a `core.cavitation.Cavitation`; None: the flag only): a gas-vapour bubble
in the upper chamber adds its compliance C_g(P1) to C1 and its released volume dV(P1) to the
invariant (`core.cavitation`):
    (C1 + C_g(P1)) dP1/dt = Ap dx/dt - Qi - Qd,     C1 P1 - dV(P1) + C2 P2 - Ap x = 0.
The model is then not odd-symmetric in x (the bubble grows under tension only).

The chamber wall (`wall`, a `core.wall.WallChain`; None: the static C1): the wall's volume
stiffness 1/C1 becomes a Maxwell chain, K_w* = 1/C1 + sum k_j jw tau_j / (1 + jw tau_j), with one
state a branch (the branch pressures sigma_j, `core.wall`):
    dP1/dt = (1/C1 + sum k_j)(Ap dx/dt - Qi - Qd) - sum sigma_j / tau_j,
    d sigma_j/dt = k_j (Ap dx/dt - Qi - Qd) - sigma_j / tau_j,
    C1 (P1 - sum sigma_j) + C2 P2 - Ap x = 0 (the invariant).
In the linear model C1 is then the complex compliance 1/K_w*(w). (Not with a cavitation model.)

The rubber (`rubber_form`, `core.rubber`): viscous `Br` (the paper's); with `loss_factor` (eta)
hysteretic instead (Br is then ignored); with `chain` a generalized Maxwell chain (Br and eta
absent), scaled so that |K*| = Kr at the chain's reference frequency (Kr is the chain's scale).
The rubber is driven by the prescribed x and its force does not feed back into the fluid's states,
so in the periodic steady state of x = X sin(wt) its force is exactly K'(w) x + (K''(w)/w) dx/dt,
K*(w) = K' + j K'' the rubber's complex stiffness: the orbit solver takes that per point (for the
chain this is its whole force, harmonics included; for the hysteretic rubber, Br_eq = eta Kr / w,
exact for the first harmonic, so F1/X1 contains j eta Kr exactly: higher harmonics of F get the
viscous, not the hysteretic, rubber damping; they only enter the distortion figure, and only at the
rubber's share, which is small). A test from rest (`core.stepped`) carries the chain's branch
states u_j (tau_j du_j/dt = x - u_j) from step to step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hem_cli.core.cavitation import Cavitation, gas_release
from hem_cli.core.wall import WallChain, chain_compliance
from hem_cli.core.parameters import PARAMETERS
from hem_cli.core.rubber import Hysteretic, MaxwellChain, Viscous
from hem_cli.errors import InputError

__all__ = [
    "Cavitation",
    "Decoupler",
    "WallChain",
    "LPParams",
    "CONTACT_LAWS",
    "stop_defaults",
    "validate_params",
    "closed_form_stiffness",
    "is_linear",
    "rhs",
    "force",
    "rubber_form",
    "rubber_stiffness",
    "time_domain_rubber",
    "lower_pressure",
]


CONTACT_LAWS = ("stop", "resistance", "spring")
STOP_STROKE = 1e-3  # [m] the stroke whose blocked pressure Ap X / C1 sets the stop's default E
STOP_PENETRATION = 1e-3  # ... and the penetration (fraction of the gap) that pressure causes


def stop_defaults(Ap: float, C1: float) -> tuple[float, float]:
    """Default constants (E [Pa], gamma [-]) of the "stop" contact.

    E = (Ap X_ref / C1) / STOP_PENETRATION, X_ref = 1 mm: Ap X_ref / C1 is the pressure in the
    upper chamber when the spring compresses it by 1 mm with the track and the plate blocked, and
    it presses the plate into its stop by 0.1 % of the gap (the penetration is p/gap = |P1 - P2|
    / E on the stop at rest). The plate's impacts take it further: measured at most 2 % of the
    gap over the seeded family of mounts at 1 mm (1-50 Hz) and 0.1 mm (20-200 Hz) (the manual, Contact laws).
    gamma = 1: the plate on its stop is critically damped (it does not bounce).
    """
    return Ap * STOP_STROKE / C1 / STOP_PENETRATION, 1.0


@dataclass(frozen=True)
class Decoupler:
    """Decoupler plate (DESIGN 4.2).

    Id : float [kg/m^4]  fluid inertance past the plate
    Rd1 : float [N s/m^5]  linear resistance
    Rd2 : float [N s^2/m^8]  quadratic resistance (Rd2 |Qd| Qd)
    Ad : float [m^2]  plate area (dxd/dt = Qd / Ad)
    gap : float [m]  half free travel (Delta of Eq. 13); free for |xd| < gap
    E : float  contact constant: [Pa] for contact="stop" (stiffness, pressure per relative
        penetration) and "spring", [N s/m^5] for "resistance"
    gamma : float [-]  contact exponent ("resistance"; an odd integer for "spring"), or the
        stop's damping ratio ("stop")
    contact : "stop" (the physical cage), "resistance" (Rinf = E |xd/gap|^gamma, the paper's
        Eq. 12) or "spring" (Pc = E (xd/gap)^gamma); see the module docstring
    """

    Id: float
    Rd1: float
    Rd2: float
    Ad: float
    gap: float
    E: float
    gamma: float
    contact: str = "stop"


@dataclass(frozen=True)
class LPParams:
    """LP-model parameters, SI.

    Kr : float [N/m]  dynamic rubber stiffness (with a chain: |K*| at its reference frequency, the
        chain's scale)
    Br : float [N s/m]  rubber viscous damping (ignored when loss_factor or chain is given)
    Ap : float [m^2]  effective pumping area
    C1, C2 : float [m^5/N]  upper / lower chamber compliance
    Ii : float [kg/m^4]  inertia-track inertance
    Ri1 : float [N s/m^5]  inertia-track linear resistance
    Ri2 : float [N s^2/m^8]  inertia-track quadratic resistance (Ri2 |Qi| Qi)
    loss_factor : float or None [-]  hysteretic rubber loss factor eta (replaces Br)
    decoupler : Decoupler or None  (None: no decoupler, Qd = 0)
    chain : core.rubber.MaxwellChain or None  the rubber as a generalized Maxwell chain, scaled to
        |K*(f_ref)| = Kr (`rubber_form`); Br and loss_factor are then not used
    loss_angle : float or None [rad]  with a chain: its loss angle at f_ref, the branches scaled to it
        (`MaxwellChain.with_loss_angle`); None: the chain's own
    cavitation : Cavitation or None  the upper chamber's gas-vapour bubble (None: none, the
        cavitation is only flagged)
    wall : WallChain or None  the chamber wall's Maxwell chain on 1/C1 (None: the static C1)
    """

    Kr: float
    Br: float
    Ap: float
    C1: float
    C2: float
    Ii: float
    Ri1: float
    Ri2: float = 0.0
    loss_factor: float | None = None
    decoupler: Decoupler | None = None
    chain: MaxwellChain | None = None
    loss_angle: float | None = None
    cavitation: Cavitation | None = None
    wall: WallChain | None = None


def _check(name: str, value, *, positive: bool, where: str | None) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r} is not a number", where=where) from None
    if not math.isfinite(v):
        raise InputError(f"{name} = {v} is not finite", where=where)
    if positive and not v > 0:
        raise InputError(f"{name} = {v:g} must be positive", where=where, hint="SI units")
    if not positive and v < 0:
        raise InputError(f"{name} = {v:g} must not be negative", where=where, hint="SI units")
    return v


_MODEL_PARAMETERS = tuple(p for p in PARAMETERS if p.name is not None)  # LPParams / Decoupler fields


def validate_params(params: LPParams, *, source: str | None = None) -> None:
    """Raise InputError naming the first non-physical parameter.

    Signs from the parameter table (core.parameters): positive Kr, C1, C2, Ap, Ii, Id, Ad, gap;
    non-negative Br, loss_factor, Ri1, Ri2, Rd1, Rd2, E, gamma; checked in the table's order. All
    finite. Spring contact needs gamma an odd integer; Ad must be smaller than Ap. A cavitation
    model needs a positive gas volume and a vapour pressure below the static absolute pressure.
    The checks run in the order of _VALIDATIONS.
    """
    if not isinstance(params, LPParams):
        raise InputError(f"expected LPParams, got {type(params).__name__}", where=source)
    for validation in _VALIDATIONS:
        validation(params, source)


def _check_rubber_chain(params: LPParams, source: str | None) -> None:
    """A chain is a MaxwellChain, and the rubber is a chain or hysteretic, not both."""
    if params.chain is None:
        return
    if not isinstance(params.chain, MaxwellChain):
        raise InputError(f"chain: expected MaxwellChain, got {type(params.chain).__name__}", where=source)
    if params.loss_factor is not None:
        raise InputError("the rubber is either a chain or hysteretic (loss_factor), not both", where=source)


def _check_signs(params: LPParams, source: str | None) -> None:
    """The parameters outside the decoupler finite and of their table's sign (the optional ones where given)."""
    for p in _MODEL_PARAMETERS:
        if not p.in_decoupler and getattr(params, p.name) is not None:  # loss_factor, loss_angle: optional
            _check(p.name, getattr(params, p.name), positive=p.sign == "positive", where=source)


def _check_loss_angle(params: LPParams, source: str | None) -> None:
    """A loss angle belongs to a chain that can carry it."""
    if params.loss_angle is None:
        return
    if params.chain is None:
        raise InputError("loss_angle is the loss angle of a rubber chain; the set has none", where=source)
    rubber_form(params)  # InputError where the chain cannot carry that angle


def _check_wall(params: LPParams, source: str | None) -> None:
    """The wall's chain a valid WallChain, and not beside the cavitation model."""
    if params.wall is None:
        return
    if not isinstance(params.wall, WallChain):
        raise InputError(f"wall: expected WallChain, got {type(params.wall).__name__}", where=source)
    params.wall.check(where=source)
    if params.cavitation is not None:
        raise InputError("chamber.C1_chain with chamber.cavitation: model is not modelled", where=source,
                         hint="use one of them (chamber.cavitation: flag keeps the flag)")


def _check_cavitation(params: LPParams, source: str | None) -> None:
    """The cavitation model's positive gas volume, and its vapour pressure below the absolute pressure at rest."""
    cav = params.cavitation
    if cav is None:
        return
    if not isinstance(cav, Cavitation):
        raise InputError(f"cavitation: expected Cavitation, got {type(cav).__name__}", where=source)
    _check("chamber.gas_volume", cav.gas_volume, positive=True, where=source)
    _check("fluid.vapour_pressure", cav.vapour_pressure, positive=False, where=source)
    if not (math.isfinite(cav.static_pressure) and cav.s0 > 0):
        raise InputError(f"fluid.vapour_pressure = {cav.vapour_pressure:g} Pa is not below the upper chamber's "
                         f"absolute pressure at rest, {cav.s0 + cav.vapour_pressure:g} Pa", where=source)


def _check_decoupler(params: LPParams, source: str | None) -> None:
    """The decoupler's signs, its contact law and its constants, and its plate smaller than the piston."""
    d = params.decoupler
    if d is None:
        return
    if not isinstance(d, Decoupler):
        raise InputError(f"decoupler: expected Decoupler, got {type(d).__name__}", where=source)
    for p in _MODEL_PARAMETERS:
        if p.in_decoupler:
            _check(p.key, getattr(d, p.name), positive=p.sign == "positive", where=source)
    _check_contact(d, source)
    if not d.Ad < params.Ap:
        raise InputError(f"decoupler.Ad = {d.Ad:g} must be smaller than Ap = {params.Ap:g}",
                         where=source)


def _check_contact(d: Decoupler, source: str | None) -> None:
    """A known contact law: the stop's E and gamma positive, the spring's gamma an odd integer."""
    if d.contact not in CONTACT_LAWS:
        raise InputError(
            f"decoupler.contact = {d.contact!r}; expected one of {', '.join(CONTACT_LAWS)}",
            where=source,
        )
    if d.contact == "stop" and not (d.E > 0 and d.gamma > 0):
        raise InputError("decoupler.E and decoupler.gamma must be positive for the stop contact",
                         where=source, hint="leave both out for the defaults (stop_defaults)")
    if d.contact == "spring":
        g = float(d.gamma)
        if g != round(g) or int(round(g)) % 2 != 1:
            raise InputError(
                f"decoupler.gamma = {g:g} must be an odd integer for the spring contact",
                where=source,
                hint="Pc = E (xd/gap)^gamma must be odd in xd; use e.g. gamma = 9 or 11",
            )


_VALIDATIONS = (_check_rubber_chain, _check_signs, _check_loss_angle, _check_wall, _check_cavitation, _check_decoupler)


def viscous_equivalent(params: LPParams, frequency_hz: float) -> LPParams:
    """The set with its hysteretic rubber (loss factor eta) replaced by the viscous damper that
    dissipates as much at frequency_hz: Br = eta Kr / (2 pi f). Exact for a sine at that
    frequency; the rubber's loss angle then grows with frequency above it and shrinks below it
    (atan(eta f' / f) at f'). A set without a loss factor is returned as it is."""
    if params.loss_factor is None:
        return params
    from dataclasses import replace

    f = float(check_frequency(frequency_hz).ravel()[0])
    return replace(params, Br=params.loss_factor * params.Kr / (2 * np.pi * f), loss_factor=None)


def rubber_form(params: LPParams):
    """The rubber's complex-stiffness form (core.rubber): the chain scaled to |K*(f_ref)| = Kr (and
    to loss_angle there, where given), else Hysteretic(Kr, eta) with a loss factor, else Viscous(Kr, Br)."""
    if params.chain is not None:
        chain = params.chain.normalised(params.Kr)
        return chain if params.loss_angle is None else chain.with_loss_angle(params.loss_angle)
    if params.loss_factor is not None:
        return Hysteretic(params.Kr, params.loss_factor)
    return Viscous(params.Kr, params.Br)


def rubber_stiffness(params: LPParams, omega) -> np.ndarray:
    """The rubber spring's complex stiffness K*(w) [N/m] at angular frequencies omega [rad/s]."""
    return np.asarray(rubber_form(params).K(np.asarray(omega, float)), complex)


def time_domain_rubber(params: LPParams, what: str):
    """The rubber's time-domain form (Viscous or MaxwellChain) for a command that needs one
    (`what`, e.g. "export fmu"); InputError for a hysteretic rubber, with the hint that converts it."""
    form = rubber_form(params)
    if isinstance(form, Hysteretic):
        raise InputError("a hysteretic rubber.loss_factor has no time-domain form", where=what,
                         hint="hem params convert SET.yaml --rubber chain -o chain.yaml fits the causal "
                              "Maxwell chain of the same loss angle (the manual, hem stiffness)")
    return form


def is_linear(params: LPParams) -> bool:
    """True when the model is linear: Ri2 = 0, no cavitation model and, with a decoupler, Rd2 = 0
    and E = 0.

    (The force formula still switches at |xd| = gap; the closed form assumes |xd| < gap.)
    """
    d = params.decoupler
    return (params.Ri2 == 0 and params.cavitation is None
            and (d is None or (d.Rd2 == 0 and d.E == 0)))


def check_positive(values, what: str, unit: str) -> np.ndarray:
    """A non-empty 1-D float array of positive, finite values; InputError naming the first bad one."""
    v = np.atleast_1d(np.asarray(values, dtype=float))
    if v.ndim != 1 or v.size == 0:
        raise InputError(f"{what}: need a non-empty 1-D array of {what}s [{unit}]")
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        bad = v[~(np.isfinite(v) & (v > 0))][0]
        raise InputError(f"{what} {bad:g} {unit} must be positive and finite")
    return v


def check_frequency(frequency_hz) -> np.ndarray:
    return check_positive(frequency_hz, "frequency", "Hz")


def closed_form_stiffness(params: LPParams, frequency_hz, *, force_linear: bool = False) -> np.ndarray:
    """Complex dynamic stiffness K*(w) [N/m] of the linear model (closed form).

    Valid only for the linear model: Ri2 = 0 and, with a decoupler, Rd2 = 0 and E = 0 (no contact),
    with the plate free (|xd| < gap) throughout; raises InputError otherwise, unless
    `force_linear` is set, in which case Ri2, Rd2 and the contact are dropped and a cavitation
    model's bubble enters with its compliance at rest, C1 + C_g(0) (the linearised model).

    Derivation, phasors x = X e^{jwt} (s = jw), with the track impedance Zi = s Ii + Ri1 and the
    decoupler impedance Zd = s Id + Rd1 in parallel, admittance Y = 1/Zi + 1/Zd (Y = 1/Zi without
    a decoupler), dP = P1 - P2, Q = Qi + Qd = Y dP:
        s C1 P1 = s Ap X - Y dP,    s C2 P2 = Y dP
      => P2 = Y dP / (s C2),  P1 = (Ap X - Y dP / s) / C1,
         dP = P1 - P2 = Ap X / C1 - (Y dP / s)(1/C1 + 1/C2)
      => dP = (Ap X / C1) / (1 + Y (1/C1 + 1/C2) / s).
    Without decoupler: F = Kr X + s Br X + Ap P1, which reduces to DESIGN's
        K* = Kr + jw Br + (Ap^2/C1)(1/C2 - Ii w^2 + jw Ri1)/(1/C1 + 1/C2 - Ii w^2 + jw Ri1).
    With the free decoupler: F = Kr X + s Br X + (Ap - Ad) dP + Ap P2 + Ad Rd1 Qd
        = Kr X + s Br X + Ap P1 - Ad (dP - Rd1 dP / Zd) = Kr X + s Br X + Ap P1 - Ad dP s Id / Zd.
    With loss_factor eta, s Br is replaced by j eta Kr; with a chain, Kr + s Br by its K*(w)
    (`rubber_stiffness`).

    frequency_hz : array [Hz], > 0. Returns complex array, K* = F1/X1, storage = Re, loss = Im.
    """
    validate_params(params)
    f = check_frequency(frequency_hz)
    if not force_linear and not is_linear(params):
        raise InputError(
            "closed_form_stiffness: the model is nonlinear (Ri2, Rd2 or contact E non-zero, or cavitation)",
            hint="use sweep(); or force_linear=True for the linearised model",
        )
    p = params
    w = 2 * np.pi * f
    ph = linear_phasors(p, w)
    K = rubber_stiffness(p, w) + p.Ap * ph[0]
    if p.decoupler is not None:  # - Ad dP s Id / Zd, with Qd = dP / Zd
        K = K - p.decoupler.Ad * 1j * w * p.decoupler.Id * ph[2]
    return K


def linear_phasors(p: LPParams, w) -> list[np.ndarray]:
    """State phasors (P1, Qi[, Qd, xd]) per unit X of the linear model (`closed_form_stiffness`'s
    derivation) at angular frequencies w; Ri2, Rd2 and the contact are not in it (the linearised
    model; a cavitation model's bubble by its compliance at rest, in C1). Phasor convention:
    x = Im(X e^{jwt}) = X sin(wt), so a state z(t) = Im(Z e^{jwt}) and z(0) = Im(Z)."""
    s = 1j * np.asarray(w, float)
    C1 = p.C1 if p.cavitation is None else p.C1 + p.cavitation.rest_compliance()
    if p.wall is not None:  # the wall's complex compliance 1 / K_w*(w)
        C1 = chain_compliance(p.C1, p.wall, np.asarray(w, float))
    Zi = s * p.Ii + p.Ri1
    Y = 1.0 / Zi
    d = p.decoupler
    if d is not None:
        Zd = s * d.Id + d.Rd1
        Y = Y + 1.0 / Zd
    dP = (p.Ap / C1) / (1.0 + Y * (1.0 / C1 + 1.0 / p.C2) / s)
    P1 = (p.Ap - Y * dP / s) / C1
    ph = [P1, dP / Zi]
    if d is not None:
        Qd = dP / Zd
        ph += [Qd, Qd / (s * d.Ad)]
    return ph


def lower_pressure(params: LPParams, x, P1, wall_sum=0.0):
    """P2 [Pa] from the invariant C1 P1 - dV(P1) + C2 P2 - Ap x = 0 (dV = 0 without a cavitation
    model: the mean gauge pressure level zero), elementwise. With a wall chain the invariant has
    C1 (P1 - sum sigma_j) (`core.wall`): wall_sum [Pa] the sum of its branch pressures."""
    V = params.Ap * np.asarray(x, float) - params.C1 * (np.asarray(P1, float) - np.asarray(wall_sum, float))
    if params.cavitation is not None:
        V = V + gas_release(params.cavitation, P1)[0]
    return V / params.C2


STOP_SMOOTH = 1e-3  # the stop's smoothing length eps, a fraction of the gap


def _stop_pressure(d: Decoupler, xd, Qd):
    """Contact pressure Pc [Pa] of the stop at plate position xd [m] and flow Qd [m^3/s].

    With the penetration p = |xd| - gap and its rate v = sign(xd) Qd / Ad, for p > 0:
        Pc = sign(xd) (E / gap) ramp(p + tau h(p) v),   tau = 2 gamma sqrt(Id Ad gap / E),
    else 0; h(p) = p^2 / (p^2 + eps^2) switches the damping on over eps = STOP_SMOOTH gap, and
    ramp(q) = 0 (q <= 0), q^2 / (2 eps) (0 < q < eps), q - eps/2 (q >= eps) never pulls (no
    tension). Beyond a penetration of a few eps it is the linear spring-damper E p/gap + c v with
    c = tau E/gap = 2 gamma sqrt(Id Ad E/gap): the plate of mass Id Ad [Pa s^2/m] on the spring
    E/gap [Pa/m] at the damping ratio gamma. The law is once continuously differentiable, which
    the Newton iterations of the stages and of the shooting need (a plain max(0, .) law is not).
    """
    xd, Qd = np.asarray(xd, float), np.asarray(Qd, float)
    sg = np.sign(xd)
    p = np.abs(xd) - d.gap
    eps = STOP_SMOOTH * d.gap
    tau = 2.0 * d.gamma * np.sqrt(d.Id * d.Ad * d.gap / d.E)
    h = np.where(p > 0, p * p / (p * p + eps * eps), 0.0)
    q = np.where(p > 0, p + tau * h * sg * Qd / d.Ad, 0.0)
    ramp = np.where(q <= 0, 0.0, np.where(q < eps, 0.5 * q * q / eps, q - 0.5 * eps))
    return sg * d.E / d.gap * ramp


def _contact(d: Decoupler, xd, Qd):
    """(Rinf, Pc) at plate position xd [m] and flow Qd [m^3/s]."""
    u = np.abs(xd / d.gap)
    if d.contact == "stop":
        return 0.0 * u, _stop_pressure(d, xd, Qd)
    if d.contact == "spring":
        return 0.0 * u, d.E * np.sign(xd) * u ** d.gamma
    return d.E * u ** d.gamma, 0.0 * u


def rhs(params: LPParams, t, state, X: float, omega: float, full: bool = False):
    """Right-hand side dy/dt, y = (P1, P2, Qi[, Qd, xd]) with all five states (for reference runs).

    x = X sin(omega t). With full=False the function is the plain ODE used by solve_ivp checks.
    With a cavitation model the upper chamber's compliance is C1 + C_g(P1); with a wall chain the
    state goes on with the branch pressures sigma_j (module docstring).
    """
    p = params
    y = np.asarray(state, dtype=float)
    xdot = X * omega * np.cos(omega * t)
    P1, P2, Qi = y[0], y[1], y[2]
    dP = P1 - P2
    d = p.decoupler
    if d is None:
        Q = Qi
        dQd = dxd = None
    else:
        Qd, xd = y[3], y[4]
        Rinf, Pc = _contact(d, xd, Qd)
        dQd = (dP - (d.Rd1 + d.Rd2 * abs(Qd) + Rinf) * Qd - Pc) / d.Id
        dxd = Qd / d.Ad
        Q = Qi + Qd
    C1 = p.C1 if p.cavitation is None else p.C1 + gas_release(p.cavitation, P1)[1]
    dV = p.Ap * xdot - Q  # the wall's volume rate
    dP1 = dV / C1
    walls = []
    if p.wall is not None:
        sig = y[5 if d is not None else 3:]
        k, tau = np.asarray(p.wall.k), np.asarray(p.wall.tau)
        walls = list(k * dV - sig / tau)
        dP1 = dP1 + float(np.sum(walls))
    out = [dP1, Q / p.C2, (dP - (p.Ri1 + p.Ri2 * abs(Qi)) * Qi) / p.Ii]
    if d is not None:
        out += [dQd, dxd]
    return np.array(out + walls)


def force(params: LPParams, t, x, xdot, P1, P2, Qd=None, xd=None, omega=None):
    """Transmitted force F [N] (DESIGN 4.2), elementwise on arrays.

    The rubber's force is Kr x + Br dx/dt (viscous), else, in the periodic steady state at omega
    [rad/s] (needed), K'(w) x + (K''(w) / w) dx/dt of its complex stiffness (`rubber_stiffness`):
    for a hysteretic rubber Br = eta Kr / omega.
    """
    p = params
    if p.loss_factor is None and p.chain is None:
        Kr, Br = p.Kr, p.Br
    else:
        Kw = complex(rubber_stiffness(p, omega))
        Kr, Br = Kw.real, Kw.imag / omega
    F = Kr * x + Br * xdot + p.Ap * P1
    d = p.decoupler
    if d is None:
        return F
    free = np.abs(xd) < d.gap
    Ffree = (Kr * x + Br * xdot + (p.Ap - d.Ad) * (P1 - P2) + p.Ap * P2
             + d.Ad * (d.Rd1 + d.Rd2 * np.abs(Qd)) * Qd)
    return np.where(free, Ffree, F)
