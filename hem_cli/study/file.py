"""Reading a study file (schema hem.study/1) into a `Study`, checked before anything runs.

    study: hem.study/1
    base: ../out/mount.yaml            # a parameter set, or a pipeline config (its steps make the set)
    sweeps:                            # as a pipeline's sweeps; default: the pipeline config's
      - {freq: "1:50", points: 50, amplitude: 1mm}
    spec: example-spec.yaml            # design targets (a file, or inline targets:); default: the pipeline's
    responses: {kd_at: [1Hz, 100Hz]}   # Kd at these frequencies, at every amplitude whose sweep covers them
    geometry:                          # the base design, for design quantities
      inertia_track: example-track.yaml   # a hem.track/1 drawing (a file or its mapping, or {drawing:, band:,
                                          # at:, stroke:, mesh:}): variables inertia_track.length, .section.width,
                                          # ... (study.geometry, by hem fe track; they set Ii, Ri1, Ri2)
      decoupler: example-decoupler.yaml   # hem.decoupler/1: decoupler.cage.holes, ..., decoupler.gap (Id, Rd1,
                                          # Rd2, Ad, gap)
      spring: example-spring.yaml      # a hem.spring/1 file: variables spring.conical.rise, ... (study.spring,
                                       # by FE; they set rubber.Ks, Kr, chamber.C1, Ap)
    variables:                         # a range with units, a distribution, or stderr (the set's)
      inertia_track.length: "80:140 mm"
      inertia_track.Ri1: {range: "5e7:2e8 N*s/m^5", scale: log}
      decoupler.gap: {distribution: normal, mean: 1 mm, sd: 0.05 mm}
      rubber.Kr: stderr
    design: {method: sobol, n: 64, seed: 1}
    dask: {scheduler: "tcp://head:8786", batch: 8}

Paths are relative to the study file. Units are never guessed: a range or a mean without a unit
is refused unless the quantity is dimensionless; a bare frequency is Hz, as everywhere.

The design: and variables: blocks are read by `study.file_design`, the geometry: block by
`study.file_drawings`; this module reads the rest and puts the Study together.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
from pathlib import Path

from hem_cli.errors import InputError
from hem_cli.study.fields import key_hint, relative_path, whole_number
from hem_cli.study.spec import Study, SweepPlan, Variable

SCHEMA = "hem.study/1"
TOP_KEYS = ("study", "base", "sweeps", "spec", "responses", "geometry", "variables", "design", "dask")
MAX_VARIANTS = 10**6
MAX_VARIANT_POINTS = 20_000  # sweep points of one variant, over all its sweeps (one hem sweep's cap)
DASK_ADDRESS = r"^(tcp|tls|inproc|ucx)://\S+$"
FORM = f"with study: {SCHEMA}, base:, variables: and design:"  # what a study file is, for the error of one that is not


def load_study(path: str, *, base_set=None, commands=None) -> Study:
    """The study in `path`, every key checked (unknown keys, units, ranges, designs, objectives).

    base_set : the ParameterSet to use when `base:` is a pipeline config (the set its steps make:
    the caller runs them, `hem_cli.cli.study`; `base_pipeline` says whether it must).
    commands : the command tree a pipeline base's steps are checked against (`io.plan.load_plan`;
    without it only their form is)."""
    from hem_cli.study.file_design import read_design, read_variables
    from hem_cli.study.file_drawings import read_geometry, read_spring
    from hem_cli.yamlio import read_mapping, read_text

    data, lines = read_mapping(read_text(path, "study"), path, "study", FORM)

    def where(key: str) -> str:
        return f"{path}:{lines[key]}" if key in lines else path

    _check_top(data, path, where)
    folder = Path(os.path.abspath(path)).parent  # as named: a linked folder keeps its own neighbours
    base, base_path, plan = _read_base(data.get("base"), folder, path, base_set, commands)
    sweeps = _read_sweeps(data.get("sweeps"), plan, base_path, path, where)
    spec, spec_source = _read_spec(data.get("spec"), plan, folder, path, lines)
    _check_spec_covered(spec, sweeps, spec_source)
    _check_variant_points(sweeps, where=where("sweeps") if data.get("sweeps") is not None else base_path)
    kd_at = _read_responses(data.get("responses"), sweeps, where)
    geometry_raw = data.get("geometry") or {}
    if not isinstance(geometry_raw, dict):
        raise InputError("geometry: a mapping (inertia_track:, decoupler:)", where=where("geometry"))
    design = read_design(data.get("design"), where)
    variables = read_variables(data.get("variables"), base, design, where,
                               drawn={p for p in ("inertia_track", "decoupler") if geometry_raw.get(p) is not None})
    geometry = read_geometry(geometry_raw, variables, base, folder, path, lines, where)
    spring = read_spring(geometry_raw.get("spring"), variables, base, folder, where)
    scheduler, batch = _read_dask(data.get("dask"), where)
    study = Study(source=path, base=base, base_source=base_path, variables=variables, design=design,
                  sweeps=sweeps, spec=spec, spec_source=spec_source, kd_at=kd_at, geometry=geometry,
                  spring=spring, scheduler=scheduler, batch=batch,
                  fingerprint=fingerprint(base, variables, design, sweeps, spec, kd_at, geometry, spring),
                  meta={"pipeline": base_path if plan is not None else None,
                        "scheduler_where": f"{where('dask.scheduler')}: dask.scheduler"})
    _check_objectives(study, where)
    return _without_inactive(study, chosen=data.get("variables") is None, where=where)


def _check_top(data: dict, path: str, where) -> None:
    """Known top-level keys, and the study: schema."""
    from hem_cli.yamlio import check_schema

    for key in data:
        if key not in TOP_KEYS:
            raise InputError(f"{key}: unknown key", where=where(str(key)), hint=key_hint(key, TOP_KEYS))
    if "study" not in data:
        raise InputError(f"needs study: {SCHEMA} (the schema of a study file)", where=path,
                         hint=f"add study: {SCHEMA} as its first line")
    check_schema(data["study"], SCHEMA, key="study", where=where("study"))


def _read_base(raw, folder: Path, path: str, base_set, commands):
    """(base set, its path, the pipeline plan or None) of `base:`: a parameter set, or a pipeline
    config (its sweeps and spec are the defaults; its set is `base_set`, made by the caller)."""
    from hem_cli.yamlio import read_text

    if not raw:
        raise InputError("needs base: a parameter set (or a pipeline config)", where=path,
                         hint="add e.g. base: ../out/mount.yaml")
    base_path = relative_path(folder, raw)
    base_text = read_text(base_path, "base of the study")
    if not _is_pipeline(base_text, base_path):
        from hem_cli.params import parse_params_text

        return parse_params_text(base_text, source=base_path, empty_ok=False), base_path, None
    from hem_cli.io.plan import load_plan
    from hem_cli.params import ParameterSet

    plan = load_plan(base_path, commands)
    return (base_set if base_set is not None else ParameterSet()), base_path, plan


def _read_sweeps(raw, plan, base_path: str, path: str, where) -> tuple[SweepPlan, ...]:
    """The study's sweeps, else the pipeline config's."""
    if raw is not None:
        if not isinstance(raw, list) or not raw:
            raise InputError("sweeps: a list of sweeps ({freq, points, amplitude})", where=where("sweeps"))
        return tuple(_sweep(_sweep_argv(e, f"sweeps[{i}]", where(f"sweeps[{i}]")), where(f"sweeps[{i}]"))
                     for i, e in enumerate(raw, start=1))
    if plan is not None and plan.sweeps:
        return tuple(_sweep(list(argv), f"{base_path}: sweeps[{i}]") for i, argv in enumerate(plan.sweeps, start=1))
    raise InputError("needs sweeps: what each variant runs", where=path,
                     hint='add sweeps: [{freq: "1:50", points: 50, amplitude: 1mm}]')


def _read_spec(raw, plan, folder: Path, path: str, lines: dict) -> tuple[tuple, str | None]:
    """(targets, their source) of `spec:` (a file, or the targets inline), else the pipeline
    config's, else none."""
    if raw is not None:
        from hem_cli.io.targets import load_spec, parse_spec

        if isinstance(raw, str):
            source = relative_path(folder, raw)
            return tuple(load_spec(source)), source
        return (tuple(parse_spec(raw, path, {k[5:]: n for k, n in lines.items() if k.startswith("spec.")})),
                f"{path} (spec:)")
    if plan is not None and plan.spec is not None:
        return tuple(plan.spec), plan.spec_source
    return (), None


