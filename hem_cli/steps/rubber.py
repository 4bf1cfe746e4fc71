"""The stiffness step: the rubber spring's static stiffness Ks, its dynamic stiffness Kr and the
rubber's damping (a Maxwell chain by default, fitted to a loss angle or to a dynamic test), and the
pieces `fe_stiffness` shares: the stiffness and damping options in SI, Kr and the damping from Ks,
a static-stiffness result as parameter-set updates (rubber.*) with its method, quality record and
summary table."""

from __future__ import annotations

import math
from typing import Sequence

from hem_cli.errors import InputError
from hem_cli.steps.result import Deferred, StepResult, command_text, defaults_of, enum_value, finish, input_set, parse_units

MAX_ROWS = 1_000_000  # rows of a force-displacement record (the fit holds about 200 bytes a row)
FLAGS = {"fd": None, "window": "--range", "at": "--at", "at_force": "--at-force", "branch": "--branch",
         "factor": "--factor", "loss_angle": "--loss-angle", "at_frequency": "--at-frequency", "damping": "--damping",
         "loss_factor": "--loss-factor", "dynamic": "--dynamic", "min_r2": "--min-r2", "unit": "--unit"}

# core message fragment -> the option the user typed (rubber_dynamics knows no option names)
_DYNAMICS_OPTIONS = (
    ("dynamic factor", "--factor"),
    ("loss angle", "--loss-angle"),
    ("loss_angle", "--loss-angle"),
    ("at_frequency", "--at-frequency"),
    ("damping", "--damping"),
    ("loss factor", "--loss-factor"),
)



def stiffness(pset=None, *, fd: str | None = None, window: str | None = None, at: str | None = None,
              at_force: str | None = None, branch: str = "loading", factor: float = 1.4, loss_angle: str | None = None,
              at_frequency: str | None = None, damping: str | None = None, loss_factor: float | None = None,
              dynamic: str | None = None, min_r2: float | None = None, unit: Sequence[str] | None = None,
              command: str | None = None) -> StepResult:
    """`hem stiffness`: Ks from a force-displacement CSV `fd` (a least-squares line over `window`
    "lo:hi", or the tangent `at` a displacement / `at_force`; `branch` of a test loop: loading,
    unloading or mean), Kr = `factor` Ks, and the rubber's damping from `loss_angle` (a chain by
    default; `damping` "viscous" or "hysteretic", or a viscous Br "500N*s/m"; `loss_factor` eta),
    or the chain fitted to the dynamic test `dynamic`. Quantities as text with their unit. detail:
    (ks, dyn, x, f) of a static test; (fit, ks) with `dynamic`."""
    from hem_cli.core.stiffness import static_stiffness
    from hem_cli.tables import read_table
    from hem_cli.units import check_number

    branch = enum_value(branch)
    values = dict(fd=fd, window=window, at=at, at_force=at_force, branch=branch, factor=factor, loss_angle=loss_angle,
                  at_frequency=at_frequency, damping=damping, loss_factor=loss_factor, dynamic=dynamic, min_r2=min_r2,
                  unit=list(unit or []))
    command = command or command_text("stiffness", FLAGS, values, defaults_of(stiffness))
    if fd is None and dynamic is None:
        raise InputError("give a force-displacement test (fd), or a dynamic test (dynamic), or both", where="stiffness")
    opts = parse_options(window, at, at_force, loss_angle, at_frequency, damping)
    if dynamic is not None:
        given = [o for o, v in (("--loss-angle", loss_angle), ("--damping", damping), ("--loss-factor", loss_factor)) if v is not None]
        if given:
            raise InputError(f"--dynamic fits the rubber's damping from the test; {given[0]} says it again", where=given[0],
                             hint="leave it out, or drop --dynamic")
    check_dynamics_options(factor, loss_factor, opts)
    if min_r2 is not None:  # NaN would turn the gate off (every comparison with it is false)
        check_number(min_r2, where="--min-r2", lo=0.0, hi=1.0)
    units = parse_units(unit)
    pset = input_set(pset)

    if dynamic is not None:
        return _dynamic(command, fd, dynamic, opts, branch, units, pset, min_r2)
    table = read_table(fd, units=units, max_rows=MAX_ROWS)
    _, x = table.require("displacement")
    _, f = table.require("force")
    try:
        ks = static_stiffness(x, f, window=opts["window"], at=opts["at"], at_force=opts["at_force"], branch=branch,
                              source=fd)
    except InputError as exc:
        raise exc.renamed(STIFFNESS_OPTIONS) from None
    dyn = dynamics(ks, opts, factor, loss_factor, "stiffness")
    dropped, dropped_warnings = dropped_damping(pset, dyn)
    warnings = list(ks.warnings) + list(dyn.warnings) + stale_damping(pset, dyn) + dropped_warnings
    failures = []
    if min_r2 is not None and ks.r2 < min_r2:
        failures.append(f"R^2 of the line {ks.r2:.4f} < --min-r2 {min_r2}")
    updates, uncertainty = updates_of(ks, dyn, opts)

    def draw(path):
        from hem_cli.plots.stiffness import plot_stiffness

        plot_stiffness(ks, x, f, path)

    return finish("stiffness", pset, updates, command=command, inputs=[fd], method=method_of(ks, dyn),
                  quality=quality_of(ks, dyn), warnings=warnings, failures=failures,
                  table=Deferred(lambda: summary_table(ks, dyn)),
                  detail=(ks, dyn, x, f), draw=draw, remove=dropped, text=damping_text(dyn), uncertainty=uncertainty)


