"""`hem params show|validate|diff|convert`: look at a parameter set, or convert its rubber."""

from __future__ import annotations

import sys

import typer

from typing import Optional

from hem_cli.cli.common import (FormatOption, HemGroup, OutOption, check_outputs, command_line, emit_set, inputs_of,
                                load_input_set, read_input_set)
from hem_cli.errors import Differ, InputError, NotTrustworthy

app = typer.Typer(cls=HemGroup, help="Show, validate, compare and convert parameter sets.", no_args_is_help=True)


def register(root: typer.Typer) -> None:
    root.add_typer(app, name="params")


@app.command()
def show(path: str = typer.Argument("-", help="Parameter file, or - for stdin.")) -> None:
    """Show a parameter set in engineering units, with the provenance of each value.

    Example: hem params show mount.yaml
    """
    from rich.console import Console

    from hem_cli.cli.render import params_table, records_table

    pset = read_input_set(path)  # with a warning for each implausible magnitude
    console = Console(highlight=False)
    console.print(params_table(pset, title=None))
    if pset.provenance:
        console.print(records_table(pset))


@app.command()
def validate(
    path: str = typer.Argument("-", help="Parameter file, or - for stdin."),
    strict: bool = typer.Option(False, "--strict", help="Exit 4 on warnings too."),
) -> None:
    """Check schema and physical sanity: signs, typical ranges, terms too small to matter.

    Exit 0 when valid, 3 on errors (schema or physics), 4 with --strict on warnings.

    Example: hem params validate configs/shangguan2006.yaml
    """
    from hem_cli.sanity import physical_findings

    pset = load_input_set(path)  # its findings are this command's output, each once
    findings = physical_findings(pset)
    for f in findings:  # one line each, unwrapped
        sys.stderr.write(f"{f.level}: {f.key}: {f.message}\n")
    errors = [f for f in findings if f.level == "error"]
    warnings = [f for f in findings if f.level == "warning"]
    sys.stdout.write(f"{path}: {len(errors)} errors, {len(warnings)} warnings\n")
    if errors:
        raise InputError(f"{errors[0].key}: {errors[0].message}", where=path,
                         hint=f"{len(errors)} physical errors in all" if len(errors) > 1 else None)
    if strict and warnings:
        raise NotTrustworthy(f"{len(warnings)} warnings (--strict)", where=path)


@app.command()
def diff(
    a: str = typer.Argument(..., help="First parameter file."),
    b: str = typer.Argument(..., help="Second parameter file."),
    rtol: float = typer.Option(1e-9, "--rtol", help="Relative tolerance under which values count as equal (a number >= 0)."),
) -> None:
    """Compare two parameter sets value by value; exit 4 when they differ beyond --rtol.

    Example: hem params diff before.yaml after.yaml --rtol 0.01
    """
    from hem_cli.cli.render import display_unit, shown
    from hem_cli.params import DEFAULT_CONTACT, load_params
    from hem_cli.units import check_number

    check_number(rtol, where="--rtol", lo=0.0)  # NaN would make every value equal
    pa, pb = load_params(a), load_params(b)
    rows = []
    for key in sorted(set(pa.entries) | set(pb.entries)):
        va, vb = pa.value(key), pb.value(key)
        if va is None or vb is None:
            rows.append((key, va, vb, "only in " + (a if vb is None else b)))
            continue
        xs = va if isinstance(va, tuple) else (va,)
        ys = vb if isinstance(vb, tuple) else (vb,)
        if len(xs) != len(ys):
            rows.append((key, va, vb, "different lengths"))
            continue
        rel = max(abs(x - y) / max(abs(x), abs(y), 1e-300) for x, y in zip(xs, ys))
        if rel > rtol:
            rows.append((key, va, vb, f"rel. diff {rel:.3g}"))
    def text(p, key):
        if key == "decoupler.contact" and p.has_decoupler:
            return p.text.get(key, DEFAULT_CONTACT)
        return p.text.get(key)

    for key in sorted(set(pa.text) | set(pb.text)):
        if text(pa, key) != text(pb, key):
            rows.append((key, text(pa, key), text(pb, key), "text differs"))
    for key, va, vb, why in rows:
        if isinstance(va, (float, tuple)) or isinstance(vb, (float, tuple)):
            ua, ub = display_unit(key, pa), display_unit(key, pb)
            va, vb = f"{shown(va, ua)} {ua}", f"{shown(vb, ub)} {ub}"
        sys.stdout.write(f"{key}: {va} -> {vb} ({why})\n")
    if rows:
        raise Differ(f"{len(rows)} {'value differs' if len(rows) == 1 else 'values differ'} beyond rtol {rtol:g}", where=f"{a} vs {b}")
    sys.stdout.write(f"no differences beyond rtol {rtol:g}\n")


@app.command()
def convert(
    ctx: typer.Context,
    path: str = typer.Argument("-", help="Parameter file, or - for stdin."),
    rubber: str = typer.Option(..., "--rubber", help="The rubber form to convert to: chain (a causal Maxwell chain)."),
    at_frequency: Optional[str] = typer.Option(None, "--at-frequency", help="Reference frequency of the chain, e.g. 10Hz (a bare number is Hz): a hysteretic set's K* is matched there (default 10 Hz)."),
    out: Optional[str] = OutOption,
    fmt=FormatOption,
) -> None:
    """Convert a set's rubber to a time-domain form: a hysteretic (rubber.loss_factor) or fractional
    (rubber.fractional) rubber to the causal generalized Maxwell chain (rubber.chain) that the FMU
    and the state-space export need. Writes the new set (stdout, or -o); the input is
    overwritten only when -o names it.

    A hysteretic rubber becomes the chain of its constant loss angle, with the same K* at
    --at-frequency; its storage stiffness then rises with frequency, as a causal rubber's must
    (the manual, hem stiffness). A fractional rubber becomes the chain the LP model already uses for it.

    Example: hem params convert mount.yaml --rubber chain -o mount-chain.yaml
    """
    from hem_cli.steps.rubber import chain_entries, chain_summary
    from hem_cli.core.parameters import PARAMETERS
    from hem_cli.params import converted_to_chain, entry, merge, provenance_record
    from hem_cli.units import parse_frequency

    check_outputs({"-o/--out": out}, {"PARAMS": path}, in_place="PARAMS")
    if rubber.strip().lower() != "chain":
        raise InputError(f"'{rubber}' is not a form this converts to", where="--rubber",
                         hint="--rubber chain (a hysteretic or fractional rubber to its Maxwell chain)")
    f_ref = parse_frequency(at_frequency, where="--at-frequency") if at_frequency is not None else None
    pset = read_input_set(path)
    chain, Kr, method = converted_to_chain(pset, f_ref)
    updates = {**chain_entries(chain), "rubber.Kr": entry(Kr, "rubber.Kr")}
    remove = [p.key for p in PARAMETERS if p.forms is not None and ("chain" not in p.forms or p.name == "loss_angle")
              and pset.has(p.key)]  # the keys of the other forms, and a loss angle the new chain has its own
    record = provenance_record(command_line(ctx), inputs=inputs_of(path), method=method,
                               uncertainty={"rubber.chain": "a conversion of the set's rubber: no standard errors"})
    result = merge(pset, updates, record=record, record_prefix="convert", text={"rubber.damping": "chain"},
                   remove=remove)
    sys.stderr.write(f"hem: the rubber is now a Maxwell chain: {chain_summary(chain)}\n")
    emit_set(result, out=out, fmt=fmt)
