"""`hem export table | nastran | ss | fmu`: the mount for vehicle and multibody simulation (issue #20).

Each command checks its outputs first (`check_outputs`: never an input, never a folder), calls the
library in `hem_cli.export`, and writes each file atomically.
"""

from __future__ import annotations

import shlex
from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import HemGroup, check_outputs, inputs_of, warn, write_text_result
from hem_cli.cli.lp_input import load_model, load_mount
from hem_cli.cli.sweep_checks import outside_validated_range, unconverged_error
from hem_cli.errors import InputError
from hem_cli.io.sweep_csv import MAX_POINTS, sweep_csv, sweep_rows
from hem_cli.io.sweep_grid import Spacing, parse_amplitudes, parse_frequencies

app = typer.Typer(cls=HemGroup, no_args_is_help=True,
                  help="The mount for system simulation: a stiffness table, Nastran bushings, linear state-space models, an FMI 2.0 FMU.")


def register(root: typer.Typer) -> None:
    root.add_typer(app, name="export")


def _grid(freq: str, points: int, spacing: Spacing, amplitude: List[str], amplitude_points: int):
    freqs = parse_frequencies(freq, points, spacing)
    amps = parse_amplitudes(amplitude, amplitude_points)
    if freqs.size * amps.size > MAX_POINTS:
        raise InputError(f"{freqs.size} frequencies x {amps.size} amplitudes = {freqs.size * amps.size} points; "
                         f"at most {MAX_POINTS}", where="--points", hint="split the grid into several runs")
    return freqs, amps


def sweep_command_line(params: str, freq: str, points: int, spacing: Spacing, amplitude: List[str],
                       amplitude_points: int) -> str:
    """The `hem sweep` command that computes the same grid (the same frequencies and amplitudes
    through the same solver, so the same numbers)."""
    words = ["hem", "sweep", params, "--freq", freq]
    if ":" in freq:
        words += ["--points", str(points), "--spacing", spacing.value]
    for a in amplitude:
        words += ["--amplitude", a]
    if any(":" in a for a in amplitude):
        words += ["--amplitude-points", str(amplitude_points)]
    return shlex.join(words)


@app.command("table")
def table_command(
    params: str = typer.Argument(..., help="Parameter set (FILE, or - for stdin)."),
    freq: str = typer.Option("1:200", "--freq", help="Frequencies: lo:hi (with --points, --spacing) or a list 5,10,20; a bare number is Hz."),
    points: int = typer.Option(50, "--points", help="Number of frequencies for a lo:hi range."),
    spacing: Spacing = typer.Option(Spacing.log, "--spacing", help="Spacing of a lo:hi range."),
    amplitude: Optional[List[str]] = typer.Option(None, "--amplitude", help="Peak amplitude with unit, or a range lo:hi (log-spaced, --amplitude-points); repeatable; default 0.05:2mm."),
    amplitude_points: int = typer.Option(8, "--amplitude-points", help="Number of amplitudes for a lo:hi amplitude range."),
    out: Optional[str] = typer.Option(None, "-o", "--out", help="Write the CSV here (atomically); default stdout."),
    json_out: Optional[str] = typer.Option(None, "--json", help="Also write the grid as JSON, SI units stated per quantity."),
) -> None:
    """The complex stiffness over a frequency x amplitude grid, for a multibody bushing.

    The CSV has the columns of hem sweep (frequency \\[Hz], amplitude \\[mm], K_storage, K_loss, K_dyn
    \\[N/mm], loss_angle \\[deg], ..., state, converged), amplitude-major, with the hem sweep command
    line that computes the same grid in its header. --json writes the same grid in SI: axes
    frequency \\[Hz] and amplitude \\[m], and per quantity its unit and values\\[i]\\[j] at amplitude i,
    frequency j, plus the equivalent viscous damping K''/(2 pi f) \\[N*s/m].

    Exit 4 (after writing) where a node did not converge.

    Example: hem export table mount.yaml --freq 1:200 --points 50 --amplitude 0.05:2mm --amplitude-points 8 -o table.csv --json table.json
    """
    import json

    from hem_cli.export.table import stiffness_table
    from hem_cli.params import provenance_record

    check_outputs({"-o/--out": out, "--json": json_out}, {"PARAMS": params})
    amplitude = list(amplitude or ["0.05:2mm"])
    freqs, amps = _grid(freq, points, spacing, amplitude, amplitude_points)
    _, mount = load_mount(params)
    outside_validated_range(freqs)
    table = stiffness_table(mount.params, freqs, amps)
    for w in table.result.warnings:
        warn(w)
    command = sweep_command_line(params, freq, points, spacing, amplitude, amplitude_points)
    header = (f"hem export table: K* over {freqs.size} frequencies x {amps.size} amplitudes of {params}, "
              f"amplitude-major\n# the same grid: {command}")
    if json_out:
        from hem_cli.params import write_atomic

        record = provenance_record(_this_command(), inputs=inputs_of(params), method=table.result.method)
        doc = table.to_document(sweep_commands=[command], provenance=record)
        write_atomic(json_out, json.dumps(doc, indent=1) + "\n")
    rows = sweep_rows(table.result, mount.static_pressure, mount.vapour_pressure, mount.cavitation_modelled)
    write_text_result(sweep_csv(rows, header), out)
    error = unconverged_error(table.result)
    if error:
        raise error