MAX_DYNAMIC_ROWS = 100_000  # rows of a dynamic test (frequency x amplitude points)


def read_dynamic(path: str, units: dict):
    """frequency [Hz] and complex K* [N/m] of a dynamic test of the rubber spring (columns frequency,
    K_dyn with loss_angle or K_storage with K_loss; amplitude optional, checked when given)."""
    import numpy as np

    from hem_cli.io.sweep_csv import MAX_AMPLITUDE, MIN_AMPLITUDE, check_column
    from hem_cli.tables import read_table
    from hem_cli.units import FREQUENCY_HINT, frequency_limits

    table = read_table(path, units=units, max_rows=MAX_DYNAMIC_ROWS)
    _, frequency = table.require("frequency")
    check_column(table, "frequency", frequency, *frequency_limits(), hint=FREQUENCY_HINT)
    if table.has("amplitude"):
        check_column(table, "amplitude", table.get("amplitude"), MIN_AMPLITUDE, MAX_AMPLITUDE)
    if table.has("K_dyn") and table.has("loss_angle"):
        kd, phi = table.get("K_dyn"), table.get("loss_angle")
        check_column(table, "K_dyn", kd, 1e-300, float("inf"))
        check_column(table, "loss_angle", phi, 0.0, 90.0)
        K = kd * np.exp(1j * np.radians(phi))
    elif table.has("K_storage") and table.has("K_loss"):
        K = table.get("K_storage") + 1j * table.get("K_loss")
        check_column(table, "K_loss", K.imag, 0.0, float("inf"))
    else:
        raise InputError("needs K_dyn and loss_angle columns, or K_storage and K_loss", where=f"{path}:{table.header_line}",
                         hint="headers like 'frequency [Hz]', 'K_dyn [N/mm]', 'loss_angle [deg]'")
    return frequency, K



