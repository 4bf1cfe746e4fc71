"""`hem check`: design targets on a sweep, pass/fail, exit 4 when any target is missed."""

from __future__ import annotations

import sys
from enum import Enum
from typing import List, Optional

import typer

from hem_cli.errors import InputError, NotTrustworthy

SPEC_SCHEMA = "hem.spec/1"
TARGET_KEYS = ("quantity", "statistic", "amplitude", "band", "at", "min", "max", "target", "tolerance")
UNIT_OF = {"K_dyn": "N/m", "K_storage": "N/m", "K_loss": "N/m", "loss_angle": "deg", "dynamic_ratio": "1"}
SHOW_UNIT = {"K_dyn": "N/mm", "K_storage": "N/mm", "K_loss": "N/mm", "loss_angle": "deg", "dynamic_ratio": ""}
SWEEP_QUANTITIES = ("K_dyn", "K_storage", "K_loss", "loss_angle")  # columns of a sweep CSV


class CheckFormat(str, Enum):
    table = "table"
    json = "json"


def register(app: typer.Typer) -> None:
    app.command("check")(check_command)


SPEC_START = "with targets: {name: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 400 N/mm}}"


def load_spec(path: str):
    """Targets from a spec file (see `load_spec_text`); a file that is not UTF-8 YAML is refused."""
    from hem_cli.yamlio import read_text

    return load_spec_text(read_text(path, "spec"), path)


def load_spec_text(text: str, source: str):
    """Targets from spec YAML text: {spec: hem.spec/1, targets: {name: {...}}}."""
    from hem_cli.yamlio import read_mapping

    data, lines = read_mapping(text, source, "spec", SPEC_START)
    return parse_spec(data, source, lines)


def parse_spec(data, source: str, lines: dict | None = None):
    """Targets from a parsed spec. Every bound, target and tolerance carries its unit (units are
    never guessed; zero needs none): bounds and targets in the quantity's unit (N/mm, deg), a
    tolerance in % (relative) or in the quantity's unit (absolute). Frequencies (at, band) take Hz
    when bare, as everywhere. Errors name `source:line: targets.NAME.KEY`."""
    from hem_cli.core.spec import Target, check_target
    from hem_cli.suggest import did_you_mean
    from hem_cli.units import parse_range
    from hem_cli.yamlio import check_schema

    lines = lines or {}

    def where(key):
        return f"{source}:{lines[key]}" if key in lines else source

    if not isinstance(data, dict) or not isinstance(data.get("targets"), dict) or not data["targets"]:
        raise InputError("a spec is a mapping with targets: {name: {quantity, amplitude, ...}}", where=source,
                         hint=f"a spec starts {SPEC_START}")
    for key in data:
        if key not in ("spec", "targets"):
            raise InputError(f"{key}: unknown key", where=where(str(key)), hint="a spec has spec: and targets:")
    check_schema(data.get("spec", SPEC_SCHEMA), SPEC_SCHEMA, key="spec", where=where("spec"))
    targets = []
    for name, body in data["targets"].items():
        prefix = f"targets.{name}"
        if not isinstance(body, dict):
            raise InputError(f"{prefix}: must be a mapping", where=where(prefix))
        for key in body:
            if key not in TARGET_KEYS:
                raise InputError(f"{prefix}.{key}: unknown key", where=where(f"{prefix}.{key}"),
                                 hint=did_you_mean(key, TARGET_KEYS, otherwise=f"keys: {', '.join(TARGET_KEYS)}"))
        quantity = body.get("quantity")
        if not isinstance(quantity, str) or quantity not in UNIT_OF:
            raise InputError(f"{prefix}.quantity: '{quantity}' is not one of {', '.join(UNIT_OF)}",
                             where=where(f"{prefix}.quantity"))
        statistic = body.get("statistic", "at" if "at" in body else None)
        reads_frequency = statistic in ("max_frequency", "min_frequency")
        unit = "Hz" if reads_frequency else UNIT_OF[quantity]

        def q(key, target_unit):
            return None if body.get(key) is None else _spec_value(body[key], target_unit, quantity, where, f"{prefix}.{key}")

        if "amplitude" not in body:
            raise InputError(f"{prefix}: needs amplitude (e.g. 1mm)", where=where(prefix))
        band = None
        if "band" in body:
            band = parse_range(str(body["band"]), "Hz", where=f"{where(f'{prefix}.band')}: {prefix}.band")
        tolerance, relative = _tolerance(body.get("tolerance"), unit, where, f"{prefix}.tolerance")
        target = Target(name=str(name), quantity=quantity, statistic=str(statistic), amplitude=q("amplitude", "m"),
                        band=band, at=q("at", "Hz"), min=q("min", unit), max=q("max", unit), target=q("target", unit),
                        tolerance=tolerance, relative=relative)
        try:
            check_target(target)
        except InputError as exc:
            raise InputError(f"{prefix}: {exc.what}", where=where(prefix), hint=exc.hint) from None
        targets.append(target)
    return targets