def _check_variant_points(sweeps, where: str) -> None:
    points = sum(s.frequencies.size * s.amplitudes.size for s in sweeps)
    if points > MAX_VARIANT_POINTS:
        raise InputError(f"{points:,} sweep points per variant; at most {MAX_VARIANT_POINTS:,} over all sweeps",
                         where=where, hint="fewer points or amplitudes per sweep, or fewer sweeps")


def _without_inactive(study: Study, *, chosen: bool, where) -> Study:
    """The study without the variables that have no effect (`_inactive`) when the design chose
    them (an uncertainty design's values with a standard error); a variable the file names that
    has no effect is refused."""
    idle = _inactive(study)
    if not idle:
        return study
    if not chosen:
        name, (what, hint) = next(iter(idle.items()))
        raise InputError(f"variables.{name}: {what}", where=where(f"variables.{name}"), hint=hint)
    variables = tuple(v for v in study.variables if v.name not in idle)
    if not variables:
        raise InputError("none of the base set's values with a standard error acts on the variants",
                         where=where("base"), hint="give variables: with distributions")
    return dataclasses.replace(study, variables=variables, fingerprint=fingerprint(
        study.base, variables, study.design, study.sweeps, study.spec, study.kd_at, study.geometry, study.spring))


def base_pipeline(path: str) -> str | None:
    """The pipeline config a study's `base:` names (relative to the working folder), or None when
    its base is a parameter set: the caller runs that pipeline for the set before `load_study`."""
    from hem_cli.yamlio import read_mapping, read_text

    data, _ = read_mapping(read_text(path, "study"), path, "study", FORM)
    if not isinstance(data.get("base"), str):
        return None
    base_path = relative_path(Path(os.path.abspath(path)).parent, data["base"])
    return base_path if _is_pipeline(read_text(base_path, "base of the study"), base_path) else None


