"""The LP model's equations once, as sympy expressions, rendered to C for the FMU.

The same equations as `hem_cli.core.lp_model` (DESIGN 4.2, the module docstring there) and the
compiled kernels, in the state the FMU integrates, z = (V, Qi[, Qd, xd]):

    V [m^3]     the fluid volume moved from the upper to the lower chamber, dV/dt = Qi + Qd
    P1 = (Ap x - V) / C1,   P2 = V / C2          (the invariant C1 P1 + C2 P2 - Ap x = 0, gauge zero)
    Ii dQi/dt = P1 - P2 - (Ri1 + Ri2 |Qi|) Qi
    Id dQd/dt = P1 - P2 - (Rd1 + Rd2 |Qd| + Rinf) Qd - Pc,     dxd/dt = Qd / Ad
    F = Kr x + Br dx/dt + Ap P1                                                   |xd| >= gap
    F = Kr x + Br dx/dt + (Ap - Ad)(P1 - P2) + Ap P2 + Ad (Rd1 + Rd2 |Qd|) Qd     |xd| <  gap

with the contact law's (Rinf, Pc) of `lp_model._contact` / `_stop_pressure`; for a rubber that is
a Maxwell chain (`core.rubber`, scaled to the set's Kr as the LP model does), n branch states u_j
after the fluid's: tau_j du_j/dt = x - u_j, with Kr = K_inf, Br = 0 and the rubber's force
K_inf x + sum_j k_j (x - u_j) (the parameters k1..kn, tau1..taun). A chamber wall chain
(`core.wall`, chamber.C1_chain) adds m states w_j after those, the branches' relaxed wall volumes
[m^3]: with the wall's volume V_w = Ap x - V,

    P1 = V_w / C1 + sum_j kw_j (V_w - w_j),     tauw_j dw_j/dt = V_w - w_j

(the branch pressure sigma_j = kw_j (V_w - w_j) of `core.wall`: d sigma_j/dt = kw_j dV_w/dt -
sigma_j / tauw_j), the parameters kw1..kwm [N/m^5], tauw1..tauwm [s] after the rubber chain's.
The order of p[] is fixed: Kr, Br, Ap, C1, C2, Ii, Ri1, Ri2, then the decoupler's Id, Rd1, Rd2,
Ad, gap, E, gamma (with a decoupler), the cavitation model's G, s0, eps (with one), the rubber
chain's k1.., tau1.. (with one), the wall chain's kw1.., tauw1.. (with one). With the cavitation
model (`core.cavitation`) the upper chamber's liquid balance is C1 P1 - dV(P1) = Ap x - V, dV the
gas-vapour bubble's volume released from rest: P1 is its root, `hem_p1` (a safeguarded Newton
iteration in C; the left side increases strictly with P1), with dP1/dV = -1 / (C1 + C_g(P1)) and
dP1/dx = Ap / (C1 + C_g(P1)) for the Jacobian; P2 = V / C2 as before. V rather than P1 is the
state so that the pressures follow the displacement x itself: only x, never its integral, drives
the chambers, and dx/dt enters only the rubber's damper. `c_source` renders the right-hand side,
its analytic Jacobian d(dz/dt)/dz (sympy's derivatives of the same expressions) and the outputs
(F, P1, P2, Qi, Qd, xd) as C functions over a parameter array p[] in the order of `parameters`.
A test compiles them and checks them against `lp_model.rhs` and `lp_model.force` to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from hem_cli.core.lp_model import CONTACT_LAWS, STOP_SMOOTH, LPParams, time_domain_rubber
from hem_cli.core.rubber import MaxwellChain

__all__ = ["Parameter", "parameters", "state_names", "c_source", "wall_branches", "OUTPUTS"]

OUTPUTS = ("F", "P1", "P2", "Qi", "Qd", "xd")


@dataclass(frozen=True)
class Parameter:
    """An FMU parameter: name, SI unit (FMI spelling), description, value from the set."""

    name: str
    unit: str
    description: str
    value: float


def branches(p: LPParams) -> int:
    """The number of the rubber chain's branches in the FMU (0: a viscous rubber); InputError for a
    hysteretic rubber (no time-domain form)."""
    form = time_domain_rubber(p, "export fmu")
    return len(form.k) if isinstance(form, MaxwellChain) else 0


def wall_branches(p: LPParams) -> int:
    """The number of the chamber wall chain's branches in the FMU (0: the static C1)."""
    return 0 if p.wall is None else len(p.wall.k)


