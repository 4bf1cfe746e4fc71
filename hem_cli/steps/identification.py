"""The identify steps: the inertia track's and the free decoupler's inertia and linear and
quadratic resistance by least squares on pressure-flow records (inertia_track.*, decoupler.*)."""

from __future__ import annotations

from typing import List, Optional, Sequence  # noqa: F401 (List, Optional: the readers)

from hem_cli.errors import InputError
from hem_cli.steps.result import StepResult, command_text, defaults_of, enum_value, finish, input_set, parse_units

FLAGS = {"records": None, "method": "--method", "fix": "--fix", "strict": "--strict", "resample": "--resample",
         "flow_from": "--flow-from", "min_frequency": "--min-frequency", "max_frequency": "--max-frequency",
         "stderr_method": "--stderr"}
TRACK_FLAGS = {**FLAGS, "length": "--length", "area": "--area", "density": "--density", "viscosity": "--viscosity",
               "unit": "--unit"}
DECOUPLER_FLAGS = {k: v for k, v in FLAGS.items() if k != "flow_from"} | {"mass": "--mass", "area": "--area",
                                                                         "unit": "--unit"}


def identify_track(pset=None, *, records: Sequence[str], method: str = "integral", fix: Sequence[str] | None = None,
                   strict: bool = False, resample: bool = False, flow_from: str | None = None,
                   min_frequency: str = "1Hz", max_frequency: str | None = None, stderr_method: str = "sandwich",
                   length: str | None = None, area: str | None = None, density: str | None = None,
                   viscosity: str | None = None, unit: Sequence[str] | None = None,
                   command: str | None = None) -> StepResult:
    """`hem identify inertia-track`: Ii, Ri1, Ri2 from P1 - P2 = Ii dQi/dt + (Ri1 + Ri2 |Qi|) Qi,
    fitted jointly to the `records` (CSV: time, dp or p1 and p2, q; or x and p1 with flow_from
    "x,p1"). method: "integral" or "derivative"; fix: ["Ri2=0", ...]; strict: every
    identifiability warning a failed gate; stderr_method: "sandwich" or "bootstrap"; length and
    area (and density, viscosity, else the set's fluid): the geometry cross-check. detail: (result, records)."""
    values = dict(records=list(records), method=enum_value(method), fix=list(fix or []), strict=strict,
                  resample=resample, flow_from=flow_from, min_frequency=min_frequency, max_frequency=max_frequency,
                  stderr_method=enum_value(stderr_method), length=length, area=area, density=density,
                  viscosity=viscosity, unit=list(unit or []))
    command = command or command_text("identify inertia-track", TRACK_FLAGS, values, defaults_of(identify_track))
    L, A = positive_option(length, "m", "--length", "200mm"), positive_option(area, "m^2", "--area", "1cm^2")
    rho, mu = (positive_option(density, "kg/m^3", "--density", "1070kg/m^3"),
               positive_option(viscosity, "Pa*s", "--viscosity", "5mPa*s"))
    if (L is None) != (A is None):
        raise InputError("the geometry cross-check needs both --length and --area", where="--length" if A is None else "--area")

    def cross_check(pset):
        if L is None:
            return None
        from hem_cli.core.identify import track_geometry_estimate

        est = track_geometry_estimate(L, A, pset.require("fluid.density") if rho is None else rho,
                                      pset.require("fluid.viscosity") if mu is None else mu)
        return {"Ii": {"value": est.Ii, "method": "rho L / A"},
                "Ri1": {"value": est.Ri1, "method": "Hagen-Poiseuille 8 mu L / (pi r^4)"}}

    return _identify(pset, "inertia-track", command, values, cross_check)