def fingerprint(base, variables, design, sweeps, spec, kd_at, geometry, spring=None) -> str:
    """A digest of what decides a study's rows: the base set, the variables, the design, the
    sweeps, the targets, the responses and the geometry (not the file's text: a study moved or
    commented keeps its journal; the executor and batch size do not count)."""
    from hem_cli.params import dump_params

    parts = [dump_params(base, header="-"), repr(variables), repr(design), repr([s.argv for s in sweeps]),
             repr(spec), repr(kd_at), repr(geometry)] + ([] if spring is None else [repr(spring)])
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _is_pipeline(text: str, source: str) -> bool:
    from hem_cli.yamlio import read_yaml

    data, _ = read_yaml(text, source)
    return isinstance(data, dict) and "pipeline" in data


def _sweep_argv(entry, label: str, where: str) -> list[str]:
    """A study's sweep entry (a pipeline's form) as `hem sweep` options."""
    from hem_cli.io.plan import SWEEP_KEYS

    if not isinstance(entry, dict):
        raise InputError(f"{label}: a mapping (freq, points, amplitude, ...)", where=where)
    argv: list[str] = []
    for key, value in entry.items():
        if key not in SWEEP_KEYS:
            raise InputError(f"{label}.{key}: unknown key", where=where, hint=key_hint(key, SWEEP_KEYS))
        if key == "linear":
            if not isinstance(value, bool):
                raise InputError(f"{label}.linear: true or false, not '{value}'", where=where)
            argv += ["--linear"] if value else []
            continue
        for v in value if isinstance(value, list) else [value]:
            argv += [f"--{key}", str(v)]
    return argv


