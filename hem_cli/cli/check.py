"""`hem check`: design targets on a sweep, pass/fail, exit 4 when any target is missed (or read at
points not converged, UNDECIDED, or where the upper chamber cavitates, CAVITATION, unless the spec
allows it)."""

from __future__ import annotations

import sys
from enum import Enum
from typing import List, Optional

import typer

from hem_cli.errors import TargetsMissed


class CheckFormat(str, Enum):
    table = "table"
    json = "json"


def register(app: typer.Typer) -> None:
    app.command("check")(check_command)


def results_table(results):
    from rich.table import Table

    from hem_cli.io.targets import display_unit, result_text

    table = Table(title="design targets", title_justify="left")
    for column in ("target", "quantity", "amplitude", "where", "value", "bound", "margin", "result"):
        table.add_column(column, justify="right" if column in ("value", "margin") else "left")
    for r in results:
        t = r.target
        where = f"{r.frequency:.4g} Hz" if t.statistic == "at" else f"{t.statistic} over {t.band[0]:g}-{t.band[1]:g} Hz (at {r.frequency:.4g} Hz)"
        value, bound, margin = result_text(r)
        if r.note:
            margin = r.note
        table.add_row(t.name, t.quantity, f"{t.amplitude * 1e3:g} mm", where, value,
                      f"{bound} {display_unit(t)}".rstrip(), margin, r.verdict)
    notes = [f"{r.target.name}: {r.cavitation}" + (" (allow_cavitation: true)" if r.target.allow_cavitation else "")
             for r in results if r.cavitation]
    if notes:
        table.caption, table.caption_justify = "\n".join(notes), "left"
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
    name); a missed target has a <failure> with the value, bound and margin, one read at cavitating
    points (not allowed) a <failure> of type "cavitation", an undecided one (points not converged)
    an <error>."""
    import xml.etree.ElementTree as ET

    from hem_cli.io.targets import display_unit, result_text

    failures = sum(1 for r in results if not r.passed and not r.note)
    errors = sum(1 for r in results if r.note)
    suites = ET.Element("testsuites", name="hem check", tests=str(len(results)), failures=str(failures),
                        errors=str(errors))
    suite = ET.SubElement(suites, "testsuite", name=f"hem check {spec}", tests=str(len(results)),
                          failures=str(failures), errors=str(errors), skipped="0", time="0")
    ET.SubElement(ET.SubElement(suite, "properties"), "property", name="sweeps", value=" ".join(sweeps))
    for r, (value, bound, margin) in zip(results, (result_text(r) for r in results)):
        bound = f"{bound} {display_unit(r.target)}"
        case = ET.SubElement(suite, "testcase", name=r.target.name, classname=spec, time="0")
        text = (f"{r.target.quantity} ({r.target.statistic}) at {r.target.amplitude * 1e3:g} mm: {value} "
                f"(at {r.frequency:.4g} Hz), bound {bound}, margin {margin}")
        if r.cavitation:
            text += f"; {r.cavitation}" + (" (allowed)" if r.target.allow_cavitation else "")
        if r.note:
            ET.SubElement(case, "error", message=f"undecided: {r.note}", type="undecided").text = text
        elif r.verdict == "CAVITATION":
            ET.SubElement(case, "failure", message=f"{value}: {r.cavitation}; allow_cavitation: true in the spec "
                          "to accept it", type="cavitation").text = text
        elif not r.passed:
            ET.SubElement(case, "failure", message=f"{value}: bound {bound} missed by {margin}",
                          type="target missed").text = text
        else:
            ET.SubElement(case, "system-out").text = text
    ET.indent(suites)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suites, encoding="unicode") + "\n"


def check_command(
    sweeps: List[str] = typer.Argument(..., help="Sweep CSV(s) written by hem sweep (or measured, same columns)."),
    spec: str = typer.Option(..., "--spec", help="Targets YAML (schema hem.spec/1)."),
    fmt: CheckFormat = typer.Option(CheckFormat.table, "--format", help="table or json."),
    junit: Optional[str] = typer.Option(None, "--junit", help="Also write the results as a JUnit XML report (one test case per target) for CI test views."),
    params: Optional[str] = typer.Option(None, "--params", help="The mount's parameter set: its rubber.Ks for dynamic_ratio (Kd / Ks) targets."),
) -> None:
    """Check design targets on a sweep: pass/fail table with margins; exit 4 when any target is missed.

    A target read at points not converged is UNDECIDED, one read where the upper chamber cavitates
    (the sweep's cavitation column) is CAVITATION: both fail, unless allow_cavitation: true (for
    the spec, or in a target) accepts the latter. Two rows at one frequency and amplitude are refused.

    Example spec:

      spec: hem.spec/1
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
    from hem_cli.io.protocol import read_protocol_line
    from hem_cli.io.sweep_csv import read_sweeps
    from hem_cli.io.targets import evaluate_spec, load_spec, refuse_repeated_points

    check_outputs({"--junit": junit}, {"SWEEP": list(sweeps), "--spec": spec, "--params": params})
    targets = load_spec(spec)
    columns = read_sweeps(sweeps)
    for path in sweeps:  # a malformed or second protocol line is refused, as hem calibrate does
        read_protocol_line(path)
    refuse_repeated_points(columns)
    results = evaluate_spec(targets, columns, static_stiffness_of(params))
    if junit:
        from hem_cli.params import write_atomic

        write_atomic(junit, junit_xml(results, spec, list(sweeps)))
    if fmt == CheckFormat.json:
        import json

        def number(x):  # strict JSON: no NaN
            return None if x != x else x

        doc = [{"target": r.target.name, "quantity": r.target.quantity, "value": number(r.value),
                "frequency": r.frequency, "bound": r.bound, "margin": number(r.margin), "passed": r.passed,
                "note": r.note, "cavitation": r.cavitation, "result": r.verdict} for r in results]
        sys.stdout.write(json.dumps(doc, indent=1) + "\n")
    else:
        from rich.console import Console

        Console(highlight=False, width=None if sys.stdout.isatty() else 160).print(results_table(results))
    failed = [r.target.name for r in results if not r.passed]
    if failed:
        undecided = sum(1 for r in results if r.note)
        cavitating = sum(1 for r in results if r.verdict == "CAVITATION")
        why = [f"{undecided} undecided"] * bool(undecided) + [f"{cavitating} at cavitating points"] * bool(cavitating)
        raise TargetsMissed(f"{len(failed)} of {len(results)} targets missed"
                            + (f" ({', '.join(why)})" if why else "") + f": {', '.join(failed)}", where=spec,
                            hint="allow_cavitation: true in the spec accepts values read where the model cavitates"
                            if cavitating else None)