def _dynamic(command, fd, dynamic, opts, branch, units, pset, min_r2) -> StepResult:
    """The chain fitted to a dynamic test (module docstring of core.rubber), Ks from `fd` if given."""
    from hem_cli.core.parameters import PARAMETERS
    from hem_cli.core.rubber import fit_dynamic
    from hem_cli.core.stiffness import CHAIN_REFERENCE_HZ, static_stiffness
    from hem_cli.params import entry
    from hem_cli.tables import read_table

    f, K = read_dynamic(dynamic, units)
    f_ref = opts["freq"] if opts["freq"] is not None else CHAIN_REFERENCE_HZ
    fit = fit_dynamic(f, K, f_ref=f_ref)
    c = fit.chain
    Kr, Kr_se = abs(c.K_ref), fit.stiffness_stderr(f_ref)
    updates = {**chain_entries(c, stderr=(fit.K_inf_stderr, list(fit.k_stderr))),
               "rubber.Kr": entry(Kr, "rubber.Kr", stderr=Kr_se)}
    warnings, failures, inputs = [], [], [dynamic]
    if fit.rms_rel > 0.05:
        warnings.append(f"the chain follows the dynamic test only to {100 * fit.rms_rel:.1f} % rms (amplitude dependence, "
                        "or a test of more than the rubber spring?)")
    ks = x = force = None
    if fd is not None:
        table = read_table(fd, units=units, max_rows=MAX_ROWS)
        x, force = table.require("displacement")[1], table.require("force")[1]
        try:
            ks = static_stiffness(x, force, window=opts["window"], at=opts["at"], at_force=opts["at_force"],
                                  branch=branch, source=fd)
        except InputError as exc:
            raise exc.renamed(STIFFNESS_OPTIONS) from None
        updates["rubber.Ks"] = entry(ks.Ks, "rubber.Ks", stderr=ks.Ks_stderr)
        updates["rubber.dynamic_factor"] = entry(Kr / ks.Ks, "rubber.dynamic_factor")
        warnings += list(ks.warnings)
        inputs.insert(0, fd)
        if min_r2 is not None and ks.r2 < min_r2:
            failures.append(f"R^2 of the line {ks.r2:.4f} < --min-r2 {min_r2}")
    remove = [p.key for p in PARAMETERS if p.forms is not None and ("chain" not in p.forms or p.name == "loss_angle")
              and pset.has(p.key)]  # the keys of the other forms, and a loss angle the new chain has its own
    method = (f"generalized Maxwell chain fitted to the dynamic test {dynamic} ({fit.n} points): nonnegative least "
              f"squares of the relative complex residual on {len(c.k)} fixed log-spaced tau (core.rubber.fit_dynamic); "
              f"Kr = |K*| at {f_ref:g} Hz")
    quality = {"rms_rel": fit.rms_rel, "max_rel": fit.max_rel, "n": fit.n, "active": fit.active,
               "loss_angle_deg_at_reference": math.degrees(c.loss_angle)}
    if ks is not None:
        quality.update(r2=ks.r2, static_method=ks.method)
    uncertainty = {"rubber.chain": "from the residuals and the active set's Jacobian (a branch on its bound k = 0 has "
                                   "standard error 0: not estimated)",
                   "rubber.Kr": "propagated from the chain's covariance"}

    def draw(path):
        if ks is None:
            raise InputError("--plot draws the force-displacement fit: it needs FD.csv", where="--plot")
        from hem_cli.plots.stiffness import plot_stiffness

        plot_stiffness(ks, x, force, path)

    summary = f"rubber chain from {dynamic}: {chain_summary(c)}, {100 * fit.rms_rel:.2g} % rms"
    return finish("stiffness", pset, updates, command=command, inputs=inputs, method=method, quality=quality,
                  warnings=warnings, failures=failures, table=summary, detail=(fit, ks), draw=draw, remove=remove,
                  text={"rubber.damping": "chain"}, uncertainty=uncertainty)


