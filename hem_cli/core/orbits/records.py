"""The per-point records the orbit solver carries: `Rows` (take rows, put rows from another
record), the reported orbit of each point as the solver fills it in (`Report`), and the result
(`Orbits`).

A record is a dataclass of arrays with one row per point. `take(rows)` is the record of those
rows; `put(rows, src, names, **values)` writes the named fields of `src` (a record of the same
points in that order) into those rows, and each `values` item (one value or one per row). A
record's grids, TG (n, L) and NS (n,), are put together (`grids.put_grids`: TG widened where the
other's is wider).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from hem_cli.core.orbits.grids import put_grids
from hem_cli.core.orbits.model import OrbitModel
from hem_cli.core.orbits.states import plain_states

__all__ = ["Rows", "Report", "Orbits", "ORBIT", "READING"]

ORBIT = ("y0", "K", "dist", "res", "xdm", "mu", "kerr")  # what a solved orbit gives a point
READING = ("y0", "K", "dist", "res", "xdm", "kerr", "conv", "state", "notes", "periodic")  # a marched reading


class Rows:
    """Per-point arrays (the dataclass's fields), one row per point (module docstring)."""

    def take(self, rows):
        """The record of the given rows (an index or a mask)."""
        return replace(self, **{f.name: getattr(self, f.name)[rows] for f in fields(self)
                                if isinstance(getattr(self, f.name), np.ndarray)})

    def put(self, rows, src=None, names=(), **values) -> None:
        """Write the named fields of src and the values into the given rows (in place; "TG" in
        names puts src's grids TG and NS)."""
        for name in names:
            if name == "TG":
                self.TG = put_grids(self.TG, self.NS, rows, src.TG, src.NS)
            else:
                getattr(self, name)[rows] = getattr(src, name)
        for name, v in values.items():
            getattr(self, name)[rows] = v


@dataclass
class Report(Rows):
    """The reported orbit of each point while `solve.periodic_orbit` takes its decisions: the
    fields of `shooting.Solved` (y0, K, dist, res, xdm, mu, kerr, conv, notes, TG, NS) and of a
    marched reading (state, periodic), plus unstable (the centred orbit is unstable on the time
    scale of a test) and half (the grid spans half a period: a centred orbit)."""

    y0: np.ndarray
    K: np.ndarray
    dist: np.ndarray
    res: np.ndarray
    xdm: np.ndarray
    mu: np.ndarray
    kerr: np.ndarray
    conv: np.ndarray
    notes: np.ndarray
    state: np.ndarray
    periodic: np.ndarray
    unstable: np.ndarray
    half: np.ndarray
    TG: np.ndarray
    NS: np.ndarray

    def orbits(self, model: OrbitModel) -> "Orbits":
        """The result: offsets from the plate's gap, steps per period from the grids."""
        offset = self.xdm / model.gap if model.d is not None else np.full(self.xdm.size, np.nan)
        return Orbits(y0=self.y0, K=self.K, distortion=self.dist, residual=self.res, offset=offset,
                      centred_unstable=self.unstable, converged=self.conv, floquet_max=self.mu, kerr=self.kerr,
                      steps=np.where(self.half, 2 * self.NS, self.NS), notes=self.notes, TG=self.TG, NS=self.NS,
                      half=self.half, state=plain_states(self.state), periodic=self.periodic, model=model)


@dataclass(frozen=True)
class Orbits(Rows):
    """The reported orbit of each point (arrays, one row per point).

    y0 (n, 4): the state (P1, Qi, Qd, xd) at t = 0; K: K* [N/m] (complex); distortion; residual
    (scaled periodicity residual, or for a marched test's reading the scaled change over its
    measured cycles); offset: mean xd / gap (nan without a decoupler); centred_unstable: the
    centred orbit has a multiplier above the test's threshold; converged; floquet_max (nan for a
    marched reading); kerr: relative change of K* between the last two grids; steps: steps per
    period; notes: why a point is not a plain centred orbit ("" where it is); TG (n, L), NS (n,):
    the grid of the shot span, half (True: half a period, the centred orbit's; False: one
    period); state (`states.State`); periodic: the state is a periodic orbit solved by shooting
    (False: a marched test's reading); model: the `OrbitModel` of the points.
    """

    y0: np.ndarray
    K: np.ndarray
    distortion: np.ndarray
    residual: np.ndarray
    offset: np.ndarray
    centred_unstable: np.ndarray
    converged: np.ndarray
    floquet_max: np.ndarray
    kerr: np.ndarray
    steps: np.ndarray
    notes: np.ndarray
    TG: np.ndarray
    NS: np.ndarray
    half: np.ndarray
    state: np.ndarray
    periodic: np.ndarray
    model: OrbitModel
