"""Physical sanity of a parameter set, for `hem params validate` and every command that loads one.

Errors are values no mount can have (a negative compliance); warnings are values outside the
ranges reported for engine mounts (Kr = 1.2..1.6 Ks, rubber loss angle 3-6 degrees, C2 about
1000 C1), terms too small to matter, and magnitudes outside PLAUSIBLE, one generous range per
parameter (`implausible`: Ks = 2.9e35 N/m is a unit slip, not a mount). Those ranges reach at
least a decade, mostly two or more, beyond the seeded family of plausible mounts
(hem_cli.synthetic.family: Kr 2e5-6e5 N/m, C1 1e-10-4e-10 m^5/N, ...) and include the paper's
set and the FE estimates of the example spring; zero is not judged by them (signs are). A quadratic resistance is judged at a typical flow: the
volume the piston pumps, Q = Ap X w, at X = 1 mm and 10 Hz for the track and X = 0.1 mm and
50 Hz for the decoupler; below Ri2 |Q| / Ri1 = 1e-3 it changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hem_cli.core.parameters import PARAMETERS, keys_with_sign

# Signs and plausible ranges from the parameter table (core.parameters). A set is stricter than
# the LP model about gamma: an exponent (or damping ratio) of zero is no cage.
POSITIVE = (*keys_with_sign("positive"), "decoupler.gamma")
NON_NEGATIVE = tuple(k for k in keys_with_sign("non-negative") if k not in POSITIVE)

# key -> (low, high) [SI, the key's unit in params.QUANTITY_KEYS] of |value| for a plausible engine mount.
PLAUSIBLE = {p.key: p.plausible for p in PARAMETERS if p.plausible is not None}
# decoupler.E and gamma by contact law (E's unit depends on it: params.E_UNIT).
PLAUSIBLE_CONTACT = {
    "resistance": {"decoupler.E": (1e4, 1e13), "decoupler.gamma": (1.0, 3e2)},  # N s/m^5; family 1e7..1e10, 5..30
    "spring": {"decoupler.E": (1e2, 1e10), "decoupler.gamma": (1.0, 1.01e2)},  # Pa; family 1e5..1e7, 3..11
    "stop": {"decoupler.E": (1e6, 1e14), "decoupler.gamma": (1e-2, 1e2)},  # Pa; family 2e9..3e11, 0.5..2
}


@dataclass(frozen=True)
class Finding:
    level: str  # "error" or "warning"
    key: str
    message: str


def implausible(pset) -> list[Finding]:
    """Warnings for values whose magnitude is outside PLAUSIBLE (zeros and signs not judged here)."""
    from hem_cli.params import DEFAULT_CONTACT, E_UNIT, QUANTITY_KEYS

    contact = pset.text.get("decoupler.contact", DEFAULT_CONTACT)
    ranges = {**PLAUSIBLE, **PLAUSIBLE_CONTACT[contact]}
    out = []
    for key, (lo, hi) in ranges.items():
        if not pset.has(key):
            continue
        value = pset.value(key)
        values = value if isinstance(value, tuple) else (value,)
        bad = [v for v in values if v != 0 and not lo <= abs(v) <= hi]
        if bad:
            unit = E_UNIT[contact] if key == "decoupler.E" else QUANTITY_KEYS[key]
            unit = "" if unit == "1" else f" {unit}"
            span = f"up to {hi:g}" if lo == 0.0 else f"{lo:g}..{hi:g}"
            out.append(Finding("warning", key, f"{bad[0]:.4g}{unit} is outside the plausible range of an engine "
                                               f"mount ({'|value| ' if isinstance(value, tuple) else ''}{span}{unit}): "
                                               "a unit slip?"))
    return out


def physical_findings(pset) -> list[Finding]:
    """The set's errors and warnings (the module's docstring says which), each check of CHECKS in turn."""
    return [finding for check in CHECKS for finding in check(pset)]


def _error(key: str, message: str) -> Finding:
    return Finding("error", key, message)


def _warning(key: str, message: str) -> Finding:
    return Finding("warning", key, message)


def _values(pset, key: str) -> tuple:
    value = pset.value(key)
    return value if isinstance(value, tuple) else (value,)


def _signs(pset) -> list[Finding]:
    """POSITIVE values above zero, NON_NEGATIVE ones not below (the first offending value named)."""
    out = []
    for keys, bad_value, what in ((POSITIVE, lambda x: not x > 0, "must be positive"),
                                  (NON_NEGATIVE, lambda x: x < 0, "must not be negative")):
        for key in keys:
            bad = [x for x in _values(pset, key) if bad_value(x)] if pset.has(key) else []
            if bad:
                out.append(_error(key, f"{what} (is {bad[0]:.4g})"))
    return out


def _rubber(pset) -> list[Finding]:
    """The rubber's form (params.rubber_damping): one form a set; a chain's lengths, its loss angle
    at its reference frequency (3-6 deg typical) and rubber.Kr against its |K*| there."""
    from hem_cli.errors import InputError
    from hem_cli.params import rubber_chain, rubber_damping

    try:
        form = rubber_damping(pset)
        chain = rubber_chain(pset)
    except InputError as exc:
        return [_error(exc.where or "rubber", exc.what)]
    out = []
    if form in ("chain", "fractional") and pset.has("rubber.Br"):
        out.append(_warning("rubber.Br", f"is not used: the rubber is a {form} form"))
    if chain is None:
        return out
    angle = math.degrees(chain.loss_angle)
    if not 3.0 <= angle <= 6.0:
        out.append(_warning(f"rubber.{form}", f"gives a rubber loss angle of {angle:.2f} deg at {chain.f_ref:g} Hz; "
                                              "3-6 deg is typical"))
    if pset.has("rubber.Kr") and not math.isclose(abs(chain.K_ref), pset.value("rubber.Kr"), rel_tol=1e-3):
        out.append(_warning("rubber.Kr", f"is not |K*| of the rubber's {form} at {chain.f_ref:g} Hz "
                                         f"({abs(chain.K_ref):.6g} N/m): the model scales the chain to Kr"))
    return out


def _ogden(pset) -> list[Finding]:
    """The Ogden constants: a positive initial shear modulus mu0 = 0.5 sum mu alpha (rubber.ogden.mu0,
    where given, equal to it) and no zero exponent."""
    if not pset.has("rubber.ogden.mu"):
        return []
    v = pset.value
    mu, alpha = v("rubber.ogden.mu"), v("rubber.ogden.alpha")
    mu0 = 0.5 * sum(m * a for m, a in zip(mu, alpha))
    out = []
    if mu0 <= 0:
        out.append(_error("rubber.ogden", f"initial shear modulus 0.5 sum mu alpha = {mu0:.4g} Pa is not positive"))
    if pset.has("rubber.ogden.mu0") and not math.isclose(v("rubber.ogden.mu0"), mu0, rel_tol=1e-6):
        out.append(_warning("rubber.ogden.mu0", f"is {v('rubber.ogden.mu0'):.6g} Pa but 0.5 sum mu alpha = {mu0:.6g} Pa"))
    if any(abs(a) < 1e-9 for a in alpha):
        out.append(_error("rubber.ogden.alpha", "an exponent is zero (the term vanishes)"))
    return out


def _dynamic_factor(pset) -> list[Finding]:
    """rubber.dynamic_factor within 1.2-1.6, and rubber.Kr = dynamic_factor Ks where the set has all three."""
    v = pset.value
    out = []
    if pset.has("rubber.dynamic_factor") and not 1.2 <= v("rubber.dynamic_factor") <= 1.6:
        out.append(_warning("rubber.dynamic_factor", f"{v('rubber.dynamic_factor'):.3g} is outside 1.2-1.6, "
                                                     "the range reported for rubber springs"))
    if pset.has("rubber.Ks") and pset.has("rubber.Kr") and pset.has("rubber.dynamic_factor"):
        expected = v("rubber.dynamic_factor") * v("rubber.Ks")
        if v("rubber.Ks") > 0 and not math.isclose(v("rubber.Kr"), expected, rel_tol=1e-3):
            out.append(_warning("rubber.Kr", f"is not dynamic_factor * Ks ({expected:.6g} N/m)"))
    return out


def _rubber_loss_angle(pset) -> list[Finding]:
    """The viscous (Br at 10 Hz) and hysteretic (loss_factor) rubber's loss angle within 3-6 deg;
    a Br beside a loss factor is unused."""
    v = pset.value
    out = []
    if pset.has("rubber.Br") and pset.has("rubber.Kr") and v("rubber.Kr") > 0:
        angle = math.degrees(math.atan(2 * math.pi * 10.0 * v("rubber.Br") / v("rubber.Kr")))
        if not 3.0 <= angle <= 6.0:
            out.append(_warning("rubber.Br", f"gives a rubber loss angle of {angle:.2f} deg at 10 Hz; 3-6 deg is typical"))
    if pset.has("rubber.loss_factor"):
        angle = math.degrees(math.atan(v("rubber.loss_factor")))
        if not 3.0 <= angle <= 6.0:
            out.append(_warning("rubber.loss_factor", f"gives a rubber loss angle of {angle:.2f} deg; 3-6 deg is typical"))
        if pset.has("rubber.Br"):
            out.append(_warning("rubber.Br", "is not used: the rubber's damping is the hysteretic rubber.loss_factor"))
    return out


def _compliance_ratio(pset) -> list[Finding]:
    """C2 at least 10 C1 (a bellows is about 1000 times more compliant than the upper chamber)."""
    v = pset.value
    if pset.has("chamber.C1") and pset.has("chamber.C2") and v("chamber.C1") > 0:
        ratio = v("chamber.C2") / v("chamber.C1")
        if ratio < 10:
            return [_warning("chamber.C2", f"is only {ratio:.3g} C1; the lower chamber (a bellows) is usually about "
                                           "1000 times more compliant")]
    return []


def _quadratic_resistances(pset) -> list[Finding]:
    """Ri2 and Rd2 against Ri1 and Rd1 at their typical flows (the module's docstring)."""
    ap = pset.value("chamber.Ap")
    return [*_quadratic(pset, "inertia_track", "Ri1", "Ri2", ap, 1e-3, 10.0),
            *_quadratic(pset, "decoupler", "Rd1", "Rd2", ap, 1e-4, 50.0)]


def _decoupler_area(pset) -> list[Finding]:
    """The decoupler's plate smaller than the piston."""
    ap = pset.value("chamber.Ap")
    if ap and pset.has("decoupler.Ad") and pset.value("decoupler.Ad") >= ap:
        return [_warning("decoupler.Ad", "is not smaller than the piston area Ap")]
    return []


def _contact_constants(pset) -> list[Finding]:
    """The contact law's constants: positive E and gamma for the stop, an odd integer gamma for the spring."""
    v = pset.value
    contact = pset.text.get("decoupler.contact")
    out = []
    if contact == "stop":
        for key in ("decoupler.E", "decoupler.gamma"):
            if pset.has(key) and not v(key) > 0:
                out.append(_error(key, f"must be positive for contact: stop (is {v(key):g}); "
                                       "leave out E and gamma for the defaults"))
    if contact == "spring" and pset.has("decoupler.gamma"):
        g = v("decoupler.gamma")
        if g != round(g) or int(round(g)) % 2 == 0:
            out.append(_error("decoupler.gamma", f"must be an odd integer for contact: spring (is {g:g})"))
    return out


def _track_resonance(pset) -> list[Finding]:
    """The track's resonance sqrt((1/C1 + 1/C2) / Ii) / 2 pi within 3-40 Hz (engine mounts tune it to 5-20 Hz)."""
    keys = ("chamber.C1", "chamber.C2", "inertia_track.Ii")
    if not all(pset.has(k) and pset.value(k) > 0 for k in keys):
        return []
    c1, c2, ii = (pset.value(k) for k in keys)
    f = math.sqrt((1 / c1 + 1 / c2) / ii) / (2 * math.pi)
    if not 3.0 <= f <= 40.0:
        return [_warning("inertia_track.Ii", f"puts the track resonance at {f:.3g} Hz; engine mounts tune it to 5-20 Hz")]
    return []


def _quadratic(pset, section, linear, quadratic, ap, amplitude, frequency) -> list[Finding]:
    r1, r2 = pset.value(f"{section}.{linear}"), pset.value(f"{section}.{quadratic}")
    if r1 is None or r2 is None or not ap or r1 <= 0 or r2 <= 0:
        return []
    q = ap * amplitude * 2 * math.pi * frequency
    ratio = r2 * q / r1
    if ratio < 1e-3:
        return [_warning(
            f"{section}.{quadratic}",
            f"is too small to have any effect: {quadratic}|Q|/{linear} = {ratio:.2g} at a typical flow "
            f"{q:.2g} m^3/s ({amplitude * 1e3:g} mm at {frequency:g} Hz); probably a unit slip",
        )]
    return []


# the checks physical_findings runs, in the order their findings are listed
CHECKS = (implausible, _signs, _rubber, _ogden, _dynamic_factor, _rubber_loss_angle, _compliance_ratio,
          _quadratic_resistances, _decoupler_area, _contact_constants, _track_resonance)
