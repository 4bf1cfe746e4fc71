"""The sweep CSV, both ways: written by `hem sweep`, read by `hem check`, `hem calibrate --measured`,
the pipeline and its report.

Columns (SWEEP_COLUMNS, display units in the headers): frequency, amplitude (peak), K_storage,
K_loss, K_dyn, loss_angle, distortion, residual, decoupler_offset, the text columns
centred_unstable, state and converged, then decoupler_contact, P1_abs_min (the upper chamber's
lowest absolute pressure) and cavitation; a reader finds columns by name, so files without the
last three read as before. A measured sweep has the same quantity columns (any unit
in its headers, DESIGN section 3): K_dyn and loss_angle, or K_storage and K_loss.
"""

from __future__ import annotations

from hem_cli.errors import InputError

SWEEP_COLUMNS = ("frequency [Hz]", "amplitude [mm]", "K_storage [N/mm]", "K_loss [N/mm]", "K_dyn [N/mm]",
                 "loss_angle [deg]", "distortion [-]", "residual [-]", "decoupler_offset [-]", "centred_unstable", "state", "converged",
                 "decoupler_contact [-]", "P1_abs_min [kPa]", "cavitation")
MAX_POINTS = 20000  # points (frequencies x amplitudes) in one sweep: its work arrays grow with it
MIN_AMPLITUDE, MAX_AMPLITUDE = 1e-9, 0.1  # [m] peak amplitudes swept or simulated: an engine mount moves
# millimetres; below a nanometre the marched test's arithmetic underflows


def sweep_rows(result, p_static: float = 0.0, vapour: float | None = None, modelled: bool = False) -> list[tuple]:
    """Rows of the sweep CSV in its display units (SWEEP_COLUMNS): floats, bools and the state.
    P1_abs_min is the upper chamber's lowest absolute pressure (core.cavitation, with the static
    pressure p_static), cavitation where it is below the vapour pressure (default water-glycol's),
    or for a set with the cavitation model (modelled) where its bubble holds a cavity
    (`core.cavitation.cavity_pressure`)."""
    import numpy as np

    from hem_cli.core.cavitation import WATER_GLYCOL_VAPOUR_PRESSURE, absolute_minimum, cavitates

    n = len(result.frequency)
    nan = np.full(n, np.nan)
    P1_min = nan if result.P1_min is None else result.P1_min
    p_min = absolute_minimum(P1_min, p_static)
    cavitation = cavitates(P1_min, p_static, WATER_GLYCOL_VAPOUR_PRESSURE if vapour is None else vapour, modelled)
    contact = nan if result.decoupler_contact is None else result.decoupler_contact
    numbers = (result.frequency, result.amplitude * 1e3, result.K_storage / 1e3, result.K_loss / 1e3, result.K_dyn / 1e3,
               result.loss_angle, result.distortion, result.residual, result.decoupler_offset)
    return [(*(float(v[i]) for v in numbers), bool(result.centred_unstable[i]), str(result.state[i]),
             bool(result.converged[i]), float(contact[i]), float(p_min[i] / 1e3), bool(cavitation[i]))
            for i in range(n)]


def _cell(v) -> str:
    return str(v).lower() if isinstance(v, bool) else v if isinstance(v, str) else f"{v:.10g}"


def sweep_csv(rows: list[tuple], header: str | None = None) -> str:
    """The sweep CSV of `sweep_rows` (a `# header` line first, when given)."""
    lines = [f"# {header}"] if header else []
    lines.append(",".join(SWEEP_COLUMNS))
    lines += [",".join(map(_cell, row)) for row in rows]
    return "\n".join(lines) + "\n"


def cavitation_warning(rows: list[tuple], vapour: float, modelled: bool = False) -> str | None:
    """The warning for the points of `sweep_rows` where the upper chamber cavitates, or None."""
    hit = [r for r in rows if r[-1]]
    if not hit:
        return None
    worst = min(hit, key=lambda r: r[-2])
    where = ", ".join(f"{r[0]:.4g} Hz at {r[1]:g} mm" for r in hit[:4]) + (f" and {len(hit) - 4} more" if len(hit) > 4 else "")
    if modelled:
        return (f"cavitation at {len(hit)} point{'s' * (len(hit) > 1)} ({where}): the upper chamber's gas-vapour bubble "
                f"grows to over ten times its volume at rest (absolute pressure down to {worst[-2]:.4g} kPa at "
                f"{worst[0]:.4g} Hz, {worst[1]:g} mm; vapour pressure {vapour / 1e3:.3g} kPa), modelled "
                "(chamber.cavitation: model): flagged in the cavitation column")
    return (f"cavitation at {len(hit)} point{'s' * (len(hit) > 1)} ({where}): the upper chamber's absolute pressure falls "
            f"below the fluid's vapour pressure {vapour / 1e3:.3g} kPa (down to {worst[-2]:.4g} kPa at {worst[0]:.4g} Hz, "
            f"{worst[1]:g} mm), where the LP model's incompressible fluid does not hold: flagged in the cavitation column")


