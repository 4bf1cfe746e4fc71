"""The chamber step: the compliances C1, C2, the equivalent piston area Ap and the wall's chain
(chamber.*), and the pieces `fe chamber` shares: the pressure window options in SI, what happens
to a C2 the set holds, and compliance / piston-area results as method text, quality record and
summary table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from hem_cli.errors import InputError
from hem_cli.steps.result import StepResult, command_text, defaults_of, finish, input_set, parse_units

MAX_ROWS = 1_000_000  # rows of a P-V or piston record (the fits hold about 100 bytes a row)
FLAGS = {"pv": "--pv", "piston": "--piston", "lower_pv": "--lower-pv", "pv_dynamic": "--pv-dynamic", "window": "--range",
         "at": "--at", "face_area": "--piston-face-area", "min_displacement": "--min-displacement",
         "c2_ratio": "--c2-ratio", "cavitation": "--cavitation", "gas_volume": "--gas-volume", "min_r2": "--min-r2",
         "unit": "--unit"}


def read_pv(path: str, units: dict, face_area: float | None = None, notes: list | None = None):
    """(pressure [Pa], volume [m^3]) from a P-V CSV; with `face_area` [m^2] the volume is A S from
    a piston displacement column S (V = A S, the second method of Shangguan & Lu)."""
    from hem_cli.core.chamber import volume_from_piston
    from hem_cli.tables import read_table

    table = read_table(path, units=units, max_rows=MAX_ROWS)
    _, pressure = table.require("pressure")
    if face_area is None:
        _, volume = table.require("volume", what="volume change")
        return pressure, volume
    if not table.has("displacement"):
        raise InputError(
            "--piston-face-area needs a piston displacement column" + (" (the file has a volume column)" if table.has("volume") else ""),
            where=f"{path}:{table.header_line}",
            hint="name a column 'displacement [mm]' (or 'stroke [mm]'), or drop --piston-face-area to use the volume",
        )
    if table.has("volume"):
        (notes if notes is not None else []).append(
            f"{path}: the volume column is ignored; with --piston-face-area the volume is A x displacement")
    _, stroke = table.require("displacement")
    return pressure, volume_from_piston(stroke, face_area, source=path)


def read_pv_dynamic(path: str, units: dict):
    """(frequency [Hz], K_w* [N/m^5]) from a dynamic P-V CSV: frequency, the pressure and volume
    amplitudes and the phase by which the pressure leads the volume; K_w* = P/V e^(j phase)."""
    import numpy as np

    from hem_cli.tables import read_table

    table = read_table(path, units=units, max_rows=MAX_ROWS)
    _, frequency = table.require("frequency")
    _, pressure = table.require("pressure", what="pressure amplitude")
    _, volume = table.require("volume", what="volume amplitude")
    _, phase = table.require("loss_angle", what="phase (pressure leading volume)")
    where = f"{path}:{table.header_line}"
    for name, v in (("frequency", frequency), ("pressure", pressure), ("volume", volume)):
        if not (np.all(np.isfinite(v)) and np.all(v > 0)):
            raise InputError(f"every {name} must be positive and finite (amplitudes and frequencies)", where=where)
    if not (np.all(np.isfinite(phase)) and np.all(np.abs(phase) < 90.0)):  # the table gives degrees
        raise InputError("every phase must be finite and within +-90 deg (a wall's stiffness P/V has a "
                         "positive storage part)", where=where, hint="check the phase's unit and sign")
    return frequency, pressure / volume * np.exp(1j * np.radians(phase))


@dataclass(frozen=True)
class Measured:
    """What one chamber run measured (core.chamber results and the arrays they came from)."""

    c1: Any = None
    c2: Any = None
    ap: Any = None
    upper: tuple = (None, None)  # p1, v1
    lower: tuple = (None, None)  # p2, v2
    piston: tuple = (None, None)  # xr, vr
    wall: Any = None


def chamber(pset=None, *, pv: str | None = None, piston: str | None = None, lower_pv: str | None = None,
            pv_dynamic: str | None = None, window: str | None = None, at: str | None = None,
            face_area: str | None = None, min_displacement: str = "2mm", c2_ratio: float | None = None,
            cavitation: str | None = None, gas_volume: str | None = None, min_r2: float | None = None,
            unit: Sequence[str] | None = None, command: str | None = None) -> StepResult:
    """`hem chamber`: C1 from the upper-chamber P-V CSV `pv` (a line over `window` "lo:hi" or the
    tangent `at` a pressure; with `face_area` the file's displacement times that area is the
    volume), Ap from the `piston` CSV (the plateau |x_r| >= `min_displacement`), C2 from
    `lower_pv` or `c2_ratio` x C1 (the rule in `c2_decision`), the wall's chain from `pv_dynamic`,
    and the cavitation model's keys (`cavitation`: flag or model; `gas_volume`). Quantities as
    text with their unit. detail: a `Measured`."""
    values = dict(pv=pv, piston=piston, lower_pv=lower_pv, pv_dynamic=pv_dynamic, window=window, at=at,
                  face_area=face_area, min_displacement=min_displacement, c2_ratio=c2_ratio, cavitation=cavitation,
                  gas_volume=gas_volume, min_r2=min_r2, unit=list(unit or []))
    command = command or command_text("chamber", FLAGS, values, defaults_of(chamber))
    gas, area = _check_options(pv, piston, lower_pv, pv_dynamic, window, at, face_area, c2_ratio, cavitation,
                               gas_volume, min_r2)
    win, at_pa, md = pressure_window(window, at, min_displacement)
    units = parse_units(unit)
    pset = input_set(pset)

    notes: list[str] = []
    m = _measure(pv, lower_pv, piston, units, area, win, at_pa, md, notes)
    updates, uncertainty, quality, methods = {}, {}, {}, []
    if m.c1 is not None:
        updates["chamber.C1"] = entry_of(m.c1, "chamber.C1")
        quality["C1"] = compliance_quality(m.c1, pv)
        methods.append("C1 " + compliance_method(m.c1, area))
    _c2(pset, m, c2_ratio, lower_pv, updates, uncertainty, quality, methods)
    if pv_dynamic is not None:
        m = _wall(pset, m, pv_dynamic, units, updates, uncertainty, quality, methods)
    measured = pv is not None or piston is not None or lower_pv is not None
    extra_warnings = c2_notes(pset, c2_ratio, "chamber.C2" in updates and m.c2 is None) if measured else []
    if gas is not None:
        from hem_cli.params import entry

        updates["chamber.gas_volume"] = entry(gas, "chamber.gas_volume")
        uncertainty["chamber.gas_volume"] = "given (--gas-volume), no uncertainty"
        methods.append("gas volume as given (--gas-volume)")
    if m.ap is not None:
        updates["chamber.Ap"] = entry_of(m.ap, "chamber.Ap")
        quality["Ap"] = piston_quality(m.ap, piston)
        methods.append(f"Ap = mean of V_r/x_r over the plateau |x_r| >= {m.ap.min_displacement * 1e3:.6g} mm")
    fits = [c for c in (m.c1, m.c2) if c is not None]
    if fits:
        quality = {"r2": min(c.r2 for c in fits), "nonlinearity": max(c.nonlinearity for c in fits), **quality}

    warnings = notes + [w for r in (m.c1, m.c2, m.ap, m.wall) if r is not None for w in r.warnings] + extra_warnings
    failures = []
    if min_r2 is not None:
        failures = [f"{name} R^2 of the line {c.r2:.4f} < --min-r2 {min_r2}"
                    for name, c in (("C1", m.c1), ("C2", m.c2)) if c is not None and c.r2 < min_r2]

    def draw(path):
        from hem_cli.plots.chamber import plot_chamber

        plot_chamber(m.c1, *m.upper, m.ap, *m.piston, path, lower=None if m.c2 is None else (m.c2, *m.lower))

    return finish("chamber", pset, updates, command=command, inputs=[pv, lower_pv, piston, pv_dynamic],
                  method="; ".join(methods), quality=quality, warnings=warnings, failures=failures,
                  record_warnings=[*warnings[len(notes):], *failures], table=summary_table(m.c1, m.c2, m.ap, updates),
                  detail=m, draw=draw, text=None if cavitation is None else {"chamber.cavitation": cavitation},
                  **({"uncertainty": uncertainty} if uncertainty else {}))


def _check_options(pv, piston, lower_pv, pv_dynamic, window, at, face_area, c2_ratio, cavitation, gas_volume,
                   min_r2):
    """The options that need no file: what is given at all, the cavitation keys, the options of
    the upper-chamber fit, C2's source, the gate; (gas volume [m^3], piston face area [m^2])."""
    from hem_cli.core.cavitation import CAVITATION_MODES
    from hem_cli.units import check_number, parse_option

    if all(v is None for v in (pv, piston, lower_pv, pv_dynamic, cavitation, gas_volume)):
        raise InputError("give --pv and/or --piston (and optionally --lower-pv, --pv-dynamic)", where="chamber",
                         hint="hem chamber --pv PV.csv --piston AP.csv")
    if cavitation is not None and cavitation not in CAVITATION_MODES:
        raise InputError(f"'{cavitation}' is not one of {', '.join(CAVITATION_MODES)}", where="--cavitation")
    gas = (parse_option(gas_volume, "m^3", where="--gas-volume", sign="positive", example="100mm^3")
           if gas_volume is not None else None)
    if pv is None:
        for name, value in (("--range", window), ("--at", at), ("--piston-face-area", face_area)):
            if value is not None:
                raise InputError(f"{name} applies to the upper-chamber fit and needs --pv", where=name)
    if lower_pv is not None and c2_ratio is not None:
        raise InputError("give --lower-pv or --c2-ratio, not both", where="--lower-pv/--c2-ratio")
    if c2_ratio is not None:
        check_number(c2_ratio, where="--c2-ratio", lo=0.0, lo_open=True)
    if min_r2 is not None:  # NaN would turn the gate off (every comparison with it is false)
        check_number(min_r2, where="--min-r2", lo=0.0, hi=1.0)
    area = (parse_option(face_area, "m^2", where="--piston-face-area", sign="positive", example="1963mm^2")
            if face_area is not None else None)
    return gas, area


