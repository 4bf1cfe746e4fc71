"""The mounts the export tests use: the example mount (hem_cli.synthetic.EXAMPLE_MOUNT) with each
contact law, its hysteretic rubber as the viscous damper that dissipates as much at 10 Hz (the
FMU's time domain has no hysteretic form), as LPParams and as a parameter file."""

import dataclasses

from hem_cli.core.lp_model import viscous_equivalent
from hem_cli.synthetic import RESISTANCE_CONTACT
from hem_cli.synthetic.measured import true_params

EXAMPLE = viscous_equivalent(true_params(), 10.0)  # the decoupler at its stop, default constants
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
    path.write_text(
        f"schema: hem.params/1\nmount: {{name: example-{d.contact}}}\n"
        f"rubber: {{Kr: {p.Kr!r} N/m, Br: {p.Br!r} N*s/m}}\n"
        f"chamber: {{C1: {p.C1!r} m^5/N, C2: {p.C2!r} m^5/N, Ap: {p.Ap!r} m^2}}\n"
        f"inertia_track: {{Ii: {p.Ii!r} kg/m^4, Ri1: {p.Ri1!r} N*s/m^5, Ri2: {p.Ri2!r} N*s^2/m^8}}\n"
        f"decoupler:\n  Id: {d.Id!r} kg/m^4\n  Rd1: {d.Rd1!r} N*s/m^5\n  Rd2: {d.Rd2!r} N*s^2/m^8\n"
        f"  Ad: {d.Ad!r} m^2\n  gap: {d.gap!r} m\n  contact: {d.contact}\n"
        f"  E: {d.E!r} {UNITS['E'][d.contact]}\n  gamma: {d.gamma!r}\n")
    return path