def read_measured(path: str, units: dict | None = None):
    """A measured sweep CSV (`hem.read_measured`): frequency, amplitude (peak) and K_dyn with
    loss_angle, or K_storage with K_loss, units in the headers (`units`: {column: unit} for a
    header without one), as a `core.compare.MeasuredSweep` in SI (Hz, m, complex K* in N/m)."""
    import numpy as np

    from hem_cli.core.compare import measured_sweep
    from hem_cli.tables import read_table
    from hem_cli.units import FREQUENCY_HINT, frequency_limits

    table = read_table(path, units=units, max_rows=MAX_POINTS)  # as many points as a model sweep
    _, frequency = table.require("frequency")
    _, amplitude = table.require("amplitude")
    check_column(table, "frequency", frequency, *frequency_limits(), hint=FREQUENCY_HINT)
    check_column(table, "amplitude", amplitude, MIN_AMPLITUDE, MAX_AMPLITUDE)
    if table.has("K_dyn") and table.has("loss_angle"):
        kd = table.get("K_dyn")
        _positive(table, "K_dyn", kd)
        return measured_sweep(frequency, amplitude, K_dyn=kd, loss_angle=table.get("loss_angle"), source=path)
    if table.has("K_storage") and table.has("K_loss"):
        storage, loss = table.get("K_storage"), table.get("K_loss")
        _positive(table, "K_storage and K_loss", np.hypot(storage, loss))
        return measured_sweep(frequency, amplitude, K_storage=storage, K_loss=loss, source=path)
    raise InputError("needs K_dyn and loss_angle columns, or K_storage and K_loss", where=f"{path}:{table.header_line}",
                     hint="headers like 'K_dyn [N/mm]', 'loss_angle [deg]'")


def _positive(table, name: str, magnitude) -> None:
    """The dynamic stiffness |K*| of every measured row is positive (a magnitude; a sign goes into the
    loss angle); InputError naming the file and line of the first that is not."""
    import numpy as np

    bad = np.flatnonzero(~(magnitude > 0))
    if bad.size:
        i = int(bad[0])
        cells = ", ".join(f"{table.names[n]} = {table.frame[table.names[n]].iloc[i]:g}" for n in name.split(" and "))
        raise InputError(f"{cells}: the dynamic stiffness |K*| must be positive (a phase goes into the loss angle)",
                         where=f"{table.path}:{table.line_of(i)}")