def entry_of(result, key: str):
    """The entry of a compliance (.C) or piston-area (.Ap) result, with its standard error."""
    from hem_cli.params import entry

    return entry(result.Ap if key == "chamber.Ap" else result.C, key, stderr=result.stderr)


def _measure(pv, lower_pv, piston, units, area, win, at_pa, md, notes) -> Measured:
    """C1, C2 and Ap of the files given (each None when its file is not)."""
    from hem_cli.core.chamber import chamber_compliance, piston_area
    from hem_cli.tables import read_table

    c1 = c2 = ap = None
    p1 = v1 = p2 = v2 = xr = vr = None
    if pv is not None:
        p1, v1 = read_pv(pv, units, area, notes)
        c1 = chamber_compliance(p1, v1, window=win, at=at_pa, source=pv)
    if lower_pv is not None:
        p2, v2 = read_pv(lower_pv, units)
        c2 = chamber_compliance(p2, v2, source=lower_pv)
    if piston is not None:
        table = read_table(piston, units=units, max_rows=MAX_ROWS)
        _, xr = table.require("displacement", what="displacement x_r")
        _, vr = table.require("volume", what="displaced volume V_r")
        try:
            ap = piston_area(xr, vr, min_displacement=md, source=piston)
        except InputError as exc:
            raise exc.renamed(PISTON_OPTIONS) from None
    return Measured(c1, c2, ap, (p1, v1), (p2, v2), (xr, vr))


