"""A seeded family of plausible SYNTHETIC mounts, for testing and timing the LP solver on mounts
it was not tuned on.

`family(n, contact, seed)` draws n parameter sets by a Latin hypercube (scipy.stats.qmc, seeded)
over the ranges below, so every range is covered to both ends (each of the n strata of each
range holds one mount). Scale parameters are log-uniform; Ri2 and Rd2, which may be zero, and
the exponents are uniform. SI units.
"""

from __future__ import annotations

import numpy as np

from hem_cli.core.lp_model import CONTACT_LAWS, Decoupler, LPParams, stop_defaults

# name: (low, high, log-uniform)
RANGES = {
    "Kr": (2e5, 6e5, True),  # N/m
    "Br": (100.0, 600.0, True),  # N s/m
    "Ap": (3e-3, 9e-3, True),  # m^2
    "C1": (1e-10, 4e-10, True),  # m^5/N
    "C2_over_C1": (300.0, 3000.0, True),
    "Ii": (1e6, 4e6, True),  # kg/m^4
    "Ri1": (2e7, 2e8, True),  # N s/m^5
    "Ri2": (0.0, 5e11, False),  # N s^2/m^8
    "Id": (5e3, 3e4, True),  # kg/m^4
    "Rd1": (1e6, 1e7, True),  # N s/m^5
    "Rd2": (0.0, 2e10, False),  # N s^2/m^8
    "Ad": (5e-4, 2e-3, True),  # m^2
    "gap": (0.3e-3, 1.5e-3, True),  # m
}
# contact law: (E low, E high, gamma low, gamma high); the stop's E as a factor on its default
CONTACT_RANGES = {
    "resistance": (1e7, 1e10, 5.0, 30.0),  # E [N s/m^5], exponent
    "spring": (1e5, 1e7, 3.0, 11.0),  # E [Pa], odd exponent
    "stop": (0.3, 3.0, 0.5, 2.0),  # E / stop_defaults E, damping ratio
}


def family(n: int, contact: str, seed: int = 2006) -> list[LPParams]:
    """n SYNTHETIC mounts with a decoupler of the given contact law (one of CONTACT_LAWS)."""
    from scipy.stats import qmc

    if contact not in CONTACT_LAWS:
        raise ValueError(f"contact {contact!r}: expected one of {CONTACT_LAWS}")
    names = list(RANGES)
    u = qmc.LatinHypercube(d=len(names) + 2, seed=seed).random(n)
    lo = np.array([RANGES[k][0] for k in names])
    hi = np.array([RANGES[k][1] for k in names])
    log = np.array([RANGES[k][2] for k in names])
    safe_lo = np.where(log, lo, 1.0)
    v = np.where(log, safe_lo * (hi / safe_lo) ** u[:, :-2], lo + (hi - lo) * u[:, :-2])
    Elo, Ehi, glo, ghi = CONTACT_RANGES[contact]
    E = Elo * (Ehi / Elo) ** u[:, -2]
    gamma = glo + (ghi - glo) * u[:, -1]
    out = []
    for i in range(n):
        p = dict(zip(names, map(float, v[i])))
        g = float(gamma[i])
        e = float(E[i])
        if contact == "spring":
            g = float(2 * int(np.clip(np.round((g - 1) / 2), 1, 5)) + 1)  # 3, 5, ..., 11
        elif contact == "stop":
            e *= stop_defaults(p["Ap"], p["C1"])[0]
        d = Decoupler(Id=p["Id"], Rd1=p["Rd1"], Rd2=p["Rd2"], Ad=p["Ad"], gap=p["gap"], E=e,
                      gamma=g, contact=contact)
        out.append(LPParams(Kr=p["Kr"], Br=p["Br"], Ap=p["Ap"], C1=p["C1"],
                            C2=p["C2_over_C1"] * p["C1"], Ii=p["Ii"], Ri1=p["Ri1"], Ri2=p["Ri2"],
                            decoupler=d))
    return out