class FmuKind(str, Enum):
    cs = "cs"
    me = "me"
    both = "both"


class NastranUnits(str, Enum):
    n_mm_s = "N-mm-s"
    si = "SI"


class NastranDamping(str, Enum):
    b = "B"
    ge = "GE"


@app.command("nastran")
def nastran_command(
    params: str = typer.Argument(..., help="Parameter set (FILE, or - for stdin)."),
    amplitude: List[str] = typer.Option(..., "--amplitude", help="Peak amplitude with unit, or a range lo:hi (log-spaced, --amplitude-points); repeatable; one PBUSHT each."),
    units: NastranUnits = typer.Option(..., "--units", help="The model's unit system: N-mm-s (N/mm, N*s/mm) or SI (N/m, N*s/m); frequencies in Hz in both."),
    freq: str = typer.Option("1:200", "--freq", help="Frequencies of the tables: lo:hi (with --points, --spacing) or a list 5,10,20; a bare number is Hz."),
    points: int = typer.Option(50, "--points", help="Number of frequencies for a lo:hi range."),
    spacing: Spacing = typer.Option(Spacing.log, "--spacing", help="Spacing of a lo:hi range."),
    amplitude_points: int = typer.Option(8, "--amplitude-points", help="Number of amplitudes for a lo:hi amplitude range."),
    damping: NastranDamping = typer.Option(NastranDamping.b, "--damping", help="The loss as viscous damping B = K''/(2 pi f) or as structural damping GE = K''/K'."),
    component: int = typer.Option(1, "--component", help="The mount's axis in the CBUSH's element system: 1, 2 or 3."),
    pid: int = typer.Option(1, "--pid", help="Property id of the first amplitude's PBUSH/PBUSHT (then pid+1, ...)."),
    table_id: int = typer.Option(1, "--table-id", help="Id of the first TABLED1 (two an amplitude: K, then B or GE)."),
    large_field: bool = typer.Option(False, "--large-field", help="16-character fields (name*, 4 a line) instead of 8-character ones."),
    out: Optional[str] = typer.Option(None, "-o", "--out", help="Write the bulk data here (atomically); default stdout."),
) -> None:
    """Nastran bulk data: a frequency-dependent bushing (PBUSH + PBUSHT + 2 TABLED1) per amplitude.

    K(f) = K' = Re K* and, with --damping B (the default), B(f) = K''/(2 pi f), or with --damping GE,
    GE(f) = K''/K' (the loss factor), so that Nastran's K (1 + i GE) + i 2 pi f B is hem's K* = K' + i K''
    at each table frequency (the fields of the MSC Nastran Quick Reference Guide's PBUSH, PBUSHT and
    TABLED1). K* is the grid of hem export table (the same hem sweep, whose command line the file's
    header gives). Reference it by a CBUSH with the same PID; the PBUSH's nominal values are the
    lowest frequency's (statics and modes use them). The unit system is yours to name (--units):
    N-mm-s or SI.

    Exit 4 (after writing) where a node did not converge.

    Example: hem export nastran mount.yaml --amplitude 0.1mm --amplitude 1mm --freq 1:200 --points 40 --units N-mm-s -o mount.bdf
    """
    import sys

    from hem_cli import __version__
    from hem_cli.export.nastran import check_choices, check_frequencies, nastran_bushings
    from hem_cli.export.table import stiffness_table

    check_outputs({"-o/--out": out}, {"PARAMS": params})
    freqs, amps = _grid(freq, points, spacing, amplitude, amplitude_points)
    check_frequencies(freqs)
    check_choices(amps.size, damping=damping.value, component=component, pid=pid, table_id=table_id)
    _, model = load_model(params)
    outside_validated_range(freqs)
    table = stiffness_table(model, freqs, amps)
    for w in table.result.warnings:
        warn(w)
    bushings = nastran_bushings(table, damping=damping.value, component=component, pid=pid, table_id=table_id)
    record = inputs_of(params)
    source = params if not record else f"{params} (sha256 {record[0]['sha256']})"
    comments = [f"hem {__version__}: {_this_command()}",
                f"the mount of {source} as frequency-dependent CBUSH properties, one PID a peak amplitude",
                "K* = K' + i K'' at x = X sin(2 pi f t), X the peak: the first harmonic of the settled periodic state; "
                "the same grid: " + sweep_command_line(params, freq, points, spacing, amplitude, amplitude_points),
                "K(f) = K'" + ("; B(f) = K''/(2 pi f)" if damping.value == "B" else "; GE(f) = K''/K'")
                + ": Nastran's K (1 + i GE) + i 2 pi f B is K* at each table frequency",
                "use: CBUSH EID PID GA GB (orientation) with a PID below; frequency response reads the PBUSHT tables, "
                "statics and modes the PBUSH values (the lowest frequency's)",
                f"TABLED1 extrapolates linearly outside {freqs.min():g}..{freqs.max():g} Hz: keep the analysis inside it"]
    text = bushings.bulk_data(units.value, large_field=large_field, comments=comments)
    write_text_result(text, out)
    first, last = bushings.bushings[0].pid, bushings.bushings[-1].pid
    sys.stderr.write(f"hem: wrote {out if out and out != '-' else 'to stdout'}: {len(bushings.bushings)} PBUSH/PBUSHT (PID {first}"
                     + (f"..{last}" if last != first else "") + f"), K and {damping.value} over {freqs.size} "
                     f"frequencies, {units.value}, component {component}\n")
    error = unconverged_error(table.result)
    if error:
        raise error