def _c2(pset, m: Measured, c2_ratio, lower_pv, updates, uncertainty, quality, methods) -> None:
    """The C2 decision: measured from --lower-pv; else ratio x C1 (this run's, else the set's)
    whenever this run measures C1 or --c2-ratio is given, unless the set's C2 is kept (`keeps_c2`)."""
    from hem_cli.core.chamber import lower_compliance
    from hem_cli.params import entry

    if m.c2 is not None:
        updates["chamber.C2"] = entry_of(m.c2, "chamber.C2")
        quality["C2"] = compliance_quality(m.c2, lower_pv)
        methods.append("C2 " + compliance_method(m.c2, None))
        return
    if not (m.c1 is not None or c2_ratio is not None) or keeps_c2(pset, c2_ratio):
        return
    ratio = DEFAULT_C2_RATIO if c2_ratio is None else c2_ratio
    if m.c1 is not None:
        base, base_text = m.c1.C, "C1 of this run"
    elif pset.has("chamber.C1"):
        base, base_text = pset.value("chamber.C1"), "C1 of the input set"
    else:
        raise InputError("--c2-ratio needs C1: give --pv, or a parameter set that has chamber.C1", where="--c2-ratio")
    updates["chamber.C2"] = entry(lower_compliance(base, ratio), "chamber.C2")
    uncertainty["chamber.C2"] = f"C2 = {ratio:g} x {base_text} (--c2-ratio), no uncertainty"
    quality["C2"] = {"ratio": ratio, "C1": base}
    methods.append(f"C2 = {ratio:g} x {base_text}")


