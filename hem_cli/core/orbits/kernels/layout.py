"""The packed parameters `par` and the state layout of the compiled kernels (`orbits.kernels`).

Packed parameters `par` (float64[NPAR], made by `pack`), indexed by the P_* constants below
(numba reads module-level ints as compile-time constants): the parameters Kr .. gamma, the
contact law (RESISTANCE, SPRING, STOP) and has_decoupler (1.0 / 0.0), and derived ones that the
step's inner loops multiply by instead of dividing (the elimination of `elimination.solve_shifted`
measured 15 -> 6 ns per call): a = 1 + C1/C2, Ap/C2, 1/Ii, 1/C1, 1/Id, 1/Ad, 1/gap, E gamma/gap,
1/C2 and the stop's time constant tau = 2 gamma sqrt(Id Ad gap / E) [s]; then the cavitation
model's flag (1.0 / 0.0) and constants G [Pa m^3], s0 [Pa], eps [Pa] (`core.cavitation`); then
the wall's branch count NW and K_g, and its 2 NW constants (par[P_WALL + j] = k_j,
par[P_WALL + NW + j] = 1 / tau_j, par[P_KG] = 1/C1 + sum k_j; `rhs`). The entry points
(`parallel.march`, `march_adaptive`, `newton`, `record`) take one `par` for all their points or
one row per point, (n, NPAR + 2 NW) (`parallel.per_point`); the `rows` kernels one row per
point: the points of several parameter sets of the same structure (and wall branch count) solved
in one call, as a study's batch of variants is.

State layout (offsets into y; `n_states` its length): Y_P1, Y_QI, Y_QD, Y_XD = 0..3 the fluid's
(P1, Qi, Qd, xd) [Pa, m^3/s, m^3/s, m] (Qd, xd stay zero without a decoupler), then from Y_WALL
the wall chain's branch pressures sigma_j [Pa] (`core.wall`), one a branch (a branch with k_j = 0
stays at zero), NW = par[P_NW] of them. The shot states are the first `shot_states` (2 or 4
without a wall; all with one).

The kernels are compiled with FASTMATH: fused multiply-adds allowed (and nothing else of
fastmath): about 7 % less time per step with sensitivities and harmonics (in-process A/B);
results change in the last digits only. Helpers that take arrays but never allocate are compiled
without numba's reference counting (_nrt=False): a call with array arguments otherwise costs
atomic increfs and decrefs of each, on cache lines the threads share (par): measured 60 ns per
call of the right-hand side, 13 ns without.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FASTMATH = {"contract"}
(P_KR, P_AP, P_C1, P_C2, P_II, P_RI1, P_RI2, P_ID, P_RD1, P_RD2, P_AD, P_GAP, P_E, P_EXP, P_LAW, P_HAS_DEC,
 P_A, P_AP_C2, P_INV_II, P_INV_C1, P_INV_ID, P_INV_AD, P_INV_GAP, P_E_EXP_GAP, P_INV_C2, P_TAU,
 P_CAV, P_CAV_G, P_CAV_S0, P_CAV_EPS, P_NW, P_KG) = range(32)
NPAR = 32  # the fixed part; the wall's 2 NW values follow from P_WALL
P_WALL = NPAR
RESISTANCE, SPRING, STOP = 0.0, 1.0, 2.0  # par[P_LAW]
Y_P1, Y_QI, Y_QD, Y_XD = 0, 1, 2, 3  # the state layout (module docstring)
Y_WALL = 4


def pack(Kr, Ap, C1, C2, Ii, Ri1, Ri2, Id, Rd1, Rd2, Ad, gap, E, gamma, law, has_decoupler,
         cavitation=None, wall=None):
    """The packed parameter array `par` of the kernels (see the module docstring); cavitation:
    a `core.cavitation.Cavitation`, or None (no bubble); wall: a `core.wall.WallChain`, or None
    (the static C1)."""
    base = [Kr, Ap, C1, C2, Ii, Ri1, Ri2, Id, Rd1, Rd2, Ad, gap, E, gamma, law, has_decoupler]
    derived = [1.0 + C1 / C2, Ap / C2, 1.0 / Ii, 1.0 / C1, 1.0 / Id, 1.0 / Ad, 1.0 / gap,
               E * gamma / gap, 1.0 / C2, 2.0 * gamma * math.sqrt(Id * Ad * gap / E) if E > 0 else 0.0]
    cav = [0.0, 0.0, 1.0, 1.0] if cavitation is None else [1.0, cavitation.G, cavitation.s0, cavitation.eps]
    k, itau = wall_branches(wall)
    kg = 1.0 / C1 + float(np.sum(k))
    return np.array(base + derived + cav + [float(k.size), kg] + list(k) + list(itau), dtype=float)


def wall_branches(wall):
    """(k_j, 1 / tau_j) of the wall chain's branches (the kernels' states), as arrays."""
    if wall is None:
        return np.zeros(0), np.zeros(0)
    return np.asarray(wall.k, float), 1.0 / np.asarray(wall.tau, float)


def n_states(par) -> int:
    """The length of the state y (module docstring: the layout); par one set's or one row a point's."""
    return Y_WALL + (np.shape(par)[-1] - NPAR) // 2  # the wall's 2 NW constants follow the fixed part


def shot_states(par) -> int:
    """The states the shooting solves for, the first of y, for one set's par (NPAR + 2 NW,):
    (P1, Qi) or the fluid's four without a wall, all with one (Qd, xd then zero without a
    decoupler: multipliers 1, see `live_states`)."""
    if n_states(par) > Y_WALL:
        return n_states(par)
    return 4 if par[P_HAS_DEC] != 0.0 else 2


def live_states(par) -> np.ndarray:
    """The indices of the states that evolve (the Floquet multipliers'), for one set's par: the
    shot ones less Qd and xd where there is no decoupler."""
    idx = np.arange(shot_states(par))
    if par[P_HAS_DEC] == 0.0:
        idx = idx[(idx != Y_QD) & (idx != Y_XD)]
    return idx



@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def state_length(par):
    """The length of the state y (`n_states`)."""
    return Y_WALL + int(par[P_NW])