def identify_decoupler(pset=None, *, records: Sequence[str], method: str = "integral",
                       fix: Sequence[str] | None = None, strict: bool = False, resample: bool = False,
                       min_frequency: str = "1Hz", max_frequency: str | None = None, stderr_method: str = "sandwich",
                       mass: str | None = None, area: str | None = None, unit: Sequence[str] | None = None,
                       command: str | None = None) -> StepResult:
    """`hem identify decoupler`: Id, Rd1, Rd2 from P1 - P2 = Id dQd/dt + (Rd1 + Rd2 |Qd|) Qd (free
    plate), the options as `identify_track`'s; mass (and area, else the set's decoupler.Ad): the
    cross-check Id = m / Ad^2. detail: (result, records)."""
    values = dict(records=list(records), method=enum_value(method), fix=list(fix or []), strict=strict,
                  resample=resample, flow_from=None, min_frequency=min_frequency, max_frequency=max_frequency,
                  stderr_method=enum_value(stderr_method), mass=mass, area=area, unit=list(unit or []))
    command = command or command_text("identify decoupler", DECOUPLER_FLAGS, values, defaults_of(identify_decoupler))
    m, ad = positive_option(mass, "kg", "--mass", "10g"), positive_option(area, "m^2", "--area", "1cm^2")

    def cross_check(pset):
        if m is None:
            return None
        from hem_cli.core.identify import decoupler_mass_estimate

        est = decoupler_mass_estimate(m, pset.require("decoupler.Ad") if ad is None else ad)
        return {"Id": {"value": est.Id, "method": "plate mass / Ad^2"}}

    return _identify(pset, "decoupler", command, values, cross_check)


def _identify(pset, kind: str, command: str, v: dict, cross_check) -> StepResult:
    from hem_cli.core.identify import NAMES, identify
    from hem_cli.params import entry

    names = NAMES[kind]
    fixed = parse_fix(v["fix"], names)
    units = parse_units(v["unit"])
    fmin, fmax = parse_band(v["min_frequency"], v["max_frequency"])
    pset = input_set(pset)
    checks = cross_check(pset)
    notes: list[str] = []
    recs = [read_record(p, units, flow_from=v["flow_from"], pset=pset, resample=v["resample"], notes=notes)
            for p in v["records"]]
    try:
        result = identify(recs, kind=kind, method=v["method"], fixed=fixed, min_frequency=fmin, max_frequency=fmax,
                          stderr=v["stderr_method"])
    except InputError as exc:  # the core names its arguments; the user typed options
        raise exc.renamed({"min_frequency": "--min-frequency", "max_frequency": "--max-frequency"}) from None

    section = SECTION[kind]
    updates = {f"{section}.{e.name}": entry(e.value, f"{section}.{e.name}", stderr=None if e.fixed else e.stderr)
               for e in result.estimates}
    quality = {
        "r2": result.r2, "nrmse": result.nrmse, "n": result.n_samples, "records": result.n_records,
        "condition_number": result.condition_number, "stderr_method": result.stderr_method,
        "estimates": {e.name: {"value": e.value, "stderr": e.stderr, "ci95": list(e.ci95), "fixed": e.fixed,
                               "identifiable": e.identifiable} for e in result.estimates},
        "correlation": [[float(c) for c in row] for row in result.correlation],
    }
    uncertainty = {f"{section}.{e.name}": "fixed with --fix, no uncertainty" for e in result.estimates if e.fixed}

    def draw(path):
        from hem_cli.plots.identify import plot_identification

        plot_identification(result, recs, path)

    return finish(f"identify {kind}", pset, updates, command=command, inputs=v["records"],
                  method=f"{v['method']} least squares on dp = I dQ/dt + (R1 + R2|Q|) Q, {result.n_records} records jointly",
                  quality=quality, warnings=notes + list(result.warnings),
                  failures=list(result.warnings) if v["strict"] else [], record_warnings=result.warnings,
                  table=estimates_table(result, checks), detail=(result, recs), draw=draw,
                  prefix=f"identify-{kind}", **({"cross_check": checks} if checks else {}),
                  **({"uncertainty": uncertainty} if uncertainty else {}))


SECTION = {"inertia-track": "inertia_track", "decoupler": "decoupler"}
MAX_ROWS = 10_000_000  # samples of one record: 1.3 GB peak at this many (benchmarks/bench_identify.py)
MAX_RESAMPLED = 20_000_000  # samples of a --resample grid (its span over the median time step)