def _wall(pset, m: Measured, pv_dynamic, units, updates, uncertainty, quality, methods) -> Measured:
    """The wall's chain fitted to the dynamic P-V test (C1 of this run, else of the set, else fitted)."""
    from dataclasses import replace

    from hem_cli.core.wall import fit_wall_chain
    from hem_cli.params import entry

    frequency, K = read_pv_dynamic(pv_dynamic, units)
    static = m.c1.C if m.c1 is not None else pset.value("chamber.C1")
    wall = fit_wall_chain(frequency, K, C1=static, source=pv_dynamic)
    updates["chamber.C1_chain.k"] = entry(wall.chain.k, "chamber.C1_chain.k", stderr=wall.k_stderr)
    updates["chamber.C1_chain.tau"] = entry(wall.chain.tau, "chamber.C1_chain.tau")
    uncertainty["chamber.C1_chain.tau"] = "fixed log-spaced relaxation times (not fitted)"
    if static is None:
        updates["chamber.C1"] = entry(wall.C1, "chamber.C1", stderr=wall.C1_stderr)
    quality["C1_chain"] = {"rms_rel": wall.rms_rel, "max_rel": wall.max_rel, "n": wall.n, "band_hz": list(wall.band)}
    methods.append(f"C1_chain: NNLS of P/V on {len(wall.chain.tau)} fixed tau over "
                   f"{wall.band[0]:.3g}..{wall.band[1]:.3g} Hz data, C1 "
                   + ("of this run" if m.c1 is not None else "of the set" if static is not None else "fitted"))
    return replace(m, wall=wall)


DEFAULT_C2_RATIO = 1000.0

PISTON_OPTIONS = {"min_displacement": "--min-displacement"}  # core.chamber's argument -> the option


def keeps_c2(pset, c2_ratio) -> bool:
    """A run that does not measure C2 keeps the set's C2 unless --c2-ratio asks for ratio x C1."""
    return c2_ratio is None and pset.has("chamber.C2")


def c2_notes(pset, c2_ratio, from_ratio: bool) -> list[str]:
    """Warnings when a C2 the set holds is kept (not measured here), or replaced by ratio x C1."""
    if not pset.has("chamber.C2"):
        return []
    e = pset.entries["chamber.C2"]
    was = f"chamber.C2 = {e.value:.4g} m^5/N" + (f" (from {e.provenance})" if e.provenance else "")
    if keeps_c2(pset, c2_ratio):
        return [f"{was} kept: this run does not measure C2 (give --c2-ratio to set C2 = ratio x C1)"]
    if from_ratio:
        return [f"{was} replaced by {c2_ratio:g} x C1 (--c2-ratio)"]
    return []