def refuse_exact_copies(paths: list[str], sweeps: list) -> None:
    """InputError when two measured rows (in one file, or in two: a file given twice) are the same
    point exactly: frequency, amplitude and K*. A measurement repeated on a rig never comes out
    bit-identical, so such a row is a copy, and a copy carries no noise information (it would make
    the noise floor of repeated points zero)."""
    import os

    import numpy as np

    from hem_cli.tables import read_table

    for k, path in enumerate(paths):
        for other in paths[:k]:
            if os.path.samefile(path, other):
                raise InputError(f"is given twice as --measured{'' if path == other else f' (as {other} too)'}: its "
                                 "rows would count as exact repeats, and a copy carries no noise information",
                                 where=path, hint="give each measured file once")
    owner = np.concatenate([np.full(len(m.frequency), k) for k, m in enumerate(sweeps)])
    index = np.concatenate([np.arange(len(m.frequency)) for m in sweeps])
    rows = np.column_stack([np.concatenate([m.frequency for m in sweeps]), np.concatenate([m.amplitude for m in sweeps]),
                            np.concatenate([m.K.real for m in sweeps]), np.concatenate([m.K.imag for m in sweeps])])
    _, inverse, counts = np.unique(rows, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    repeated = np.flatnonzero(counts[inverse] > 1)
    if repeated.size == 0:
        return
    a, b = np.flatnonzero(inverse == inverse[repeated[0]])[:2]

    def line(k):
        return read_table(paths[owner[k]]).line_of(int(index[k]))

    first = f"line {line(a)}" if owner[a] == owner[b] else f"{paths[owner[a]]}:{line(a)}"
    raise InputError(f"the same point exactly as {first} (frequency, amplitude and K*): a copied row carries no "
                     "noise information", where=f"{paths[owner[b]]}:{line(b)}", hint="remove the copied row")


def check_column(table, name: str, values, lo: float, hi: float, *, hint: str | None = None):
    """Every value of column `name` [SI] within lo..hi, the rule of the option for the same
    quantity; InputError naming the file and line of the first that is not, with the values in
    the column's own unit."""
    import numpy as np

    from hem_cli.tables import QUANTITIES
    from hem_cli.units import from_si

    bad = np.flatnonzero((values < lo) | (values > hi))
    if bad.size:
        i = int(bad[0])
        unit = table.units.get(name) or QUANTITIES[name][0]
        lo_s, hi_s, v_s = (f"{from_si(v, unit):.6g}" for v in (lo, hi, values[i]))
        raise InputError(f"{name} {v_s} {unit} is outside {lo_s} {unit} .. {hi_s} {unit}",
                         where=f"{table.path}:{table.line_of(i)}", hint=hint)

SWEEP_QUANTITIES = ("K_dyn", "K_storage", "K_loss", "loss_angle")  # columns of a sweep CSV


def read_sweeps(paths: list[str]):
    """Concatenated sweep columns (SI; loss angle in degrees) from one or more sweep CSVs:
    frequency, amplitude, converged (True where absent), state ("" where absent), cavitation
    (False where absent), decoupler_offset, row (`file:line` of each), and SWEEP_QUANTITIES (nan where absent, and where a point did
    not converge and has no number)."""
    import numpy as np
    import pandas as pd

    from hem_cli.tables import read_table

    columns: dict[str, list] = {k: [] for k in ("frequency", "amplitude", "converged", "state", "cavitation",
                                                 "decoupler_offset", "row", *SWEEP_QUANTITIES)}
    for path in paths:
        table = read_table(path)
        _, f = table.require("frequency")
        _, a = table.require("amplitude")
        ok = flag_column(table, "converged", default=True)
        columns["frequency"].append(f)
        columns["amplitude"].append(a)
        columns["row"].append(np.array([f"{path}:{line}" for line in table.lines()], dtype=object))
        columns["converged"].append(ok)
        columns["cavitation"].append(flag_column(table, "cavitation", default=False))
        frame = table.frame  # text, and nan offsets (no decoupler): not numbers for get()
        state = column_header(table, "state")
        columns["state"].append(frame[state].astype(str).str.strip().to_numpy() if state
                                else np.full(len(f), "", dtype=object))
        columns["decoupler_offset"].append(
            pd.to_numeric(frame[table.names["decoupler_offset"]], errors="coerce").to_numpy(dtype=float)
            if table.has("decoupler_offset") else np.full(len(f), np.nan))
        for name in SWEEP_QUANTITIES:
            columns[name].append(_values(table, name, ok) if table.has(name) else np.full(len(f), np.nan))
    return {k: np.concatenate(v) for k, v in columns.items() if v}


def _values(table, name: str, ok):
    """A quantity column in SI; cells of points not converged may be empty or nan (no number)."""
    if ok.all():
        return table.get(name)
    import numpy as np
    import pandas as pd

    from hem_cli.tables import QUANTITIES
    from hem_cli.units import to_si

    col = pd.to_numeric(table.frame[table.names[name]], errors="coerce").to_numpy(dtype=float)  # nan: no number
    bad = ok & ~np.isfinite(col)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f"column '{table.names[name]}' holds '{table.frame[table.names[name]].iloc[row]}' at a "
                         "converged point", where=f"{table.path}:{table.line_of(row)}")
    return to_si(col, table.units.get(name) or "1", QUANTITIES[name][0])


def column_header(table, name: str):
    """The header of a sweep CSV's text column `name` (case, spaces and a unit in brackets
    ignored, as for the other columns), or None."""
    import re

    headers = [c for c in table.frame.columns if re.sub(r"\[.*\]$", "", str(c)).strip().lower() == name]
    if len(headers) > 1:
        raise InputError(f"{len(headers)} {name} columns", where=f"{table.path}:{table.header_line}")
    return headers[0] if headers else None


def flag_column(table, name: str, default: bool):
    """A true/false column of a sweep CSV as a bool array (default where the column is absent)."""
    import numpy as np

    header = column_header(table, name)
    if header is None:
        return np.full(table.n_rows, default)
    cells = table.frame[header]
    text = cells.astype(str).str.strip().str.lower()
    bad = ~text.isin(("true", "false"))
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        shown = "an empty cell" if cells.isna().iloc[row] else f"'{cells.iloc[row]}'"
        raise InputError(f"{name} must be true or false, not {shown}", where=f"{table.path}:{table.line_of(row)}")
    return text.eq("true").to_numpy()