def parse_options(window, at, at_force, loss_angle, at_frequency, damping) -> dict:
    """The stiffness options in SI (window, at [m], at_force [N], phi [rad], freq [Hz], damping
    [N s/m]) and the damping form a loss angle is read in ("chain" unless --damping says otherwise).

    Each finite, with a unit of its dimension or a bare number in the unit its help names (m, N,
    deg, Hz, N*s/m); the loss angle positive, the damping non-negative, the frequency as every
    frequency in hem (units.parse_frequency). --damping is a form (chain, viscous, hysteretic: it
    needs --loss-angle, viscous also --at-frequency) or a viscous Br (not with --loss-angle);
    --at-frequency needs --loss-angle."""
    from hem_cli.core.stiffness import DAMPING_FORMS
    from hem_cli.units import parse_frequency, parse_option, parse_option_range

    form = damping.strip().lower() if damping is not None and damping.strip().lower() in DAMPING_FORMS else None
    if form is not None:
        damping = None
    if at is not None and at_force is not None:
        raise InputError("give the operating point as --at or --at-force, not both", where="--at/--at-force")
    if damping is not None and loss_angle is not None:
        raise InputError("give a viscous Br (--damping VALUE) or --loss-angle, not both", where="--damping/--loss-angle",
                         hint="--damping viscous --loss-angle 4deg --at-frequency 10Hz gives Br from the angle")
    if form is not None and loss_angle is None:
        raise InputError(f"--damping {form} says how to read --loss-angle; give --loss-angle too", where="--damping",
                         hint="e.g. --loss-angle 4deg" + (" --at-frequency 10Hz" if form == "viscous" else "")
                         + f" --damping {form}")
    if form == "viscous" and at_frequency is None:
        raise InputError("a viscous loss angle needs --at-frequency: Br = Kr tan(phi) / (2 pi f)", where="--at-frequency",
                         hint="e.g. --loss-angle 4deg --at-frequency 10Hz --damping viscous")
    if at_frequency is not None and loss_angle is None:
        raise InputError("it is the frequency of a loss angle; give --loss-angle too", where="--at-frequency",
                         hint="e.g. --loss-angle 4deg --at-frequency 10Hz")

    def q(text, unit, option, example, bare=None, **rule):  # bare: the documented default unit, if any
        return parse_option(text, unit, where=option, bare=bare, example=example, **rule) if text is not None else None

    deg = q(loss_angle, "deg", "--loss-angle", "4deg", bare="deg", sign="positive")
    return {"window": parse_option_range(window, "m", where="--range", bare="m", example="0:8mm") if window is not None else None,
            "at": q(at, "m", "--at", "2mm"), "at_force": q(at_force, "N", "--at-force", "2000N"),
            "phi": math.radians(deg) if deg is not None else None,
            "freq": parse_frequency(at_frequency, where="--at-frequency") if at_frequency is not None else None,
            "damping": q(damping, "N*s/m", "--damping", "500N*s/m", sign="non-negative"),
            "form": form or "chain"}


# core.stiffness argument names in its messages -> the options the user typed
STIFFNESS_OPTIONS = {"at_force": "--at-force", "(at)": "(--at)"}
MAX_DYNAMIC_FACTOR = 10.0  # --factor: Kr/Ks of rubber is 1.2..1.6 (a warning outside); above 10 no rubber
MAX_LOSS_FACTOR = 1.0  # --loss-factor: eta = tan(loss angle) of the rubber; 1 is 45 deg


def check_dynamics_options(factor: float, loss_factor: float | None, opts: dict | None = None) -> None:
    """--factor finite and at most MAX_DYNAMIC_FACTOR (its sign is the core's to refuse), --loss-factor
    finite in 0..MAX_LOSS_FACTOR and (with the parsed `opts`) not with another damping option."""
    from hem_cli.units import check_number

    check_number(factor, where="--factor", hi=MAX_DYNAMIC_FACTOR)
    if loss_factor is not None:
        check_number(loss_factor, where="--loss-factor", lo=0.0, hi=MAX_LOSS_FACTOR)
        if opts is not None and (opts["phi"] is not None or opts["damping"] is not None):
            other = "--loss-angle" if opts["phi"] is not None else "--damping"
            raise InputError(f"give the rubber's damping once: --loss-factor or {other}, not both",
                             where=f"--loss-factor/{other}", hint="--loss-angle 4deg is --loss-factor 0.0699 (tan 4 deg)")