def parameters(p: LPParams) -> list[Parameter]:
    """The model's parameters in the order of the C array p[] (module docstring: the decoupler's only
    when it has one, then the cavitation model's constants when it has one, the rubber chain's k_j,
    tau_j, then the wall chain's kw_j, tauw_j)."""
    form = time_domain_rubber(p, "export fmu")
    chain = form if isinstance(form, MaxwellChain) else None
    out = [
        Parameter("Kr", "N/m", "rubber stiffness (with a chain: its equilibrium stiffness K_inf)",
                  chain.K_inf if chain else p.Kr),
        Parameter("Br", "N.s/m", "rubber viscous damping (0 with a chain)", 0.0 if chain else p.Br),
        Parameter("Ap", "m2", "effective pumping area", p.Ap),
        Parameter("C1", "m5/N", "upper chamber compliance", p.C1),
        Parameter("C2", "m5/N", "lower chamber compliance", p.C2),
        Parameter("Ii", "kg/m4", "inertia-track inertance", p.Ii),
        Parameter("Ri1", "N.s/m5", "inertia-track linear resistance", p.Ri1),
        Parameter("Ri2", "N.s2/m8", "inertia-track quadratic resistance", p.Ri2),
    ]
    d = p.decoupler
    if d is not None:
        E_unit = "N.s/m5" if d.contact == "resistance" else "Pa"
        gamma_text = {"stop": "damping ratio of the stop", "resistance": "exponent of the contact resistance",
                      "spring": "exponent of the contact spring (odd)"}[d.contact]
        out += [
            Parameter("Id", "kg/m4", "decoupler inertance", d.Id),
            Parameter("Rd1", "N.s/m5", "decoupler linear resistance", d.Rd1),
            Parameter("Rd2", "N.s2/m8", "decoupler quadratic resistance", d.Rd2),
            Parameter("Ad", "m2", "decoupler plate area", d.Ad),
            Parameter("gap", "m", "half free travel of the plate", d.gap),
            Parameter("E", E_unit, f"contact constant of the {d.contact} law", d.E),
            Parameter("gamma", "1", gamma_text, d.gamma),
        ]
    c = p.cavitation
    if c is not None:
        out += [
            Parameter("G", "Pa.m3", "free gas of the bubble: V_a (p_atm - p_v)", c.G),
            Parameter("s0", "Pa", "absolute pressure at rest over the vapour pressure", c.s0),
            Parameter("eps", "Pa", "smoothing of the bubble law below the vapour pressure", c.eps),
        ]
    if chain is not None:
        out += [Parameter(f"k{j + 1}", "N/m", f"stiffness of the rubber chain's branch {j + 1}", v)
                for j, v in enumerate(chain.k)]
        out += [Parameter(f"tau{j + 1}", "s", f"relaxation time of the rubber chain's branch {j + 1}", v)
                for j, v in enumerate(chain.tau)]
    if p.wall is not None:
        out += [Parameter(f"kw{j + 1}", "N/m5", f"stiffness of the chamber wall chain's branch {j + 1} on 1/C1", v)
                for j, v in enumerate(p.wall.k)]
        out += [Parameter(f"tauw{j + 1}", "s", f"relaxation time of the chamber wall chain's branch {j + 1}", v)
                for j, v in enumerate(p.wall.tau)]
    return out


def state_names(has_decoupler: bool, branches: int = 0, walls: int = 0) -> tuple[str, ...]:
    fluid = ("V", "Qi", "Qd", "xd") if has_decoupler else ("V", "Qi")
    return fluid + tuple(f"u{j + 1}" for j in range(branches)) + tuple(f"w{j + 1}" for j in range(walls))