def _spec_value(raw, unit: str, quantity: str, where, key: str) -> float:
    """A spec value in SI `unit`; a bare number (other than 0) is refused with the right form as hint
    (frequencies take Hz when bare, as everywhere)."""
    from hem_cli.units import NoUnit, parse_quantity, unit_hint

    try:
        return parse_quantity(raw, unit, where=f"{where(key)}: {key}")
    except NoUnit as exc:
        if unit != UNIT_OF[quantity]:
            raise
        raise InputError(exc.what, where=exc.where, hint=unit_hint(float(raw), unit, f"{key.rsplit('.', 1)[-1]}: ")) from None


def display_unit(target) -> str:
    """The unit a target's value and bounds are shown in: Hz for a frequency statistic."""
    return "Hz" if target.reads_frequency else SHOW_UNIT[target.quantity]


def _tolerance(raw, unit: str, where, key: str) -> tuple[float | None, bool]:
    """(tolerance, relative) of a target whose bounds are in SI `unit`: '10%' is relative (0.1);
    '20 N/mm', '2 deg' or '0.5 Hz' is absolute (SI). A bare number is refused: 10 could be 10 %
    or 10 N/mm."""
    import re

    from hem_cli.units import parse_quantity

    if raw is None:
        return None, True
    show = {"N/m": "N/mm"}.get(unit, unit)
    number = re.match(r"\s*([-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?)", str(raw))
    n = number.group(1) if number else "10"
    hint = f"write {key.rsplit('.', 1)[-1]}: {n}% (relative) or {n} {show} (absolute)"
    if _is_bare(raw) and float(raw) != 0:
        raise InputError(f"{key}: '{raw}' has no unit: a relative tolerance takes %, an absolute one {show}",
                         where=where(key), hint=hint)
    try:
        return parse_quantity(raw, unit, where=f"{where(key)}: {key}"), False
    except InputError as absolute:
        try:
            return parse_quantity(raw, "1", where=f"{where(key)}: {key}"), True
        except InputError:
            raise InputError(absolute.what, where=absolute.where, hint=hint) from None


def _is_bare(raw) -> bool:
    """A finite number without a unit: a YAML number, or text that is only a number."""
    import math

    if isinstance(raw, bool):
        return False
    try:
        return math.isfinite(float(raw))
    except (TypeError, ValueError):
        return False


def read_sweeps(paths: List[str]):
    """Concatenated sweep columns (SI; loss angle in degrees) from one or more sweep CSVs:
    frequency, amplitude, converged (True where absent), state ("" where absent),
    decoupler_offset, and the quantities of UNIT_OF (nan where absent, and where a point did
    not converge and has no number)."""
    import numpy as np
    import pandas as pd

    from hem_cli.tables import read_table

    columns: dict[str, list] = {k: [] for k in ("frequency", "amplitude", "converged", "state",
                                                 "decoupler_offset", *SWEEP_QUANTITIES)}
    for path in paths:
        table = read_table(path)
        _, f = table.require("frequency")
        _, a = table.require("amplitude")
        ok = flag_column(table, "converged", default=True)
        columns["frequency"].append(f)
        columns["amplitude"].append(a)
        columns["converged"].append(ok)
        frame = table.frame  # text, and nan offsets (no decoupler): not numbers for get()
        state = _header(table, "state")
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