def dynamics(ks, opts: dict, factor: float, loss_factor, command: str):
    """Kr, Br from Ks (core.rubber_dynamics), its errors relabelled with the option at fault."""
    from hem_cli.core.stiffness import rubber_dynamics

    try:
        return rubber_dynamics(ks.Ks, factor=factor, loss_angle=opts["phi"], at_frequency=opts["freq"],
                               damping=opts["damping"], loss_factor=loss_factor, form=opts["form"])
    except InputError as exc:
        if exc.where:
            raise
        option = next((o for frag, o in _DYNAMICS_OPTIONS if frag in exc.what), command)
        raise InputError(exc.what, where=option, hint=exc.hint) from None


def stale_damping(pset, dyn) -> list[str]:
    """A warning when the set's rubber.Br stays (this run sets none) though Kr changes under it:
    a Br from a loss angle was Kr tan(phi) / w with the old Kr."""
    import math

    if dyn.form is not None or not (pset.has("rubber.Br") and pset.has("rubber.Kr")):
        return []
    old = pset.value("rubber.Kr")
    if math.isclose(old, dyn.Kr, rel_tol=1e-9):
        return []
    e = pset.entries["rubber.Br"]
    return [f"rubber.Br = {e.value:.4g} N*s/m" + (f" (from {e.provenance})" if e.provenance else "")
            + f" is kept, but Kr changes from {old:.4g} to {dyn.Kr:.4g} N/m under it; give --loss-angle "
            "(a chain, or --damping viscous with --at-frequency) or --damping VALUE to set the damping again"]


_FORM_KEYS = {"chain": "rubber.chain", "viscous": "rubber.Br", "hysteretic": "rubber.loss_factor"}


def dropped_damping(pset, dyn) -> tuple[list[str], list[str]]:
    """The set's rubber keys of the other damping forms than the one this run writes (a set holds
    one form: core.parameters `forms`), and a warning for each form the set had."""
    from hem_cli.core.parameters import PARAMETERS

    if dyn.form is None:
        return [], []
    drop = [p.key for p in PARAMETERS if p.forms is not None and dyn.form not in p.forms and pset.has(p.key)]
    if dyn.form == "chain" and pset.has("rubber.chain.loss_angle"):
        drop.append("rubber.chain.loss_angle")  # the new chain has its own
    new = _FORM_KEYS[dyn.form]
    warnings = []
    for key in drop:
        e = pset.entries[key]
        if key.startswith("rubber.chain.") and key != "rubber.chain.K_inf":
            continue  # one warning for the chain, its K_inf's
        if key == "rubber.chain.K_inf":
            n = len(pset.value("rubber.chain.k", ()))
            warnings.append(f"rubber.chain (K_inf = {e.value:.4g} N/m, {n} branches)"
                            + (f" (from {e.provenance})" if e.provenance else "")
                            + f" is dropped: the rubber's damping is now {dyn.form}, {new}")
            continue
        warnings.append(f"{key} = {e.value:.4g} {'N*s/m' if key == 'rubber.Br' else ''}".rstrip()
                        + (f" (from {e.provenance})" if e.provenance else "")
                        + f" is dropped: the rubber's damping is now {dyn.form}, {new}")
    return drop, warnings


def damping_text(dyn) -> dict | None:
    """The set's rubber.damping for the form this run writes (None: it writes none)."""
    return None if dyn.form is None else {"rubber.damping": dyn.form}