def _equations(contact: str | None, cavitation: bool = False, branches: int = 0, walls: int = 0):
    """(symbols, states, x, xdot, derivatives, outputs) as sympy objects; contact None: no decoupler;
    cavitation: with the cavitation model's bubble (P1 = hem_p1(...), module docstring); branches:
    the rubber chain's; walls: the chamber wall chain's (not with cavitation)."""
    import sympy as sp

    def absolute(v):  # Piecewise, so that its derivative is a Piecewise too (not sympy's sign)
        return sp.Piecewise((v, v >= 0), (-v, True))

    def sign(v):
        return sp.Piecewise((1, v > 0), (-1, v < 0), (0, True))

    UPow = _upow_class()

    names = ["Kr", "Br", "Ap", "C1", "C2", "Ii", "Ri1", "Ri2"]
    if contact is not None:
        names += ["Id", "Rd1", "Rd2", "Ad", "gap", "E", "gamma"]
    if cavitation:
        names += ["G", "s0", "eps"]
    names += [f"k{j + 1}" for j in range(branches)] + [f"tau{j + 1}" for j in range(branches)]
    names += [f"kw{j + 1}" for j in range(walls)] + [f"tauw{j + 1}" for j in range(walls)]
    P = dict(zip(names, sp.symbols(names, real=True)))
    x, xdot = sp.symbols("x xdot", real=True)
    z = sp.symbols(state_names(contact is not None, branches, walls), real=True)
    nf = len(z) - branches - walls
    u, wv = z[nf:nf + branches], z[nf + branches:]
    V, Qi = z[0], z[1]
    Vw = P["Ap"] * x - V  # the wall's volume
    if cavitation:
        if walls:
            raise ValueError("a wall chain with the cavitation model is not modelled")
        P1 = _p1_class()(x, V, P["C1"], P["Ap"], P["G"], P["s0"], P["eps"])
    else:
        P1 = Vw / P["C1"] + sum((P[f"kw{j + 1}"] * (Vw - wv[j]) for j in range(walls)), sp.Integer(0))
    P2 = V / P["C2"]
    dP = P1 - P2
    dQi = (dP - (P["Ri1"] + P["Ri2"] * absolute(Qi)) * Qi) / P["Ii"]
    rubber = P["Kr"] * x + P["Br"] * xdot + sum((P[f"k{j + 1}"] * (x - u[j]) for j in range(branches)), sp.Integer(0))
    chain = [(x - u[j]) / P[f"tau{j + 1}"] for j in range(branches)]
    chain += [(Vw - wv[j]) / P[f"tauw{j + 1}"] for j in range(walls)]
    if contact is None:
        Qd = xd = sp.Integer(0)
        derivatives = [Qi, dQi]
        F = rubber + P["Ap"] * P1
    else:
        Qd, xd = z[2], z[3]
        gap, E, gam, Ad, Id = P["gap"], P["E"], P["gamma"], P["Ad"], P["Id"]
        u = absolute(xd) / gap
        if contact == "stop":  # lp_model._stop_pressure
            pen = absolute(xd) - gap
            eps = STOP_SMOOTH * gap
            tau = 2 * gam * sp.sqrt(Id * Ad * gap / E)
            h = pen ** 2 / (pen ** 2 + eps ** 2)
            q = pen + tau * h * sign(xd) * Qd / Ad
            ramp = sp.Piecewise((0, q <= 0), (q ** 2 / (2 * eps), q < eps), (q - eps / 2, True))
            Rinf, Pc = sp.Integer(0), sp.Piecewise((sign(xd) * E / gap * ramp, pen > 0), (0, True))
        elif contact == "spring":
            Rinf, Pc = sp.Integer(0), E * sign(xd) * UPow(u, gam)
        else:
            Rinf, Pc = E * UPow(u, gam), sp.Integer(0)
        dQd = (dP - (P["Rd1"] + P["Rd2"] * absolute(Qd) + Rinf) * Qd - Pc) / Id
        derivatives = [Qi + Qd, dQi, dQd, Qd / Ad]
        F = sp.Piecewise((rubber + P["Ap"] * P1, absolute(xd) >= gap),
                         (rubber + (P["Ap"] - Ad) * dP + P["Ap"] * P2 + Ad * (P["Rd1"] + P["Rd2"] * absolute(Qd)) * Qd,
                          True))
    outputs = [F, P1, P2, Qi, Qd, xd]
    return [P[n] for n in names], z, x, xdot, derivatives + chain, outputs