def _this_command() -> str:
    from hem_cli.cli.common import State

    return shlex.join(["hem", "export", *State.argv])  # the export group's words (its parse_args sets them)


@app.command("ss")
def ss_command(
    params: str = typer.Argument(..., help="Parameter set (FILE, or - for stdin)."),
    amplitude: List[str] = typer.Option(..., "--amplitude", help="Peak amplitude with unit (one model each); repeatable, e.g. --amplitude 0.1mm --amplitude 1mm."),
    band: str = typer.Option("1:200", "--band", help="Frequency band of the fit, lo:hi (a bare number is Hz)."),
    points: int = typer.Option(80, "--points", help="Log-spaced frequencies fitted over the band (8..2000); the rule is checked at the midpoints too."),
    out: Optional[str] = typer.Option(None, "-o", "--out", help="Write the models as JSON here (atomically); default stdout."),
    mat: Optional[str] = typer.Option(None, "--mat", help="Also write a MATLAB .mat file (models{i}.A, .B, .C, .D, ...)."),
) -> None:
    """Linear state-space models (A, B, C, D) per amplitude, fitted to the complex stiffness.

    Inputs u = (x \\[m], dx/dt \\[m/s]), output F \\[N]: dz/dt = A z + B u, F = C z + D u, so that
    K(s) = d0 + d1 s + C (sI - A)^-1 b with D = (d0, d1) and B = (b, 0): K* grows like a spring plus
    a damper at high frequency, so the velocity is an input.
    Fit: vector fitting of hem sweep's K* over the band at each amplitude; the order is the
    smallest (up to 24) whose model is within 1 % in Kd and 0.5 deg in loss angle at every band
    point (and the midpoints), stable (eigenvalues of A in the left half-plane) and passive (Im
    K(jw) >= 0 at every frequency: the mount dissipates).

    Where no order meets that (K* of a nonlinear mount can jump where the decoupler plate changes
    regime, and need not be the response of any linear system), the best model is written, the
    reason is in its notes, and the exit code is 4.

    Example: hem export ss mount.yaml --amplitude 0.1mm --band 1:50 -o ss.json --mat ss.mat
    """
    import json

    from hem_cli.errors import NotTrustworthy
    from hem_cli.export.statespace import state_space_model
    from hem_cli.params import provenance_record, write_atomic
    from hem_cli.units import check_count, parse_frequency_range

    check_outputs({"-o/--out": out, "--mat": mat}, {"PARAMS": params})
    if mat is not None and not str(mat).endswith(".mat"):
        raise InputError(f"{mat}: a MATLAB file name ends in .mat", where="--mat")
    amps = parse_amplitudes(amplitude)
    lo, hi = parse_frequency_range(band, where="--band")
    check_count(points, where="--points", lo=8, hi=2000)
    _, model = load_model(params)
    outside_validated_range([lo, hi])
    fits = [state_space_model(model, float(a), band_hz=(lo, hi), points=points) for a in amps]
    record = provenance_record(_this_command(), inputs=inputs_of(params), method=fits[0].method.split("; order")[0])
    doc = {"schema": "hem.state-space/1",
           "convention": "dz/dt = A z + B u, F = C z + D u, u = [x, dx/dt]; x = X sin(wt) positive in compression, "
                         "F the force the mount transmits [N]",
           "models": [fit.to_document() for fit in fits], "provenance": record}
    if mat:
        import io

        import numpy as np
        from scipy.io import savemat

        def struct(fit):
            return {"A": fit.A, "B": fit.B, "C": fit.C, "D": fit.D, "amplitude": fit.amplitude,
                    "band": np.array([lo, hi]), "frequency": fit.frequency, "K": fit.K, "K_fit": fit.K_fit,
                    "kd_error": fit.kd_error, "phase_error_deg": fit.phase_error, "meets_rule": fit.meets_rule,
                    "inputs": "x [m], xdot [m/s]", "outputs": "F [N]"}

        cells = np.empty(len(fits), dtype=object)
        for i, fit in enumerate(fits):
            cells[i] = struct(fit)
        variables = {"models": cells, "amplitude": np.array([fit.amplitude for fit in fits])}
        if len(fits) == 1:
            variables.update(A=fits[0].A, B=fits[0].B, C=fits[0].C, D=fits[0].D)
        buffer = io.BytesIO()
        savemat(buffer, variables, do_compression=True)
        write_atomic(mat, buffer.getvalue())
    write_text_result(json.dumps(doc, indent=1) + "\n", out)
    failed = [fit for fit in fits if not fit.meets_rule]
    if failed:
        fit = failed[0]
        raise NotTrustworthy(f"{len(failed)} of {len(fits)} models miss the rule; at {fit.amplitude * 1e3:g} mm: "
                             + "; ".join(fit.notes), where="export ss",
                             hint="the best model is written; its kd_error and phase_error_deg say by how much"
                             + ("; a hysteretic rubber (constant loss angle at constant storage) is not causal, so no "
                                "stable linear model follows it over a wide band: hem params convert SET.yaml --rubber "
                                "chain -o chain.yaml gives its causal chain" if model.loss_factor is not None else ""))