def _header(table, name: str):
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

    header = _header(table, name)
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


def evaluate_spec(targets, sweeps: dict, static_stiffness: float | None = None):
    """The targets on sweep columns (read_sweeps); dynamic_ratio targets need the static
    stiffness Ks [N/m] (the set's rubber.Ks)."""
    import numpy as np

    from hem_cli.core.spec import evaluate

    results = []
    for t in targets:
        if t.quantity == "dynamic_ratio":
            if static_stiffness is None:
                raise InputError("dynamic_ratio (Kd / Ks) needs the static stiffness", where=t.name,
                                 hint="give --params mount.yaml (its rubber.Ks)")
            values = sweeps["K_dyn"] / static_stiffness
        else:
            values = sweeps[t.quantity]
        if np.isnan(values).all():
            raise InputError(f"the sweep has no {t.quantity} column", where=t.name)
        results.append(evaluate(t, sweeps["frequency"], sweeps["amplitude"], values,
                                converged=sweeps["converged"]))
    return results


def results_table(results):
    from rich.table import Table

    from hem_cli.core.spec import bound_text
    from hem_cli.units import from_si

    table = Table(title="design targets", title_justify="left")
    for column in ("target", "quantity", "amplitude", "where", "value", "bound", "margin", "result"):
        table.add_column(column, justify="right" if column in ("value", "margin") else "left")
    for r in results:
        unit = display_unit(r.target)
        k = from_si(1.0, unit) if unit not in ("deg", "Hz", "") else 1.0
        t = r.target
        where = f"{r.frequency:.4g} Hz" if t.statistic == "at" else f"{t.statistic} over {t.band[0]:g}-{t.band[1]:g} Hz (at {r.frequency:.4g} Hz)"
        bound = r.bound
        if t.target is None:
            bound = " and ".join(f"{op} {float(v) * k:.4g}" for op, v in (p.split() for p in r.bound.split(" and ")))
            margin = f"{r.margin * k:+.4g} {unit}"
        else:
            bound = bound_text(t, k, ".4g")
            margin = f"{100 * r.margin:+.3g}%" if t.margin_is_relative else f"{r.margin * k:+.4g} {unit}"
        if r.note:
            margin = r.note
        table.add_row(t.name, t.quantity, f"{t.amplitude * 1e3:g} mm", where, f"{r.value * k:.4g} {unit}", bound, margin,
                      "pass" if r.passed else ("UNDECIDED" if r.note else "FAIL"))
    return table


def static_stiffness_of(params: Optional[str]) -> float | None:
    """rubber.Ks [N/m] of the set at `params`, or None (no --params, or no Ks in it)."""
    if params is None:
        return None
    from hem_cli.params import load_params

    pset = load_params(params)
    return pset.value("rubber.Ks") if pset.has("rubber.Ks") else None


def junit_xml(results, spec: str, sweeps: List[str]) -> str:
    """The results as a JUnit XML report (the Ant/Jenkins form that GitLab, Jenkins and GitHub
    read): one <testsuite name="hem check SPEC">, one <testcase> per target (classname the spec's
    name); a missed target has a <failure> with the value, bound and margin, an undecided one
    (points not converged) an <error>."""
    import xml.etree.ElementTree as ET

    failures = sum(1 for r in results if not r.passed and not r.note)
    errors = sum(1 for r in results if r.note)
    suites = ET.Element("testsuites", name="hem check", tests=str(len(results)), failures=str(failures),
                        errors=str(errors))
    suite = ET.SubElement(suites, "testsuite", name=f"hem check {spec}", tests=str(len(results)),
                          failures=str(failures), errors=str(errors), skipped="0", time="0")
    ET.SubElement(ET.SubElement(suite, "properties"), "property", name="sweeps", value=" ".join(sweeps))
    for r, (value, bound, margin) in zip(results, (_shown(r) for r in results)):
        case = ET.SubElement(suite, "testcase", name=r.target.name, classname=spec, time="0")
        text = (f"{r.target.quantity} ({r.target.statistic}) at {r.target.amplitude * 1e3:g} mm: {value} "
                f"(at {r.frequency:.4g} Hz), bound {bound}, margin {margin}")
        if r.note:
            ET.SubElement(case, "error", message=f"undecided: {r.note}", type="undecided").text = text
        elif not r.passed:
            ET.SubElement(case, "failure", message=f"{value}: bound {bound} missed by {margin}",
                          type="target missed").text = text
        else:
            ET.SubElement(case, "system-out").text = text
    ET.indent(suites)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suites, encoding="unicode") + "\n"