def _gas_compliance(P1, G, s0, eps):
    """C_g(P1) of `core.cavitation.gas_release` as a sympy expression."""
    import sympy as sp

    s = s0 + P1
    r = sp.sqrt(s ** 2 + 4 * eps ** 2)
    se = sp.Piecewise(((s + r) / 2, s >= 0), (2 * eps ** 2 / (r - s), True))
    return G / (se * r)


@lru_cache(maxsize=1)
def _p1_class():
    """P1(x, V, C1, Ap, G, s0, eps), the root of C1 P1 - dV(P1) = Ap x - V, as a sympy function
    with its derivatives in x and V (implicit differentiation); printed as the C function hem_p1."""
    import sympy as sp

    class P1f(sp.Function):
        nargs = 7

        def fdiff(self, argindex=1):
            x, V, C1, Ap, G, s0, eps = self.args
            C = C1 + _gas_compliance(self, G, s0, eps)
            if argindex == 1:
                return Ap / C
            if argindex == 2:
                return -1 / C
            raise ValueError("P1 is differentiated in x and V only")

    return P1f


_HEM_P1_C = """
static double hem_seff(double s, double eps, double *r)
{
    *r = sqrt(s * s + 4.0 * eps * eps);
    return s >= 0.0 ? 0.5 * (s + *r) : 2.0 * eps * eps / (*r - s);
}

/* The upper chamber's pressure P1 with the cavitation model's bubble: the root of
   h(P) = C1 P - (G / s_eff(s0 + P) - G / s_eff(s0)) - (Ap x - V), h' = C1 + C_g(P) > 0
   (hem_cli.core.cavitation), by Newton's method kept inside a bracket that halves where a step
   leaves it. */
static double hem_p1(double x, double V, double C1, double Ap, double G, double s0, double eps)
{
    double r0, r;
    const double V0 = G / hem_seff(s0, eps, &r0);
    const double rhs = Ap * x - V;
    double lo = -s0 - 1.0, hi = rhs / C1 > 0.0 ? rhs / C1 : 0.0, P;
    while (C1 * lo - (G / hem_seff(s0 + lo, eps, &r) - V0) - rhs > 0.0) lo = 2.0 * lo - 1.0;
    while (C1 * hi - (G / hem_seff(s0 + hi, eps, &r) - V0) - rhs < 0.0) hi = 2.0 * hi + 1.0;
    P = rhs / C1;
    if (!(P > lo && P < hi)) P = 0.5 * (lo + hi);
    for (int it = 0; it < 200; it++) {
        const double se = hem_seff(s0 + P, eps, &r);
        const double h = C1 * P - (G / se - V0) - rhs;
        if (h > 0.0) hi = P; else lo = P;
        double Pn = P - h / (C1 + G / (se * r));
        if (!(Pn > lo && Pn < hi)) Pn = 0.5 * (lo + hi);
        if (fabs(Pn - P) <= 1e-14 * (fabs(P) + s0)) return Pn;
        P = Pn;
    }
    return P;
}
"""


@lru_cache(maxsize=1)
def _upow_class():
    """u^gamma for u >= 0 as a sympy function whose derivative is gamma u^(gamma - 1) (sympy's own
    power rule writes gamma u^gamma / u, which is 0/0 at u = 0, where the plate is centred).
    Printed as C's pow."""
    import sympy as sp

    class UPow(sp.Function):
        nargs = 2

        def fdiff(self, argindex=1):
            u, g = self.args
            if argindex == 1:
                return g * UPow(u, g - 1)
            return UPow(u, g) * sp.log(u)

    return UPow