def updates_of(ks, dyn, opts: dict) -> tuple[dict, dict]:
    """Parameter-set updates (rubber.*) and why each value without a standard error has none."""
    from hem_cli.params import entry

    kr_se = dyn.dynamic_factor * ks.Ks_stderr  # Kr = f Ks: Ks's standard error times the factor
    updates = {
        "rubber.Ks": entry(ks.Ks, "rubber.Ks", stderr=ks.Ks_stderr),
        "rubber.dynamic_factor": entry(dyn.dynamic_factor, "rubber.dynamic_factor"),
        "rubber.Kr": entry(dyn.Kr, "rubber.Kr", stderr=kr_se),
    }
    uncertainty = {
        "rubber.dynamic_factor": "given by --factor, no uncertainty",
        "rubber.Kr": "Kr = --factor x Ks: Ks's standard error times the factor (the factor has none)",
    }
    if dyn.Br is not None:
        if opts["phi"] is not None:  # Br = Kr tan(phi) / w: Kr's relative error
            updates["rubber.Br"] = entry(dyn.Br, "rubber.Br", stderr=dyn.Br * kr_se / dyn.Kr)
            uncertainty["rubber.Br"] = ("Br = Kr tan(--loss-angle) / (2 pi --at-frequency): Kr's relative standard "
                                        "error (the loss angle and frequency have none)")
        else:
            updates["rubber.Br"] = entry(dyn.Br, "rubber.Br")
            uncertainty["rubber.Br"] = "given by --damping, no uncertainty"
    if dyn.chain is not None:
        c, rel = dyn.chain.chain, kr_se / dyn.Kr
        updates.update(chain_entries(c, stderr=(c.K_inf * rel, [v * rel for v in c.k])))
        uncertainty["rubber.chain"] = ("the chain of the constant --loss-angle with |K*| = Kr at --at-frequency: each "
                                       "value carries Kr's relative standard error (the angle has none); the fit's own "
                                       f"rms error {dyn.chain.rms_rel:.2g} (relative, over 0.01 Hz - 10 kHz) is in quality")
    if dyn.loss_factor is not None:
        updates["rubber.loss_factor"] = entry(dyn.loss_factor, "rubber.loss_factor")
        uncertainty["rubber.loss_factor"] = ("tan(--loss-angle), no uncertainty (the loss angle has none)"
                                             if opts["phi"] is not None else "given by --loss-factor, no uncertainty")
    return updates, uncertainty


def chain_entries(c, *, stderr: tuple | None = None) -> dict:
    """rubber.chain.* entries of a core.rubber.MaxwellChain; stderr (of K_inf, of the k_j) or none."""
    from hem_cli.params import entry

    se_inf, se_k = stderr if stderr is not None else (None, None)
    return {"rubber.chain.K_inf": entry(c.K_inf, "rubber.chain.K_inf", stderr=se_inf),
            "rubber.chain.k": entry(c.k, "rubber.chain.k", stderr=se_k),
            "rubber.chain.tau": entry(c.tau, "rubber.chain.tau"),
            "rubber.chain.frequency": entry(c.f_ref, "rubber.chain.frequency")}


def chain_summary(c) -> str:
    """One line: the chain's branches, its loss angle over 1-200 Hz and how its storage rises."""
    import numpy as np

    f = np.geomspace(1.0, 200.0, 200)
    K = c.K(2 * np.pi * f)
    ang = np.degrees(np.angle(K))
    return (f"{len(c.k)} branches, {ang.min():.2f}..{ang.max():.2f} deg over 1-200 Hz, storage "
            f"{K[0].real * 1e-3:.5g} -> {K[-1].real * 1e-3:.5g} N/mm")


def _mm(lo: float, hi: float) -> str:
    return f"{lo * 1e3:.6g}..{hi * 1e3:.6g} mm"


def method_of(ks, dyn) -> str:
    lo, hi = ks.window
    if ks.method == "tangent":
        text = (f"tangent at {ks.at * 1e3:.6g} mm from a local cubic least-squares fit within {ks.tangent_fit.half_width * 1e3:.3g} mm "
                f"({ks.n_points} points; standard error with truncation {ks.tangent_fit.truncation * 1e-3:.2g} N/mm), "
                f"{ks.branch} branch; line over {_mm(lo, hi)} for R^2 and nonlinearity")
    else:
        text = f"least-squares line over {_mm(lo, hi)}, {ks.branch} branch"
    text += f"; Kr = {dyn.dynamic_factor:g} Ks"
    if dyn.loss_angle is not None and dyn.form == "viscous":
        text += f"; viscous Br = Kr tan({math.degrees(dyn.loss_angle):g} deg) / (2 pi {dyn.at_frequency:g} Hz)"
    elif dyn.loss_angle is not None and dyn.form == "chain":
        text += (f"; generalized Maxwell chain of the constant loss angle {math.degrees(dyn.loss_angle):g} deg, "
                 f"|K*| = Kr at {dyn.at_frequency:g} Hz: nonnegative least squares on {len(dyn.chain.chain.k)} "
                 "log-spaced tau over 0.01 Hz - 10 kHz (core.rubber.fit_loss_angle)")
    elif dyn.loss_angle is not None:
        text += (f"; hysteretic loss factor = tan({math.degrees(dyn.loss_angle):g} deg), the same loss angle at every "
                 "frequency" + (f" (given at {dyn.at_frequency:g} Hz)" if dyn.at_frequency is not None else ""))
    return text