def _sweep(argv: list[str], where: str) -> SweepPlan:
    """A SweepPlan from `hem sweep` grid options, read and checked as that command reads them
    (`io.sweep_options`, `io.sweep_grid`), so a study's sweep is exactly the command's."""
    from hem_cli.io.sweep_csv import MAX_POINTS
    from hem_cli.io.sweep_grid import parse_amplitudes, parse_frequencies
    from hem_cli.io.sweep_options import grid_options

    try:
        p = grid_options(argv)
    except InputError as exc:
        raise InputError(exc.what, where=where) from None
    try:
        freqs = parse_frequencies(p["freq"], p["points"], p["spacing"])
        amps = parse_amplitudes(p["amplitude"] or ["1mm", "0.1mm"], p["amplitude_points"])
    except InputError as exc:
        raise InputError(exc.what, where=f"{where}: {exc.where}", hint=exc.hint) from None
    if freqs.size * amps.size > MAX_POINTS:
        raise InputError(f"{freqs.size * amps.size} points; at most {MAX_POINTS} in one sweep", where=where)
    return SweepPlan(freqs, amps, bool(p["linear"]), tuple(argv))


def _check_spec_covered(spec, sweeps, source) -> None:
    """Every target reads points the sweeps have (an amplitude, a frequency inside): evaluated on
    the sweeps' grid with dummy values, so the error is the one `hem check` gives."""
    import numpy as np

    from hem_cli.core.spec import evaluate

    if not spec:
        return
    f = np.concatenate([np.tile(s.frequencies, s.amplitudes.size) for s in sweeps])
    a = np.concatenate([np.repeat(s.amplitudes, s.frequencies.size) for s in sweeps])
    for target in spec:
        try:
            evaluate(target, f, a, np.ones(f.size))
        except InputError as exc:
            raise InputError(f"{exc.where}: {exc.what}", where=f"{source}: the study's sweeps",
                             hint="add a sweep that covers the target, or leave the target out") from None


def _read_responses(raw, sweeps, where) -> tuple[float, ...]:
    """The frequencies [Hz] of responses.kd_at, each inside a sweep."""
    from hem_cli.units import parse_frequency

    if raw is None:
        return ()
    if not isinstance(raw, dict):
        raise InputError("responses: a mapping (kd_at: [1Hz, 100Hz])", where=where("responses"))
    for key in raw:
        if key != "kd_at":
            raise InputError(f"responses.{key}: unknown key", where=where(f"responses.{key}"), hint="kd_at")
    values = raw.get("kd_at") or []
    values = values if isinstance(values, list) else [values]
    kd_at = tuple(parse_frequency(v, where=f"{where('responses.kd_at')}: responses.kd_at") for v in values)
    for f in kd_at:
        if not any(s.frequencies.min() <= f <= s.frequencies.max() for s in sweeps):
            raise InputError(f"responses.kd_at: {f:g} Hz is outside every sweep, so no variant has it",
                             where=where("responses.kd_at"), hint="a frequency inside a sweep's range")
    return kd_at


def _read_dask(raw, where) -> tuple[str | None, int | None]:
    if raw is None:
        return None, None
    if not isinstance(raw, dict):
        raise InputError("dask: a mapping (scheduler: tcp://HOST:8786, batch: N)", where=where("dask"))
    for key in raw:
        if key not in ("scheduler", "batch"):
            raise InputError(f"dask.{key}: unknown key", where=where(f"dask.{key}"), hint="scheduler, batch")
    batch = None if raw.get("batch") is None else whole_number(raw["batch"], "dask.batch", where("dask.batch"), 1, 10000)
    scheduler = raw.get("scheduler")
    if scheduler is not None and not re.match(DASK_ADDRESS, str(scheduler)):
        raise InputError(f"dask.scheduler: '{scheduler}' is not a scheduler address", where=where("dask.scheduler"),
                         hint="e.g. tcp://HOST:8786")
    return (None if scheduler is None else str(scheduler)), batch