def _ccode(expr) -> str:
    import sympy as sp

    return sp.ccode(expr, standard="c99", user_functions={"UPow": "pow", "P1f": "hem_p1"})


def _c_body(symbols, exprs, target: str) -> str:
    """C statements assigning target[i] = exprs[i], common subexpressions shared."""
    import sympy as sp

    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"), optimizations="basic")
    lines = [f"    const double {sym} = {_ccode(expr)};" for sym, expr in replacements]
    lines += [f"    {target}[{i}] = {_ccode(expr)};" for i, expr in enumerate(reduced)]
    return "\n".join(lines)


def c_source(contact: str | None, cavitation: bool = False, branches: int = 0, walls: int = 0) -> str:
    """C functions of the model with the given contact law (None: no decoupler), the cavitation
    model's bubble or not, rubber chain branches (0: a viscous rubber) and wall chain branches (0:
    the static C1)::

        void hem_rhs(const double *p, double x, const double *z, double *dz);        dz/dt
        void hem_jacobian(const double *p, double x, const double *z, double *J);    J[i*NX + j] = d dz_i / d z_j
        void hem_outputs(const double *p, double x, double xdot, const double *z, double *y);   y = OUTPUTS

    and #define HEM_NX (states), HEM_NP (parameters), HEM_NFLUID (the fluid's states, the first),
    HEM_NBRANCH (the chain's, after them), HEM_TAU (the index of tau1 in p[]), HEM_NWALL (the wall
    chain's states, after the rubber chain's) and HEM_TAUW (the index of tauw1 in p[]); cavitation:
    with the helper hem_p1."""
    import sympy as sp

    if contact is not None and contact not in CONTACT_LAWS:
        raise ValueError(f"contact law {contact!r}")
    branches, walls = int(branches), int(walls)
    params, z, x, xdot, dz, outputs = _equations(contact, cavitation, branches, walls)
    unpack_p = "\n".join(f"    const double {s} = p[{i}];" for i, s in enumerate(params))
    unpack_z = "\n".join(f"    const double {s} = z[{i}];" for i, s in enumerate(z))
    jac = [sp.diff(f, v) for f in dz for v in z]

    def function(signature, body):
        return f"{signature}\n{{\n{unpack_p}\n{unpack_z}\n{body}\n}}\n"

    law = "no decoupler" if contact is None else f"decoupler with the {contact} contact law"
    return (f"/* Generated by hem_cli.export.equations from the LP model's equations ({law}). */\n"
            f"#define HEM_NX {len(z)}\n#define HEM_NP {len(params)}\n"
            f"#define HEM_NFLUID {len(z) - branches - walls}\n#define HEM_NBRANCH {branches}\n"
            f"#define HEM_TAU {len(params) - branches - 2 * walls}  /* tau1 in p[] */\n"
            f"#define HEM_NWALL {walls}\n#define HEM_TAUW {len(params) - walls}  /* tauw1 in p[] */\n"
            f"#define HEM_XD {3 if contact is not None else -1}  /* the plate's state, -1: none */\n"
            f"#define HEM_GAP {12 if contact is not None else -1}  /* gap in p[] */\n"
            f"#define HEM_AP 2\n#define HEM_STOP {int(contact == 'stop')}\n\n"
            + (_HEM_P1_C + "\n" if cavitation else "")
            + function("static void hem_rhs(const double *p, double x, const double *z, double *dz)",
                       _c_body(list(z), dz, "dz"))
            + "\n" + function("static void hem_jacobian(const double *p, double x, const double *z, double *J)",
                              _c_body(list(z), jac, "J"))
            + "\n" + function("static void hem_outputs(const double *p, double x, double xdot, const double *z, double *y)",
                              _c_body(list(z), outputs, "y")))
