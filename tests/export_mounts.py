"""The mounts the export tests use: the example mount (hem_cli.synthetic.EXAMPLE_MOUNT) with each
contact law and its rubber as the viscous damper that dissipates as much as 4 deg at 10 Hz (the
exports' tests written for a viscous rubber), and CHAIN, the example mount with its rubber the
Maxwell chain of 4 deg (hem stiffness's default), as LPParams and as a parameter file."""

import dataclasses
import math

from hem_cli.core.lp_model import viscous_equivalent
from hem_cli.core.rubber import fit_loss_angle
from hem_cli.synthetic import EXAMPLE_MOUNT, RESISTANCE_CONTACT
from hem_cli.synthetic.measured import true_params

_HYSTERETIC = dataclasses.replace(true_params(), Br=0.0, chain=None, loss_factor=EXAMPLE_MOUNT["loss_factor"])
EXAMPLE = viscous_equivalent(_HYSTERETIC, 10.0)  # the decoupler at its stop, default constants
CHAIN = dataclasses.replace(EXAMPLE, Br=0.0, chain=fit_loss_angle(math.radians(4.0), EXAMPLE.Kr, 10.0).chain)
LAWS = {
    "stop": EXAMPLE,
    "resistance": dataclasses.replace(EXAMPLE, decoupler=dataclasses.replace(
        EXAMPLE.decoupler, contact="resistance", **RESISTANCE_CONTACT)),
    "spring": dataclasses.replace(EXAMPLE, decoupler=dataclasses.replace(
        EXAMPLE.decoupler, contact="spring", E=2e5, gamma=9.0)),  # the README's spring law example
}
UNITS = {"E": {"stop": "Pa", "spring": "Pa", "resistance": "N*s/m^5"}}


def write_set(path, p):
    """A hem.params/1 file of `p` (LPParams with a decoupler)."""
    d = p.decoupler
    c = p.chain
    rubber = (f"rubber: {{Kr: {p.Kr!r} N/m, Br: {p.Br!r} N*s/m}}\n" if c is None else
              f"rubber:\n  Kr: {p.Kr!r} N/m\n  damping: chain\n  chain:\n    K_inf: {c.K_inf!r} N/m\n"
              f"    k: {{value: {list(c.k)!r}, unit: N/m}}\n    tau: {{value: {list(c.tau)!r}, unit: s}}\n"
              f"    frequency: {c.f_ref!r} Hz\n")
    path.write_text(
        f"schema: hem.params/1\nmount: {{name: example-{d.contact}}}\n"
        + rubber +
        f"chamber: {{C1: {p.C1!r} m^5/N, C2: {p.C2!r} m^5/N, Ap: {p.Ap!r} m^2}}\n"
        f"inertia_track: {{Ii: {p.Ii!r} kg/m^4, Ri1: {p.Ri1!r} N*s/m^5, Ri2: {p.Ri2!r} N*s^2/m^8}}\n"
        f"decoupler:\n  Id: {d.Id!r} kg/m^4\n  Rd1: {d.Rd1!r} N*s/m^5\n  Rd2: {d.Rd2!r} N*s^2/m^8\n"
        f"  Ad: {d.Ad!r} m^2\n  gap: {d.gap!r} m\n  contact: {d.contact}\n"
        f"  E: {d.E!r} {UNITS['E'][d.contact]}\n  gamma: {d.gamma!r}\n")
    return path