@app.command("fmu")
def fmu_command(
    params: str = typer.Argument(..., help="Parameter set (FILE, or - for stdin)."),
    out: str = typer.Option(..., "-o", "--out", help="The FMU file to write (atomically), e.g. mount.fmu."),
    rtol: float = typer.Option(1e-6, "--rtol", help="Relative tolerance of the FMU's integrator (its start value; an FMU parameter)."),
    damping_frequency: Optional[str] = typer.Option(None, "--damping-frequency", help="For a set with a hysteretic rubber.loss_factor: the frequency at which the FMU's viscous rubber damper Br = eta Kr / (2 pi f) dissipates as much (a bare number is Hz)."),
    kind: FmuKind = typer.Option(FmuKind.cs, "--kind", help="cs: co-simulation (the FMU integrates, in doStep); me: model exchange (the importer's solver integrates its states); both: one FMU for either."),
) -> None:
    """An FMI 2.0 FMU of the nonlinear LP model, with the set's contact law: co-simulation (the
    default), model exchange (--kind me), or both in one file (--kind both).

    Inputs x \\[m] (displacement, positive in compression) and xdot \\[m/s] (its velocity: feed
    both); outputs F \\[N] and the internal states P1, P2 \\[Pa], Qi, Qd \\[m3/s], xd \\[m]. Every LP
    parameter is an FMU parameter with its SI unit and the set's value as start value; the contact
    law is compiled in. doStep integrates by an L-stable implicit Runge-Kutta method (SDIRK2) with
    error control, as the stiff contact needs. For model exchange the states z (V, Qi, Qd, xd, the
    chain's u_j) are the FMU's continuous states with their derivatives der(z), from the same
    generated right-hand side; it is continuous for every contact law, so there are no event
    indicators; use a stiff solver (CVode, BDF, Radau): the stop's contact has microsecond time
    constants. The C source is generated from the model's equations and compiled with the system
    C compiler (cc, or $CC) for this platform (binaries/linux64); sources/ ships it for other
    platforms.

    A rubber that is a Maxwell chain (the default of hem stiffness) is carried exactly, one state a
    branch. A hysteretic rubber (loss factor eta) has no time-domain form for an arbitrary input:
    convert it (hem params convert SET.yaml --rubber chain -o chain.yaml), or, with
    --damping-frequency f, the FMU's rubber is the viscous damper Br = eta Kr / (2 pi f), exact for
    a sine at f only (its loss angle grows above f and shrinks below it).

    Example: hem export fmu mount.yaml --kind me -o mount-me.fmu
    """
    from hem_cli.export.fmu import KINDS, build_fmu
    from hem_cli.params import provenance_record
    from hem_cli.units import check_number

    check_outputs({"-o/--out": out}, {"PARAMS": params})
    if out == "-" or not str(out).endswith(".fmu"):
        raise InputError(f"{out}: an FMU file name ends in .fmu", where=typed_out(), hint="e.g. -o mount.fmu")
    check_number(rtol, where="--rtol", lo=1e-12, hi=0.01)
    pset, model = load_model(params)
    if damping_frequency is not None:
        from hem_cli.core.lp_model import viscous_equivalent
        from hem_cli.units import parse_frequency

        f_damp = parse_frequency(damping_frequency, where="--damping-frequency")
        if model.loss_factor is None:
            form = "a Maxwell chain (rubber.chain)" if model.chain is not None else "viscous already (rubber.Br)"
            raise InputError(f"the set's rubber is {form}; --damping-frequency is for a hysteretic "
                             "rubber.loss_factor", where="--damping-frequency", hint="leave it out")
        model = viscous_equivalent(model, f_damp)
        warn(f"the FMU's rubber damper is viscous, Br = eta Kr / (2 pi f) = {model.Br:.4g} N*s/m at {f_damp:g} Hz: "
             "the set's hysteretic rubber at that frequency only")
    from hem_cli.cli.lp_input import mount_name

    record = provenance_record(_this_command(), inputs=inputs_of(params),
                               method=f"FMI 2.0 {KINDS[kind.value]}, C generated from hem_cli.export.equations"
                               + (", SDIRK2 in doStep" if kind != FmuKind.me else ""),
                               parameter_provenance={k: dict(v) for k, v in pset.provenance.items()})
    build = build_fmu(model, out, model_name=mount_name(pset, params), provenance=record, rtol=rtol, kind=kind.value)
    import sys

    sys.stderr.write(f"hem: wrote {out}: FMI 2.0 {KINDS[build.kind]}, contact {build.contact}, {len(build.parameters)} "
                     f"parameters, binaries/{build.platform} ({' '.join(build.compiler)})\n")


def typed_out() -> str:
    from hem_cli.cli.common import typed

    return typed(["-o", "--out"])
