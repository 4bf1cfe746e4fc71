"""Compiled (numba) time stepping of the LP model, one excitation point per call; the `rows`
kernels run a set of points and release the GIL, and `parallel` shares the points of a call out
over a few Python threads.

Used by `hem_cli.core.orbits`; see its docstring for the method. The kernels are scalar and
monomorphic (float64 arrays, int64 counts), compiled once per install (`cache=True`). Every point
is computed independently of the others, so results do not depend on the number of threads.

Modules, each on the one below it: `layout` (the packed parameters `par`, the state layout, the
compile flags), `rhs` (the right-hand side, its Jacobian entries, the transmitted force),
`elimination` (the stage's linear solve (I - c Jf) d = r), `harmonics` (the force's harmonics by
the trapezoidal rule), `sdirk` (the stage Newton, the step, the fixed-grid and the adaptive
march), `rows` (the entry points over a set of points: march, Newton shooting, record);
`compile_cache` stamps their on-disk caches with all their sources (a change to any recompiles
all). This package names what the rest of `orbits` uses.
"""

from hem_cli.core.orbits.kernels import compile_cache  # noqa: F401  (first: the caches' shared stamp)
from hem_cli.core.orbits.kernels.layout import (FASTMATH, NPAR, P_A, P_AD, P_AP, P_AP_C2, P_C1, P_GAP,
                                                P_HAS_DEC, P_INV_AD, P_INV_C1, P_INV_C2, P_INV_ID,
                                                P_INV_II, P_NW, P_RD1, P_RD2, P_WALL, RESISTANCE, SPRING,
                                                STOP, Y_P1, Y_QD, Y_QI, Y_WALL, Y_XD, live_states,
                                                n_states, pack, shot_states, wall_branches)
from hem_cli.core.orbits.kernels.rhs import fluid_rhs, force_as, force_at, plate_outside
from hem_cli.core.orbits.kernels.rows import adaptive_rows, march_rows, newton_rows, record_rows
from hem_cli.core.orbits.kernels.sdirk import GAMMA, newton_increment

__all__ = ["FASTMATH", "GAMMA", "NPAR", "P_A", "P_AD", "P_AP", "P_AP_C2", "P_C1", "P_GAP", "P_HAS_DEC",
           "P_INV_AD", "P_INV_C1", "P_INV_C2", "P_INV_ID", "P_INV_II", "P_NW", "P_RD1", "P_RD2", "P_WALL",
           "RESISTANCE", "SPRING", "STOP", "Y_P1", "Y_QD", "Y_QI", "Y_WALL", "Y_XD", "adaptive_rows",
           "fluid_rhs", "force_as", "force_at", "live_states", "march_rows", "n_states", "newton_increment",
           "newton_rows", "pack", "plate_outside", "record_rows", "shot_states", "wall_branches"]
