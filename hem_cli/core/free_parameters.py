"""The parameters a calibration may free: names, values, bounds and the scaled variables it fits.

Names: a free parameter is named by its LPParams / Decoupler field (FREE_KEYS, from
`core.parameters`) or by its parameter-set key (DESIGN 2). Bounds: (0, inf) for every parameter,
plus Ad < Ap (the plate fits), intersected with the ones given. Scaling (`FreeVariable`): a
parameter with a positive start value p0 is fitted as u = ln(p / p0) (positive by construction,
bounds ln(lo/p0)..ln(hi/p0)); one that starts at zero as u = p / s with s its finite upper bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping, Sequence

from hem_cli.core.lp_model import LPParams, rubber_form
from hem_cli.core.parameters import by_key, by_name
from hem_cli.core.relevance import inactive
from hem_cli.errors import InputError

__all__ = ["FREE_KEYS", "DECOUPLER_NAMES", "FreeVariable", "free_name", "get_value", "with_values",
           "default_bounds", "free_variables"]

# Short name (the LPParams / Decoupler field) -> parameter-set key (DESIGN 2), from core.parameters.
FREE_KEYS: dict[str, str] = {name: p.key for name, p in by_name.items()}
DECOUPLER_NAMES = tuple(name for name, p in by_name.items() if p.in_decoupler)
POSITIVE_NAMES = tuple(name for name, p in by_name.items() if p.sign == "positive")  # the rest are non-negative


def free_name(name: str) -> str:
    """The short name of a parameter named by its short name or its set key; InputError otherwise."""
    name = str(name).strip()
    if name in FREE_KEYS:
        return name
    for short, key in FREE_KEYS.items():
        if name == key:
            return short
    from hem_cli.suggest import did_you_mean

    close = did_you_mean(name, list(FREE_KEYS) + list(FREE_KEYS.values()), cutoff=0.5)
    hint = f"{close} " if close else ""
    raise InputError(f"'{name}' is not a parameter that can be freed", where="--free",
                     hint=f"{hint}one of: {', '.join(FREE_KEYS)}")


def get_value(params: LPParams, name: str) -> float | None:
    """The value of parameter `name` (short name or set key); None if absent (no decoupler, no eta)."""
    name = free_name(name)
    if name in DECOUPLER_NAMES:
        return None if params.decoupler is None else float(getattr(params.decoupler, name))
    if name == "loss_angle" and params.chain is not None:  # the chain's own where the set names none
        return float(rubber_form(params).loss_angle)
    v = getattr(params, name)
    return None if v is None else float(v)


def with_values(params: LPParams, values: Mapping[str, float]) -> LPParams:
    """A copy of `params` with the named parameters replaced."""
    top = {k: float(v) for k, v in values.items() if free_name(k) not in DECOUPLER_NAMES}
    dec = {k: float(v) for k, v in values.items() if free_name(k) in DECOUPLER_NAMES}
    out = replace(params, **{free_name(k): v for k, v in top.items()})
    if dec:
        out = replace(out, decoupler=replace(out.decoupler, **{free_name(k): v for k, v in dec.items()}))
    return out


def default_bounds(params: LPParams, name: str) -> tuple[float, float]:
    """Physical bounds of `name`: (0, inf) for every parameter, plus Ad < Ap (the plate fits).

    Ap > Ad and Ad < Ap use the other's start value (so both may be freed together). The set holds
    no housing area: give the upper limit of Ap with `bounds` (--bounds Ap=:90cm^2).
    """
    name = free_name(name)
    lo, hi = 0.0, math.inf
    if name == "loss_angle" and params.chain is not None:  # K_inf >= 0: tan(phi) <= Im D / Re D of its branches
        D = rubber_form(params).K_ref - rubber_form(params).K_inf
        hi = 0.999 * math.atan2(D.imag, D.real)
    d = params.decoupler
    if name == "Ap" and d is not None:
        lo = d.Ad
    if name == "Ad":
        hi = params.Ap
    return lo, hi


@dataclass
class FreeVariable:
    """One freed parameter and its scaled variable u (module docstring)."""

    name: str
    start: float
    lo: float
    hi: float
    log: bool
    scale: float  # linear scaling: p = scale * u; log: p = start * exp(u)

    def p(self, u: float) -> float:
        return self.start * math.exp(u) if self.log else self.scale * u

    def u(self, p: float) -> float:
        return math.log(p / self.start) if self.log else p / self.scale

    def ubounds(self) -> tuple[float, float]:
        if self.log:
            lo = math.log(self.lo / self.start) if self.lo > 0 else -math.inf
            hi = math.log(self.hi / self.start) if math.isfinite(self.hi) else math.inf
            return lo, hi
        return self.lo / self.scale, (self.hi / self.scale if math.isfinite(self.hi) else math.inf)


def _check_names(names: list[str], bounds: Mapping[str, tuple[float, float]]) -> None:
    if not names:
        raise InputError("no parameter to free", where="--free", hint="e.g. --free Ii,Ri1,C1,Ap")
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise InputError(f"'{dup[0]}' is freed twice", where="--free")
    for b in bounds:
        if free_name(b) not in names:
            raise InputError(f"bounds given for '{b}', which is not freed", where="--bounds",
                             hint=f"add it to --free ({','.join(names)})")


def _start_value(params: LPParams, n: str, linear: bool) -> float:
    """The start value of a parameter that may be freed (it exists and acts on the model)."""
    start = get_value(params, n)
    if start is None:
        what = ("the set has no decoupler" if n in DECOUPLER_NAMES else "the rubber is not a chain" if n == "loss_angle"
                else "rubber.loss_factor is not in the set")
        raise InputError(f"cannot free {n}: {what}", where="--free", hint=f"give {FREE_KEYS[n]} a start value")
    idle = inactive(params, FREE_KEYS[n], linear=linear)
    if idle is not None:
        instead = [by_key[k].name or k for k in idle.instead]
        raise InputError(f"cannot free {n}: {idle.why}", where="--free",
                         hint=f"free {', '.join(instead)} instead" if instead else
                         "drop --linear to calibrate the nonlinear model" if linear else None)
    if n == "gamma" and params.decoupler is not None and params.decoupler.contact == "spring":
        raise InputError("cannot free gamma with the spring contact: it must stay an odd integer",
                         where="--free")
    return start


def _bounds(params: LPParams, n: str, bounds: Mapping[str, tuple[float, float]]) -> tuple[float, float]:
    """The physical bounds of n intersected with the given ones (which must lie within them)."""
    lo, hi = default_bounds(params, n)
    given = bounds.get(n) or next((v for k, v in bounds.items() if free_name(k) == n), None)
    if given is None:
        return lo, hi
    glo, ghi = float(given[0]), float(given[1])
    if not glo < ghi:
        raise InputError(f"{n}: bounds {glo:g}..{ghi:g} are empty", where="--bounds")
    if glo < lo or ghi > hi:
        kind = "positive" if n in POSITIVE_NAMES else "non-negative"
        raise InputError(f"{n}: bounds {glo:g}..{ghi:g} leave the physical range {lo:g}..{hi:g}",
                         where="--bounds", hint=f"{n} must be {kind}" + (
                             " and Ad < Ap" if n in ("Ap", "Ad") else ""))
    return max(lo, glo), min(hi, ghi)


def free_variables(params: LPParams, free: Sequence[str], bounds: Mapping[str, tuple[float, float]],
                   linear: bool) -> list[FreeVariable]:
    """The scaled variables of the freed parameters, in the order given; InputError for a name that
    cannot be freed, bounds that leave the physical range or a start outside them."""
    names = [free_name(n) for n in free]
    _check_names(names, bounds)
    out = []
    for n in names:
        start = _start_value(params, n, linear)
        lo, hi = _bounds(params, n, bounds)
        if not (lo <= start <= hi) or (start == lo and n in POSITIVE_NAMES):
            raise InputError(f"{n}: the start value {start:g} lies outside the bounds {lo:g}..{hi:g}",
                             where="--bounds", hint="widen the bounds or change the start value in the set")
        if start > 0:
            out.append(FreeVariable(n, start, lo, hi, True, start))
        else:
            if not math.isfinite(hi):
                raise InputError(f"{n} starts at 0, so its scale is unknown", where="--bounds",
                                 hint=f"give an upper bound, e.g. --bounds {n}=0:1e9, or a positive start value")
            out.append(FreeVariable(n, start, lo, hi, False, hi))
    return out
