"""Which parameter keys act on a mount's LP model: the rule that `hem calibrate --free` and a
study's variables share (a key that does not act is refused, with what acts in its place).

- The rubber's damping has one form per model (`rubber_form`); each form reads its own keys
  (RUBBER_FORMS, from the `forms` of the parameter table, core.parameters: the one place that says
  which key belongs to which form), and a rubber key that only another form reads does nothing:
  rubber.Br beside a hysteretic rubber.loss_factor (the model realises eta Kr / omega in its place)
  or a chain. A fractional rubber is carried by its chain, so it is judged as a chain.
- The decoupler's keys act only on a model that has a decoupler.
- The nonlinear terms (NONLINEAR_ONLY: the quadratic resistances and the plate's contact) do not
  act on the linearised model (`linear`: the plate free, Ri2 and Rd2 dropped).
"""

from __future__ import annotations

from dataclasses import dataclass

from hem_cli.core.parameters import PARAMETERS

# the rubber's damping form -> the scalar parameter keys the model reads for the rubber in that form:
# viscous F = Kr x + Br dx/dt (the paper's), hysteretic K* = Kr (1 + j eta), chain (core.rubber)
RUBBER_FORMS: dict[str, tuple[str, ...]] = {
    form: tuple(p.key for p in PARAMETERS if p.name is not None and p.key.startswith("rubber.")
                and (p.forms is None or form in p.forms))
    for form in ("chain", "viscous", "hysteretic")
}
RUBBER_KEYS: tuple[str, ...] = tuple(dict.fromkeys(k for keys in RUBBER_FORMS.values() for k in keys))
NONLINEAR_ONLY: tuple[str, ...] = ("inertia_track.Ri2", "decoupler.Rd2", "decoupler.E", "decoupler.gamma",
                                   "decoupler.gap")


@dataclass(frozen=True)
class Inactive:
    """Why a key does not act on a model (`why`, a clause), and the keys that act in its place
    (`instead`; empty when none does)."""

    why: str
    instead: tuple[str, ...] = ()


def rubber_form(params) -> str:
    """The damping form of the rubber of `params` (lp_model.LPParams): a key of RUBBER_FORMS."""
    if params.chain is not None:
        return "chain"
    return "viscous" if params.loss_factor is None else "hysteretic"


def inactive(params, key: str, *, linear: bool = False) -> Inactive | None:
    """Why parameter `key` (a dotted key, DESIGN 2) does not act on the model `params`
    (lp_model.LPParams), or None where it acts; `linear`: the model is read linearised only."""
    if key in RUBBER_KEYS:
        form = rubber_form(params)
        if key not in RUBBER_FORMS[form]:
            shared = set.intersection(*(set(keys) for keys in RUBBER_FORMS.values()))
            instead = tuple(k for k in RUBBER_FORMS[form] if k not in shared)
            return Inactive(f"the rubber is {form} ({', '.join(instead)}), so {key} has no effect", instead)
    if key.startswith("decoupler.") and params.decoupler is None:
        return Inactive(f"the set has no decoupler, so {key} has no effect")
    if linear and key in NONLINEAR_ONLY:
        return Inactive(f"the linearised model does not depend on {key}")
    return None