def pressure_window(window, at, min_displacement) -> tuple:
    """--range [Pa, Pa] or None (a bare number is Pa, as its help says), --at [Pa] or None,
    --min-displacement [m] >= 0 (with their units)."""
    from hem_cli.units import parse_option, parse_option_range

    win = parse_option_range(window, "Pa", where="--range", bare="Pa", example="0:50kPa") if window is not None else None
    at_pa = parse_option(at, "Pa", where="--at", example="20kPa") if at is not None else None
    md = parse_option(min_displacement, "m", where="--min-displacement", sign="non-negative", example="2mm")
    return win, at_pa, md


def compliance_method(c, area) -> str:
    lo, hi = c.window
    volume = "; volume = piston face area x displacement" if area is not None else ""
    if c.method == "tangent":
        return (f"tangent dV/dP at {c.at * 1e-3:.6g} kPa from a local cubic least-squares fit "
                f"({c.n_points} points; standard error with its truncation error); line over {lo * 1e-3:.6g}..{hi * 1e-3:.6g} kPa for R^2{volume}")
    return f"least-squares line V = C P + V0 over {lo * 1e-3:.6g}..{hi * 1e-3:.6g} kPa{volume}"


def compliance_quality(c, source) -> dict:
    """Diagnostics in SI (m^5/N, m^3, Pa); see hem_cli.core.chamber.Compliance."""
    q = {"source": source, "method": c.method, "r2": c.r2, "nonlinearity": c.nonlinearity, "n": c.n_points,
         "window": list(c.window), "line_slope": c.line_slope, "line_intercept": c.line_intercept}
    if c.at is not None:
        q["at"] = c.at
        q["volume_at"] = c.volume_at
    return q


def piston_quality(ap, source) -> dict:
    """Diagnostics of a piston-area result in SI (m^2, m); see hem_cli.core.chamber.PistonArea."""
    return {"source": source, "spread": ap.spread, "scatter": ap.scatter, "trend_p": ap.trend_p,
            "slope": ap.slope, "slope_stderr": ap.slope_stderr, "n": ap.n_plateau,
            "min_displacement": ap.min_displacement}


def summary_table(c1, c2, ap, updates):
    from rich.table import Table

    table = Table(title="chamber", title_justify="left")
    for column in ("quantity", "value", "stderr", "unit", "diagnostics"):
        table.add_column(column, justify="right" if column in ("value", "stderr") else "left")

    def se(e, scale):
        return "-" if e.stderr is None else f"{e.stderr * scale:.2g}"

    for key, res in (("chamber.C1", c1), ("chamber.C2", c2)):
        if key in updates:
            e = updates[key]
            diag = (f"{res.method}, R^2 {res.r2:.5f}, nonlinearity {100 * res.nonlinearity:.2f}%, n {res.n_points}"
                    if res is not None else "from --c2-ratio")
            table.add_row(key.split(".")[1], f"{e.value * 1e15:.5g}", se(e, 1e15), "mm^5/N", diag)
    if "chamber.C1_chain.k" in updates:
        k, tau = updates["chamber.C1_chain.k"].value, updates["chamber.C1_chain.tau"].value
        table.add_row("C1_chain", f"{sum(v > 0 for v in k)} of {len(k)} branches", "-", "N/m^5",
                      f"sum k {sum(k):.4g}, tau {min(tau):.2g}..{max(tau):.2g} s")
    if ap is not None:
        e = updates["chamber.Ap"]
        table.add_row("Ap", f"{ap.Ap * 1e6:.5g}", se(e, 1e6), "mm^2",
                      f"plateau n {ap.n_plateau}, spread {100 * ap.spread:.2f}%, dV/dx {ap.slope * 1e6:.5g} mm^2")
    return table