def _check_objectives(study: Study, where) -> None:
    from hem_cli.study.responses import response_names

    names = response_names(study)
    design = study.design
    for name, _ in design.objectives:
        if name not in names:
            raise InputError(f"design.objectives: '{name}' is not a response of this study",
                             where=where("design.objectives"), hint=key_hint(name, names))
    for name in design.constraints:
        if name not in names:
            raise InputError(f"design.constraints: '{name}' is not a response of this study",
                             where=where("design.constraints"), hint=key_hint(name, names))
    if design.method == "optimise" and not design.objectives and not study.spec:
        raise InputError("design optimise needs objectives, or a spec (the worst margin is then maximised)",
                         where=where("design"))


# keys outside the LP model that a study reads: the cavitation count's static pressure and vapour
# pressure (params.cavitation_conditions), and Ks for dynamic_ratio targets and that pressure
CAVITATION_KEYS = ("mount.preload", "fluid.vapour_pressure")


def _inactive(study: Study) -> dict[str, tuple[str, str]]:
    """Variable name -> (why, hint) for each variable that has no effect on the variants
    (hem_cli.core.relevance, the rule `hem calibrate --free` applies), judged on the model of the
    base design: the base set with every variable at its base value (a decoupler key merged only
    into a set that has one). A design quantity acts when one of the keys it sets does."""
    from hem_cli.core.parameters import by_key
    from hem_cli.core.relevance import inactive
    from hem_cli.params import entry, lp_params, merge
    from hem_cli.study.runner import base_values
    from hem_cli.study.variant import parameter_values

    base = study.base
    at_base = parameter_values(study, base_values(study))
    updates = {k: entry(v, k) for k, v in at_base.items() if base.has_decoupler or not k.startswith("decoupler.")}
    try:
        model = lp_params(merge(base, updates))
    except InputError as exc:
        raise InputError(f"the base design is not a complete model: {exc.what}", hint=exc.hint,
                         where=study.base_source + (f": {exc.where}" if exc.where else "")) from None
    linear = all(s.linear for s in study.sweeps)
    preload = base.value("mount.preload", 0.0) > 0 or "mount.preload" in study.names

    def why(key: str):
        """(why, hint) for a parameter key that does not act, else None."""
        if by_key[key].name is not None:
            idle = inactive(model, key, linear=linear)
            if idle is None:
                return None
            hint = (f"vary {', '.join(idle.instead)} instead" if idle.instead else
                    "a study of linear sweeps reads the linearised model: add a nonlinear sweep, or leave it out"
                    if linear and "linearised" in idle.why else "leave it out")
            return idle.why, hint
        if key in CAVITATION_KEYS:
            return None
        if key == "chamber.gas_volume":  # the bubble of the cavitation model, when the set has it
            if base.text.get("chamber.cavitation") == "model":
                return None
            return ("chamber.gas_volume has no effect: it is the gas of chamber.cavitation: model, and the base set "
                    "only flags cavitation", "set chamber.cavitation: model in the base set, or leave it out")
        if key == "rubber.Ks":
            if preload or any(t.quantity == "dynamic_ratio" for t in study.spec):
                return None
            return ("rubber.Ks has no effect here: the LP model reads Kr, and Ks only enters a dynamic_ratio "
                    "target or the static pressure under mount.preload", "vary rubber.Kr instead")
        return (f"the LP model does not read {key}, so it has no effect",
                "vary a parameter of the model (hem params show lists them) or a design quantity")

    out = {}
    for v in study.variables:
        keys = [v.name] if v.kind == "parameter" else [k for k in _derived(v) if k in at_base]
        reasons = [why(k) for k in keys]
        if keys and all(r is not None for r in reasons):
            what, hint = reasons[0]
            out[v.name] = (what if v.kind == "parameter" else f"it sets {', '.join(keys)}, and {what}", hint)
    return out


def _derived(variable: Variable) -> list[str]:
    """The parameter keys a design quantity or spring entry sets."""
    from hem_cli.study.geometry import DECOUPLER_KEYS, TRACK_KEYS
    from hem_cli.study.spring import KEYS as SPRING_KEYS

    if variable.kind == "spring":
        return list(SPRING_KEYS)
    return list(TRACK_KEYS if variable.name.startswith("inertia_track.") else DECOUPLER_KEYS)
