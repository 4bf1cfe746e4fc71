"""The parameters of a mount: one table that the loader, the checks, the tables and the fits read.

Each row is one quantity of a parameter set (DESIGN section 2), by its dotted key:

- `unit`: the canonical SI unit the set stores it in (`"1"`: dimensionless). `decoupler.E` has
  the unit of the contact law it belongs to (`params.E_UNIT`); the row gives the resistance
  law's.
- `display`: the engineering unit tables show it in (None: the unit depends on the contact law).
- `sign`: `"positive"`, `"non-negative"` or None (any sign: the Ogden constants). The lumped
  model (`lp_model.validate_params`) and the physical checks of a set (`sanity`) refuse a value
  of the wrong sign; calibration keeps a fitted value within it.
- `name`: the parameter's short name, which is its field in `lp_model.LPParams` or
  `lp_model.Decoupler` and the name `calibrate --free` takes; None for what the LP model does
  not have.
- `plausible`: (low, high) in `unit` of |value| for a plausible engine mount (`sanity.implausible`
  warns outside it), None where there is no such range or it depends on the contact law (E and
  gamma: `sanity.PLAUSIBLE_CONTACT`). The ranges reach at least a decade beyond the seeded family
  of mounts (`hem_cli.synthetic.family`), quoted in the comments.
- `is_list`: the value is a list (the Ogden terms, the chain's branches), not one number.
- `forms`: the rubber damping forms (RUBBER_FORMS, `rubber.damping`) the key belongs to; None:
  every form. A set holds one form: the keys of the others are not used (`keys_of_form`).

The order of the rows is the order of a written parameter file.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Parameter", "PARAMETERS", "RUBBER_FORMS", "by_key", "by_name", "keys_with_sign", "keys_of_form"]

# the rubber's damping forms (core.rubber), the value of rubber.damping; the first is the default of
# `hem stiffness`
RUBBER_FORMS = ("chain", "viscous", "hysteretic", "fractional")


@dataclass(frozen=True)
class Parameter:
    """One row of the parameter table (see the module docstring for the fields)."""

    key: str
    unit: str
    display: str | None
    sign: str | None
    description: str
    name: str | None = None
    plausible: tuple[float, float] | None = None
    is_list: bool = False
    forms: tuple[str, ...] | None = None

    @property
    def in_decoupler(self) -> bool:
        """The parameter belongs to the decoupler (an `lp_model.Decoupler` field)."""
        return self.key.startswith("decoupler.")


PARAMETERS: tuple[Parameter, ...] = (
    Parameter("mount.preload", "N", "N", "non-negative", "static load the mount carries (compression), for the "
              "chambers' static pressure (core.cavitation)", plausible=(0.0, 1e5)),  # a car's engine mount: 1..5 kN
    Parameter("rubber.ogden.mu", "Pa", "MPa", None, "Ogden moduli mu_n (DESIGN 4.1)",
              plausible=(0.0, 1e9), is_list=True),  # Ogden 1972: 1.2e3..6.3e5
    Parameter("rubber.ogden.alpha", "1", "1", None, "Ogden exponents alpha_n",
              plausible=(1e-2, 1e2), is_list=True),  # 1.3..5
    Parameter("rubber.ogden.mu0", "Pa", "MPa", None, "initial shear modulus 0.5 sum mu_n alpha_n",
              plausible=(1e4, 1e8)),  # 0.01..100 MPa (rubbers 0.1..10 MPa)
    Parameter("rubber.Ks", "N/m", "N/mm", "positive", "static stiffness of the rubber spring",
              plausible=(1e3, 1e8)),  # 1 N/mm .. 100 kN/mm
    Parameter("rubber.dynamic_factor", "1", "1", "positive", "Kr / Ks"),
    Parameter("rubber.Kr", "N/m", "N/mm", "positive", "dynamic rubber stiffness", name="Kr",
              plausible=(1e3, 1e8)),  # family 2e5..6e5
    Parameter("rubber.Br", "N*s/m", "N*s/m", "non-negative", "viscous rubber damping", name="Br",
              plausible=(1e-1, 1e5), forms=("viscous",)),  # family 100..600
    Parameter("rubber.loss_factor", "1", "1", "non-negative", "hysteretic rubber loss factor eta (replaces Br)",
              name="loss_factor", plausible=(1e-4, 2.0), forms=("hysteretic",)),  # rubbers 0.05..0.3
    Parameter("rubber.chain.K_inf", "N/m", "N/mm", "non-negative", "equilibrium (w -> 0) stiffness of the "
              "rubber's Maxwell chain", plausible=(1e2, 1e8), forms=("chain",)),
    Parameter("rubber.chain.k", "N/m", "N/mm", "non-negative", "branch stiffnesses k_j of the Maxwell chain",
              plausible=(0.0, 1e8), is_list=True, forms=("chain",)),
    Parameter("rubber.chain.tau", "s", "s", "positive", "relaxation times tau_j of the chain's branches",
              plausible=(1e-7, 1e3), is_list=True, forms=("chain",)),  # 0.01 Hz..10 kHz: 1.6e-5..16 s
    Parameter("rubber.chain.frequency", "Hz", "Hz", "positive", "reference frequency of the chain: rubber.Kr "
              "= |K*| there (the chain's scale)", plausible=(1e-2, 1e4), forms=("chain", "fractional")),
    Parameter("rubber.chain.loss_angle", "rad", "deg", "positive", "the chain's loss angle at its reference frequency "
              "(optional: the branches scaled to it, MaxwellChain.with_loss_angle)", name="loss_angle",
              plausible=(1e-3, 0.5), forms=("chain",)),
    Parameter("rubber.fractional.K0", "N/m", "N/mm", "positive", "static stiffness of the fractional Zener rubber",
              plausible=(1e3, 1e8), forms=("fractional",)),
    Parameter("rubber.fractional.K1", "N/m", "N/mm", "non-negative", "rise to the instantaneous stiffness K0 + K1",
              plausible=(0.0, 1e9), forms=("fractional",)),
    Parameter("rubber.fractional.tau", "s", "s", "positive", "relaxation time of the fractional Zener rubber",
              plausible=(1e-7, 1e3), forms=("fractional",)),
    Parameter("rubber.fractional.alpha", "1", "1", "positive", "fractional order, 0 < alpha < 1",
              forms=("fractional",)),
    Parameter("fluid.density", "kg/m^3", "kg/m^3", "positive", "density of the fluid",
              plausible=(1e2, 1e4)),  # water-glycol 1070
    Parameter("fluid.viscosity", "Pa*s", "mPa*s", "positive", "dynamic viscosity of the fluid",
              plausible=(1e-5, 1e1)),  # 5e-3
    Parameter("fluid.vapour_pressure", "Pa", "kPa", "non-negative", "vapour pressure of the fluid, below which "
              "the upper chamber cavitates (core.cavitation)", plausible=(0.0, 1e5)),  # water-glycol 1.8e3 at 20 C
    Parameter("chamber.C1", "m^5/N", "mm^5/N", "positive", "upper chamber compliance", name="C1",
              plausible=(1e-13, 1e-7)),  # family 1e-10..4e-10; the FE spring 1.7e-11
    Parameter("chamber.C2", "m^5/N", "mm^5/N", "positive", "lower chamber compliance", name="C2",
              plausible=(1e-11, 1e-4)),  # family 3e-8..1.2e-6
    Parameter("chamber.Ap", "m^2", "mm^2", "positive", "effective pumping area", name="Ap",
              plausible=(1e-5, 1e-1)),  # family 3e-3..9e-3
    Parameter("chamber.C1_chain.k", "N/m^5", "N/mm^5", "non-negative", "the chamber wall's Maxwell branches on 1/C1 "
              "(core.wall): K_w* = 1/C1 + sum k_j jw tau_j / (1 + jw tau_j)", is_list=True),
    Parameter("chamber.C1_chain.tau", "s", "ms", "positive", "the wall branches' relaxation times tau_j",
              is_list=True),
    Parameter("chamber.gas_volume", "m^3", "mm^3", "positive", "free gas in the upper chamber at atmospheric "
              "pressure, for chamber.cavitation: model (core.cavitation; default 0.1 cm^3)",
              plausible=(1e-10, 1e-4)),  # 0.1 mm^3 .. 100 cm^3 (the default 1e-7)
    Parameter("inertia_track.Ii", "kg/m^4", "kg/m^4", "positive", "inertia-track inertance", name="Ii",
              plausible=(1e3, 1e9)),  # family 1e6..4e6
    Parameter("inertia_track.Ri1", "N*s/m^5", "N*s/m^5", "non-negative", "inertia-track linear resistance",
              name="Ri1", plausible=(1e4, 1e11)),  # family 2e7..2e8
    Parameter("inertia_track.Ri2", "N*s^2/m^8", "N*s^2/m^8", "non-negative",
              "inertia-track quadratic resistance (Ri2 |Qi| Qi)", name="Ri2",
              plausible=(0.0, 1e15)),  # family 0..5e11; tiny ones: sanity._quadratic
    Parameter("decoupler.Id", "kg/m^4", "kg/m^4", "positive", "fluid inertance past the decoupler plate",
              name="Id", plausible=(1e1, 1e7)),  # family 5e3..3e4
    Parameter("decoupler.Rd1", "N*s/m^5", "N*s/m^5", "non-negative", "decoupler linear resistance", name="Rd1",
              plausible=(1e3, 1e10)),  # family 1e6..1e7
    Parameter("decoupler.Rd2", "N*s^2/m^8", "N*s^2/m^8", "non-negative",
              "decoupler quadratic resistance (Rd2 |Qd| Qd)", name="Rd2",
              plausible=(0.0, 1e14)),  # family 0..2e10
    Parameter("decoupler.Ad", "m^2", "mm^2", "positive", "decoupler plate area", name="Ad",
              plausible=(1e-6, 1e-1)),  # family 5e-4..2e-3
    Parameter("decoupler.gap", "m", "mm", "positive", "half the plate's free travel (Delta of Eq. 13)",
              name="gap", plausible=(1e-5, 1e-2)),  # 0.01..10 mm (family 0.3..1.5 mm)
    Parameter("decoupler.E", "N*s/m^5", None, "non-negative",
              "contact constant (unit by contact law: the manual, Contact laws)", name="E"),
    # the LP model takes gamma = 0 (a constant resistance); a parameter set may not (sanity)
    Parameter("decoupler.gamma", "1", "1", "non-negative",
              "contact exponent, or the stop's damping ratio", name="gamma"),
)

by_key: dict[str, Parameter] = {p.key: p for p in PARAMETERS}
by_name: dict[str, Parameter] = {p.name: p for p in PARAMETERS if p.name is not None}


def keys_of_form(form: str) -> tuple[str, ...]:
    """The rubber keys a set of damping form `form` (RUBBER_FORMS) uses, in table order: its own and
    those of every form (rubber.Kr, ...); the keys of the other forms do not matter for it."""
    if form not in RUBBER_FORMS:
        raise ValueError(f"unknown rubber form {form!r}; one of {', '.join(RUBBER_FORMS)}")
    return tuple(p.key for p in PARAMETERS if p.key.startswith("rubber.") and (p.forms is None or form in p.forms))


def keys_with_sign(sign: str) -> tuple[str, ...]:
    """The keys whose `sign` is `sign` ("positive" or "non-negative"), in table order."""
    return tuple(p.key for p in PARAMETERS if p.sign == sign)