def _shown(r) -> tuple[str, str, str]:
    """(value, bound, margin) of a target result as text with display units."""
    from hem_cli.core.spec import bound_text
    from hem_cli.units import from_si

    unit = display_unit(r.target)
    k = from_si(1.0, unit) if unit not in ("deg", "Hz", "") else 1.0
    margin = (f"{100 * r.margin:+.3g}%" if r.target.margin_is_relative else f"{r.margin * k:+.4g} {unit}")
    return f"{r.value * k:.4g} {unit}", f"{bound_text(r.target, k, '.4g')} {unit}", margin


def check_command(
    sweeps: List[str] = typer.Argument(..., help="Sweep CSV(s) written by hem sweep (or measured, same columns)."),
    spec: str = typer.Option(..., "--spec", help="Targets YAML (schema hem.spec/1)."),
    fmt: CheckFormat = typer.Option(CheckFormat.table, "--format", help="table or json."),
    junit: Optional[str] = typer.Option(None, "--junit", help="Also write the results as a JUnit XML report (one test case per target) for CI test views."),
    params: Optional[str] = typer.Option(None, "--params", help="The mount's parameter set: its rubber.Ks for dynamic_ratio (Kd / Ks) targets."),
) -> None:
    """Check design targets on a sweep: pass/fail table with margins; exit 4 when any target is missed.

    Example spec:

      targets:
        peak-loss-angle: {quantity: loss_angle, statistic: max, band: "8:15Hz", amplitude: 1mm, min: 40deg}
        peak-frequency: {quantity: loss_angle, statistic: max_frequency, band: "1:50Hz", amplitude: 1mm, target: 6.5Hz, tolerance: 0.5Hz}
        kd-100hz: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, max: 350 N/mm}
        kd-1hz: {quantity: K_dyn, at: 1Hz, amplitude: 1mm, target: 406 N/mm, tolerance: 10%}
        ratio-100hz: {quantity: dynamic_ratio, at: 100Hz, amplitude: 0.1mm, max: 3.5}   (with --params)

    Example: hem check out/sweep-1.csv out/sweep-2.csv --spec configs/example-spec.yaml

    In CI: hem check out/sweep-1.csv --spec configs/example-spec.yaml --junit targets.xml
    """
    from hem_cli.cli.common import check_outputs

    check_outputs({"--junit": junit}, {"SWEEP": list(sweeps), "--spec": spec, "--params": params})
    targets = load_spec(spec)
    results = evaluate_spec(targets, read_sweeps(sweeps), static_stiffness_of(params))
    if junit:
        from hem_cli.params import write_atomic

        write_atomic(junit, junit_xml(results, spec, list(sweeps)))
    if fmt == CheckFormat.json:
        import json

        def number(x):  # strict JSON: no NaN
            return None if x != x else x

        doc = [{"target": r.target.name, "quantity": r.target.quantity, "value": number(r.value),
                "frequency": r.frequency, "bound": r.bound, "margin": number(r.margin), "passed": r.passed,
                "note": r.note} for r in results]
        sys.stdout.write(json.dumps(doc, indent=1) + "\n")
    else:
        from rich.console import Console

        Console(highlight=False, width=None if sys.stdout.isatty() else 160).print(results_table(results))
    failed = [r.target.name for r in results if not r.passed]
    if failed:
        undecided = sum(1 for r in results if r.note)
        raise NotTrustworthy(f"{len(failed)} of {len(results)} targets missed"
                             + (f" ({undecided} undecided)" if undecided else "") + f": {', '.join(failed)}",
                             where=spec)