def read_record(path: str, units: dict, *, flow_from: str | None, pset, resample: bool, notes: list | None = None):
    """A Record (t, dp = p1 - p2, q) from a CSV; q reconstructed with --flow-from x,p1 if asked."""
    import numpy as np

    from hem_cli.core.identify import Record, flow_from_displacement, resample_uniform
    from hem_cli.tables import read_table

    table = read_table(path, units=units, max_rows=MAX_ROWS)
    _, t = table.require("time")
    if table.has("dp"):
        dp = table.get("dp")
    elif table.has("p1") and table.has("p2"):
        dp = table.get("p1")  # a new array: subtract in place, no third 10^7-row temporary
        dp -= table.get("p2")
    else:
        raise InputError("needs a dp column, or p1 and p2", where=f"{path}:{table.header_line}",
                         hint="headers like 'dp [kPa]' or 'p1 [kPa],p2 [kPa]'")
    if flow_from:
        if flow_from.replace(" ", "") != "x,p1":
            raise InputError(f"'{flow_from}': only x,p1 is supported", where="--flow-from")
        _, x = table.require("displacement", what="x (displacement)")
        _, p1 = table.require("p1")
        q = None
    else:
        _, q = table.require("q", what="q (flow)")
    if resample:
        d = np.diff(t)
        if d.size and (d.max() - d.min()) > 0.01 * np.mean(d):
            dt = float(np.median(d)) if d.min() > 0 else None  # else resample_uniform says what is wrong
            if dt is not None and (t[-1] - t[0]) / dt >= MAX_RESAMPLED:
                raise InputError(f"--resample: {t[-1] - t[0]:.6g} s at the median time step {dt:.6g} s would be "
                                 f"{(t[-1] - t[0]) / dt:.3g} samples; hem resamples at most {MAX_RESAMPLED:,}",
                                 where=path, hint="check the time column (a time far from the others?)")
            signals = (dp, q) if q is not None else (dp, x, p1)
            t, *signals = resample_uniform(t, *signals, dt=dt, source=path)
            if q is not None:
                dp, q = signals
            else:
                dp, x, p1 = signals
            (notes if notes is not None else []).append(f"{path}: resampled onto a uniform grid of {len(t)} samples")
    if q is None:
        q = flow_from_displacement(t, x, p1, pset.require("chamber.Ap"), pset.require("chamber.C1"), source=path)
    return Record(t, dp, q, source=path)


def parse_fix(values: List[str] | None, names: tuple[str, ...]) -> dict[str, float]:
    """--fix NAME=VALUE (value with a unit, or a bare number in SI) -> {name: SI value}; the inertia
    must be positive, the resistances non-negative (as the LP model requires)."""
    from hem_cli.core.identify import UNITS
    from hem_cli.units import parse_option

    fixed = {}
    for item in values or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise InputError(f"'{item}' is not NAME=VALUE", where="--fix", hint=f"e.g. --fix {names[2]}=0")
        if name not in names:
            raise InputError(f"'{name}' is not a parameter here; one of {', '.join(names)}", where="--fix")
        unit = UNITS[names.index(name)]
        fixed[name] = parse_option(value, unit, where=f"--fix {name}", bare=unit,
                                   sign="positive" if name == names[0] else "non-negative", example=f"{name}=0")
    return fixed


def parse_band(min_frequency: str, max_frequency: Optional[str]) -> tuple[float, float | None]:
    """--min-frequency, --max-frequency [Hz] (each as units.parse_frequency), min below max."""
    from hem_cli.units import parse_frequency, quoted

    fmin = parse_frequency(min_frequency, where="--min-frequency")
    fmax = parse_frequency(max_frequency, where="--max-frequency") if max_frequency else None
    if fmax is not None and not fmin < fmax:
        raise InputError(f"{quoted(max_frequency)} is not above --min-frequency {quoted(min_frequency)}",
                         where="--max-frequency")
    return fmin, fmax


def positive_option(text: Optional[str], unit: str, option: str, example: str) -> float | None:
    """An optional positive quantity with its unit (a bare number is refused: no default is
    documented), in SI `unit`, or None when not given."""
    from hem_cli.units import parse_option

    return None if text is None else parse_option(text, unit, where=option, sign="positive", example=example)


def estimates_table(result, checks: dict | None):
    from rich.table import Table

    table = Table(title=f"identify {result.kind} ({result.method}): R^2 {result.r2:.4f}, NRMSE {result.nrmse:.3g}, "
                        f"cond {result.condition_number:.3g}", title_justify="left")
    for column in ("parameter", "value", "stderr", "95% interval", "unit", "", "cross-check"):
        table.add_column(column, justify="right" if column in ("value", "stderr") else "left")
    for e in result.estimates:
        flag = "fixed" if e.fixed else ("" if e.identifiable else "NOT IDENTIFIABLE")
        check = (checks or {}).get(e.name)
        table.add_row(e.name, f"{e.value:.5g}", "-" if e.fixed else f"{e.stderr:.2g}",
                      "" if e.fixed else f"{e.ci95[0]:.4g} .. {e.ci95[1]:.4g}", e.unit, flag,
                      "" if check is None else f"{check['value']:.4g} ({check['method']})")
    return table