def quality_of(ks, dyn) -> dict:
    """Diagnostics in SI (N/m, N, m, J); see hem_cli.core.stiffness.StaticStiffness."""
    q = {
        "r2": ks.r2,
        "nonlinearity": ks.nonlinearity,
        "n": ks.n_points,
        "method": ks.method,
        "branch": ks.branch,
        "is_loop": ks.is_loop,
        "window": list(ks.window),
        "line_slope": ks.line_slope,
        "line_intercept": ks.line_intercept,
        "secant": ks.secant,
        "tangent": ks.tangent,
    }
    if ks.at is not None:
        q["at"] = ks.at
        q["force_at"] = ks.force_at
    if ks.hysteresis is not None:
        h = ks.hysteresis
        q["hysteresis"] = {"energy": h.energy, "work_loading": h.work_loading, "relative": h.relative,
                           "max_force_gap": h.max_force_gap, "at_displacement": h.at_displacement}
    if dyn.loss_angle is not None:
        q["loss_angle_deg"] = math.degrees(dyn.loss_angle)
        q["damping_form"] = dyn.form
        if dyn.at_frequency is not None:
            q["at_frequency"] = dyn.at_frequency
    if dyn.chain is not None:
        q["chain"] = {"rms_rel": dyn.chain.rms_rel, "max_rel": dyn.chain.max_rel, "n": dyn.chain.n,
                      "branches": len(dyn.chain.chain.k)}
    return q


def summary_table(ks, dyn):
    from rich.table import Table

    title = f"static stiffness ({ks.method}, {ks.branch} branch, window {_mm(*ks.window)})"
    table = Table(title=title, title_justify="left")
    for column in ("quantity", "value", "unit"):
        table.add_column(column, justify="right" if column == "value" else "left")
    rows = [
        ("Ks", f"{ks.Ks * 1e-3:.5g} +- {ks.Ks_stderr * 1e-3:.2g}", "N/mm"),
        ("R^2 of the line", f"{ks.r2:.5f}", ""),
        ("nonlinearity", f"{100 * ks.nonlinearity:.2f}", "% of force range"),
        ("secant", f"{ks.secant * 1e-3:.5g}", "N/mm"),
        ("tangent", f"{ks.tangent * 1e-3:.5g}", "N/mm"),
        ("points", str(ks.n_points), ""),
    ]
    if ks.at is not None:
        rows.append(("operating point", f"{ks.at * 1e3:.4g} mm, {ks.force_at:.5g} N", ""))
    if ks.hysteresis is not None:
        h = ks.hysteresis
        rows += [("loop energy", f"{h.energy:.4g} ({100 * h.relative:.2f}% of loading work)", "J/cycle"),
                 ("max force gap", f"{h.max_force_gap:.4g} at {h.at_displacement * 1e3:.3g} mm", "N")]
    rows.append(("Kr", f"{dyn.Kr * 1e-3:.5g} (factor {dyn.dynamic_factor:g})", "N/mm"))
    if dyn.Br is not None:
        rows.append(("Br (viscous)", f"{dyn.Br:.5g}", "N*s/m"))
    if dyn.loss_factor is not None:
        rows.append(("loss factor (hysteretic)", f"{dyn.loss_factor:.4g}", ""))
    if dyn.chain is not None:
        rows.append(("rubber chain", chain_summary(dyn.chain.chain), ""))
    for row in rows:
        table.add_row(*row)
    return table
