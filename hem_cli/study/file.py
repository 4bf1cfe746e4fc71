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
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
from pathlib import Path

from hem_cli.errors import InputError
from hem_cli.study.spec import DESIGNS, DISTRIBUTIONS, SENSES, Design, Study, SweepPlan, Variable
from hem_cli.suggest import did_you_mean

SCHEMA = "hem.study/1"
TOP_KEYS = ("study", "base", "sweeps", "spec", "responses", "geometry", "variables", "design", "dask")
VARIABLE_KEYS = ("range", "scale", "levels", "distribution", "mean", "sd")
DESIGN_KEYS = ("method", "n", "seed", "levels", "objectives", "constraints", "generations")
# design method -> the design keys it reads (besides method); any other is refused
DESIGN_USES: dict[str, tuple[str, ...]] = {
    "factorial": ("levels",),
    "lhs": ("n", "seed"),
    "sobol": ("n", "seed"),
    "morris": ("n", "seed", "levels"),
    "saltelli": ("n", "seed"),
    "uncertainty": ("n", "seed"),
    "optimise": ("n", "seed", "objectives", "constraints", "generations"),
}
MAX_VARIANTS = 10**6
MAX_SAMPLES = 2**20
MAX_VARIANT_POINTS = 20_000  # sweep points of one variant, over all its sweeps (one hem sweep's cap)
DASK_ADDRESS = r"^(tcp|tls|inproc|ucx)://\S+$"


def _hint(name: str, valid) -> str:
    return did_you_mean(str(name), list(valid), cutoff=0.5, otherwise="one of: " + ", ".join(valid))


def load_study(path: str, *, base_set=None, commands=None) -> Study:
    """The study in `path`, every key checked (unknown keys, units, ranges, designs, objectives).

    base_set : the ParameterSet to use when `base:` is a pipeline config (the set its steps make:
    the caller runs them, `hem_cli.cli.study`; `base_pipeline` says whether it must).
    commands : the command tree a pipeline base's steps are checked against (`io.plan.load_plan`;
    without it only their form is)."""
    from hem_cli.yamlio import check_schema, read_mapping, read_text

    text = read_text(path, "study")
    data, lines = read_mapping(text, path, "study", f"with study: {SCHEMA}, base:, variables: and design:")

    def where(key: str) -> str:
        return f"{path}:{lines[key]}" if key in lines else path

    for key in data:
        if key not in TOP_KEYS:
            raise InputError(f"{key}: unknown key", where=where(str(key)), hint=_hint(key, TOP_KEYS))
    if "study" not in data:
        raise InputError(f"needs study: {SCHEMA} (the schema of a study file)", where=path,
                         hint=f"add study: {SCHEMA} as its first line")
    check_schema(data["study"], SCHEMA, key="study", where=where("study"))
    folder = Path(os.path.abspath(path)).parent  # as named: a linked folder keeps its own neighbours

    # -- base: a parameter set, or a pipeline config (its sweeps and spec are the defaults)
    if not data.get("base"):
        raise InputError("needs base: a parameter set (or a pipeline config)", where=path,
                         hint="add e.g. base: ../out/mount.yaml")
    base_path = _relative(folder, data["base"])
    base_text = read_text(base_path, "base of the study")
    plan = None
    if _is_pipeline(base_text, base_path):
        from hem_cli.io.plan import load_plan

        plan = load_plan(base_path, commands)
        from hem_cli.params import ParameterSet

        base = base_set if base_set is not None else ParameterSet()
    else:
        from hem_cli.params import parse_params_text

        base = parse_params_text(base_text, source=base_path, empty_ok=False)

    # -- sweeps and spec
    if data.get("sweeps") is not None:
        if not isinstance(data["sweeps"], list) or not data["sweeps"]:
            raise InputError("sweeps: a list of sweeps ({freq, points, amplitude})", where=where("sweeps"))
        sweeps = tuple(_sweep(_sweep_argv(e, f"sweeps[{i}]", where(f"sweeps[{i}]")), where(f"sweeps[{i}]"))
                       for i, e in enumerate(data["sweeps"], start=1))
    elif plan is not None and plan.sweeps:
        sweeps = tuple(_sweep(list(argv), f"{base_path}: sweeps[{i}]") for i, argv in enumerate(plan.sweeps, start=1))
    else:
        raise InputError("needs sweeps: what each variant runs", where=path,
                         hint='add sweeps: [{freq: "1:50", points: 50, amplitude: 1mm}]')
    spec, spec_source = (), None
    if data.get("spec") is not None:
        from hem_cli.io.targets import load_spec, parse_spec

        if isinstance(data["spec"], str):
            spec_source = _relative(folder, data["spec"])
            spec = tuple(load_spec(spec_source))
        else:
            spec_source = f"{path} (spec:)"
            spec = tuple(parse_spec(data["spec"], path, {k[5:]: n for k, n in lines.items() if k.startswith("spec.")}))
    elif plan is not None and plan.spec is not None:
        spec, spec_source = tuple(plan.spec), plan.spec_source
    _check_spec_covered(spec, sweeps, spec_source)
    points = sum(s.frequencies.size * s.amplitudes.size for s in sweeps)
    if points > MAX_VARIANT_POINTS:
        raise InputError(f"{points:,} sweep points per variant; at most {MAX_VARIANT_POINTS:,} over all sweeps",
                         where=where("sweeps") if data.get("sweeps") is not None else base_path,
                         hint="fewer points or amplitudes per sweep, or fewer sweeps")

    kd_at = _responses(data.get("responses"), where)
    for f in kd_at:
        if not any(s.frequencies.min() <= f <= s.frequencies.max() for s in sweeps):
            raise InputError(f"responses.kd_at: {f:g} Hz is outside every sweep, so no variant has it",
                             where=where("responses.kd_at"), hint="a frequency inside a sweep's range")
    geometry_raw = data.get("geometry") or {}
    if not isinstance(geometry_raw, dict):
        raise InputError("geometry: a mapping (inertia_track:, decoupler:)", where=where("geometry"))
    design = _design(data.get("design"), where)
    variables = _variables(data.get("variables"), base, design, where,
                           drawn={p for p in ("inertia_track", "decoupler") if geometry_raw.get(p) is not None})
    geometry = _geometry(geometry_raw, variables, base, folder, path, lines, where)
    spring = _spring(geometry_raw.get("spring"), variables, base, folder, where)
    scheduler, batch = _dask(data.get("dask"), where)
    study = Study(source=path, base=base, base_source=base_path, variables=variables, design=design,
                  sweeps=sweeps, spec=spec, spec_source=spec_source, kd_at=kd_at, geometry=geometry,
                  spring=spring, scheduler=scheduler, batch=batch, fingerprint=fingerprint(base, variables, design, sweeps, spec, kd_at,
                                                                            geometry, spring),
                  meta={"pipeline": base_path if plan is not None else None,
                        "scheduler_where": f"{where('dask.scheduler')}: dask.scheduler"})
    _check_objectives(study, where)
    idle = _inactive(study)
    if idle and data.get("variables") is None:  # an uncertainty design's own choice: those that act
        variables = tuple(v for v in variables if v.name not in idle)
        if not variables:
            raise InputError("none of the base set's values with a standard error acts on the variants",
                             where=where("base"), hint="give variables: with distributions")
        study = dataclasses.replace(study, variables=variables, fingerprint=fingerprint(
            base, variables, design, sweeps, spec, kd_at, geometry, spring))
    elif idle:
        name, (what, hint) = next(iter(idle.items()))
        raise InputError(f"variables.{name}: {what}", where=where(f"variables.{name}"), hint=hint)
    return study


def base_pipeline(path: str) -> str | None:
    """The pipeline config a study's `base:` names (relative to the working folder), or None when
    its base is a parameter set: the caller runs that pipeline for the set before `load_study`."""
    from hem_cli.yamlio import read_mapping, read_text

    data, _ = read_mapping(read_text(path, "study"), path, "study", f"with study: {SCHEMA}, base:, variables: and design:")
    if not isinstance(data.get("base"), str):
        return None
    base_path = _relative(Path(os.path.abspath(path)).parent, data["base"])
    return base_path if _is_pipeline(read_text(base_path, "base of the study"), base_path) else None


def fingerprint(base, variables, design, sweeps, spec, kd_at, geometry, spring=None) -> str:
    """A digest of what decides a study's rows: the base set, the variables, the design, the
    sweeps, the targets, the responses and the geometry (not the file's text: a study moved or
    commented keeps its journal; the executor and batch size do not count)."""
    from hem_cli.params import dump_params

    parts = [dump_params(base, header="-"), repr(variables), repr(design), repr([s.argv for s in sweeps]),
             repr(spec), repr(kd_at), repr(geometry)] + ([] if spring is None else [repr(spring)])
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _relative(folder: Path, value) -> str:
    p = Path(str(value))
    return os.path.relpath(p if p.is_absolute() else folder / p)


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
            raise InputError(f"{label}.{key}: unknown key", where=where, hint=_hint(key, SWEEP_KEYS))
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


def _responses(raw, where) -> tuple[float, ...]:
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
    return tuple(parse_frequency(v, where=f"{where('responses.kd_at')}: responses.kd_at") for v in values)


def _count(raw, key: str, where, lo: int, hi: int) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int):
        raise InputError(f"{key}: '{raw}' is not a whole number", where=where)
    if not lo <= raw <= hi:
        raise InputError(f"{key}: {raw} is outside {lo}..{hi:,}", where=where)
    return raw


def _design(raw, where) -> Design:
    at = where("design")
    if not isinstance(raw, dict) or "method" not in raw:
        raise InputError("needs design: {method: ..., n: ..., seed: ...}", where=at,
                         hint="methods: " + ", ".join(DESIGNS))
    method = str(raw["method"])
    if method not in DESIGNS:
        raise InputError(f"design.method: '{method}' is not a design", where=where("design.method"),
                         hint=_hint(method, DESIGNS))
    uses = DESIGN_USES[method]
    for key in raw:
        if key == "method" or key in uses:
            continue
        if key in DESIGN_KEYS:
            users = [m for m, keys in DESIGN_USES.items() if key in keys]
            raise InputError(f"design.{key}: design {method} does not use it (it reads {', '.join(uses)})",
                             where=where(f"design.{key}"), hint=f"leave it out; {key} is for method "
                             + " or ".join(users))
        raise InputError(f"design.{key}: unknown key", where=where(f"design.{key}"),
                         hint=did_you_mean(str(key), uses, cutoff=0.5, otherwise=f"design {method} reads "
                                           + ", ".join(uses)))
    if "seed" not in raw and method != "factorial":
        raise InputError("design.seed: needed, so that the study is reproducible", where=at, hint="add seed: 1")
    seed = _count(raw.get("seed", 0), "design.seed", where("design.seed"), 0, 2**32 - 1)
    n = 0
    if method != "factorial":
        if "n" not in raw:
            raise InputError(f"design.n: needed for {method}", where=at,
                             hint={"saltelli": "n: the base sample N (N (d + 2) variants; a power of 2)",
                                   "morris": "n: the number of trajectories r (r (d + 1) variants)",
                                   "optimise": "n: the population size"}.get(method, "n: the number of variants"))
        n = _count(raw["n"], "design.n", where("design.n"), 2 if method in ("morris", "optimise") else 1, MAX_SAMPLES)
        if method in ("saltelli", "sobol") and n & (n - 1):
            raise InputError(f"design.n: {n} is not a power of 2 (Sobol' sequences balance only there)",
                             where=where("design.n"), hint=f"n: {1 << (n.bit_length() - 1)} or {1 << n.bit_length()}")
    levels = _count(raw.get("levels", 3 if method == "factorial" else 4), "design.levels", where("design.levels"), 2, 1000)
    generations = _count(raw.get("generations", 10), "design.generations", where("design.generations"), 1, 10000)
    objectives = _objectives(raw.get("objectives"), where("design.objectives"))
    constraints = raw.get("constraints") or []
    if not isinstance(constraints, list) or not all(isinstance(c, str) for c in constraints):
        raise InputError("design.constraints: a list of responses that must be >= 0 (spec margins)",
                         where=where("design.constraints"))
    if method != "optimise" and (objectives or constraints):
        raise InputError("design.objectives and constraints go with method: optimise", where=at)
    return Design(method, n, seed, levels, objectives, tuple(constraints), generations)


def _objectives(raw, where: str) -> tuple[tuple[str, str], ...]:
    """['peak_loss_angle@1mm max', {kd@100Hz@0.1mm: min}] -> (name, sense) pairs."""
    if raw is None:
        return ()
    items = raw if isinstance(raw, list) else [raw]
    out = []
    for item in items:
        if isinstance(item, dict) and len(item) == 1:
            (name, sense), = item.items()
        elif isinstance(item, str) and len(item.split()) == 2:
            name, sense = item.split()
        else:
            raise InputError(f"design.objectives: '{item}' is not 'RESPONSE max' or 'RESPONSE min'", where=where)
        if str(sense) not in SENSES:
            raise InputError(f"design.objectives: '{sense}' is not max or min", where=where)
        out.append((str(name), str(sense)))
    return tuple(out)


def _variables(raw, base, design: Design, where, drawn=frozenset()) -> tuple[Variable, ...]:
    """The variables; for an uncertainty design without any, every scalar value of the set that
    has a standard error. drawn : the parts the study gives a drawing of (a drawing entry that is
    also a parameter key, decoupler.gap, is the drawing's there and the parameter elsewhere)."""
    from hem_cli.params import LIST_KEYS, QUANTITY_KEYS
    from hem_cli.study.geometry import QUANTITIES
    from hem_cli.study.spring import PREFIX as SPRING_PREFIX

    if raw is None and design.method == "uncertainty":
        raw = {k: "stderr" for k, e in base.entries.items() if k not in LIST_KEYS and e.stderr}
        if not raw:
            raise InputError("the base set has no standard errors to draw from", where=where("base"),
                             hint="give variables: with distributions")
    if not isinstance(raw, dict) or not raw:
        raise InputError("needs variables: {name: range or distribution}", where=where("variables"),
                         hint='e.g. variables: {inertia_track.Ii: "1.5e6:2.5e6 kg/m^4"}')
    known = [k for k in QUANTITY_KEYS if k not in LIST_KEYS] + list(QUANTITIES)
    out = []
    for name, body in raw.items():
        name = str(name)
        at = where(f"variables.{name}")
        label = f"variables.{name}"
        if name in LIST_KEYS:
            raise InputError(f"{label}: a list of values (the Ogden constants) is not a variable", where=at)
        if name in QUANTITIES and (name not in QUANTITY_KEYS or name.split(".")[0] in drawn):
            kind, unit = "geometry", QUANTITIES[name][0]
        elif name.startswith(SPRING_PREFIX):  # an entry of the spring geometry file (checked in _spring)
            kind, unit = "spring", "m"
        elif name in QUANTITY_KEYS:
            kind, unit = "parameter", _unit_of(name, base)
        else:
            raise InputError(f"{label}: not a parameter key or design quantity", where=at, hint=_hint(name, known))
        out.append(_variable(name, kind, unit, body, base, design, label, at))
    if design.method == "uncertainty":
        for v in out:
            if v.bounded:
                raise InputError(f"variables.{v.name}: an uncertainty study draws from distributions, not ranges",
                                 where=where(f"variables.{v.name}"), hint="write stderr, or a normal distribution")
    elif design.method in ("factorial", "morris", "optimise"):
        for v in out:
            if not v.bounded:
                raise InputError(f"variables.{v.name}: design {design.method} needs a range lo:hi",
                                 where=where(f"variables.{v.name}"), hint=f"write e.g. {v.name}: \"lo:hi UNIT\"")
    return tuple(out)


def _unit_of(key: str, base) -> str:
    from hem_cli.params import DEFAULT_CONTACT, E_UNIT, QUANTITY_KEYS

    if key == "decoupler.E":
        return E_UNIT[base.text.get("decoupler.contact", DEFAULT_CONTACT)]
    return QUANTITY_KEYS[key]


def _variable(name, kind, unit, body, base, design, label, at) -> Variable:
    from hem_cli.units import parse_quantity, parse_range

    if isinstance(body, str) and body.strip() == "stderr":
        entry = base.entries.get(name) if kind == "parameter" else None
        if entry is None or not entry.stderr:
            raise InputError(f"{label}: the base set has no standard error for it", where=at,
                             hint="give a distribution: {distribution: normal, mean: ..., sd: ...}")
        return Variable(name, unit, kind, "normal", mean=float(entry.value), sd=float(entry.stderr))
    if isinstance(body, str):
        body = {"range": body}
    if not isinstance(body, dict):
        raise InputError(f"{label}: a range 'lo:hi UNIT', stderr, or a mapping (range, distribution, ...)", where=at)
    for key in body:
        if key not in VARIABLE_KEYS:
            raise InputError(f"{label}.{key}: unknown key", where=at, hint=_hint(key, VARIABLE_KEYS))
    if "levels" in body and design.method != "factorial":
        raise InputError(f"{label}.levels: design {design.method} does not use it (a factorial design's points "
                         "along this variable)", where=at, hint="leave it out, or use design: {method: factorial}")
    levels = None if body.get("levels") is None else _count(body["levels"], f"{label}.levels", at, 2, 1000)
    distribution = str(body.get("distribution", "uniform"))
    if distribution not in DISTRIBUTIONS:
        raise InputError(f"{label}.distribution: '{distribution}' is not one of {', '.join(DISTRIBUTIONS)}", where=at)
    scale = str(body.get("scale", "linear"))
    if scale not in ("linear", "log"):
        raise InputError(f"{label}.scale: '{scale}' is not linear or log", where=at)
    if distribution in ("uniform", "loguniform"):
        if "range" not in body:
            raise InputError(f"{label}: needs range: 'lo:hi UNIT'", where=at)
        lo, hi = parse_range(str(body["range"]), unit, where=f"{at}: {label}.range")
        if (scale == "log" or distribution == "loguniform") and not lo > 0:
            raise InputError(f"{label}: a log scale needs a positive range", where=at)
        return Variable(name, unit, kind, "loguniform" if scale == "log" else distribution, low=lo, high=hi, levels=levels)
    if "mean" not in body or "sd" not in body:
        raise InputError(f"{label}: a {distribution} distribution needs mean and sd", where=at)
    mean = parse_quantity(body["mean"], unit, where=f"{at}: {label}.mean")
    sd = parse_quantity(body["sd"], unit if distribution == "normal" else "1", where=f"{at}: {label}.sd")
    if not sd > 0 or (distribution == "lognormal" and not mean > 0):
        raise InputError(f"{label}: sd must be positive (and a lognormal's median too)", where=at)
    return Variable(name, unit, kind, distribution, mean=mean, sd=sd, levels=levels)


def _geometry(raw: dict, variables, base, folder: Path, path: str, lines: dict, where):
    """The Geometry of the drawing entries the variables name (None when they name none): each
    part's base drawing (a file, a mapping inline, or {drawing:, band:, at:, stroke:, mesh:}), read
    by `hem fe`'s parser, every variable's range checked at both ends, then the base drawings' FE
    and the calibration rule (study.geometry.drawing_geometry)."""
    import dataclasses as dc

    from hem_cli.fe.drawings import DECOUPLER_SCHEMA, TRACK_SCHEMA, decoupler_from_dict, track_from_dict
    from hem_cli.fe.section_mesh import LEVELS
    from hem_cli.study.geometry import DEFAULT_STROKE, KEYS, MESH, OPTION_KEYS, PARTS, Design, base_entry, drawing_geometry
    from hem_cli.units import format_si, parse_frequency, parse_frequency_range, parse_quantity
    from hem_cli.yamlio import read_mapping, read_text

    for key in raw:
        if key not in ("inertia_track", "decoupler", "spring"):
            raise InputError(f"geometry.{key}: unknown key", where=where(f"geometry.{key}"),
                             hint="geometry has inertia_track:, decoupler: and spring:")
    parts = [p for p in PARTS if any(v.kind == "geometry" and v.name.startswith(p + ".") for v in variables)]
    if not parts:
        return None
    try:
        import skfem  # noqa: F401
    except ImportError:
        raise InputError("the drawings' variables need scikit-fem", where=where("geometry"),
                         hint="pip install 'hem-cli[fe]'") from None
    schema = {"inertia_track": TRACK_SCHEMA, "decoupler": DECOUPLER_SCHEMA}
    build = {"inertia_track": track_from_dict, "decoupler": decoupler_from_dict}
    designs = {}
    for part in parts:
        mine = [v for v in variables if v.kind == "geometry" and v.name.startswith(part + ".")]
        body = raw.get(part)
        at = where(f"geometry.{part}")
        if body is None:
            raise InputError(f"variables.{mine[0].name}: needs geometry.{part}, the base drawing (a {schema[part]} file "
                             "or mapping)", where=where(f"variables.{mine[0].name}"),
                             hint=f"add geometry: {{{part}: example-{part.split('_')[-1]}.yaml}} (the manual, Design studies)")
        options, prefix = {}, f"geometry.{part}"
        if isinstance(body, dict) and "drawing" in body:
            options = body
            for key in body:
                if key not in OPTION_KEYS[part]:
                    raise InputError(f"geometry.{part}.{key}: unknown key", where=where(f"geometry.{part}.{key}"),
                                     hint=_hint(key, OPTION_KEYS[part]))
            body, prefix = body["drawing"], f"geometry.{part}.drawing"
        if isinstance(body, str) and body:
            source = _relative(folder, body)
            doc, doc_lines = read_mapping(read_text(source, f"{part.replace('_', ' ')} drawing"), source,
                                          f"{part.replace('_', ' ')} drawing", f"with schema: {schema[part]}")
        elif isinstance(body, dict):
            source = path
            doc = body if "schema" in body else {"schema": schema[part], **body}
            doc_lines = {k[len(prefix) + 1:]: n for k, n in lines.items() if k.startswith(prefix + ".")}
        else:
            raise InputError(f"geometry.{part}: a {schema[part]} drawing (a file, or its mapping)", where=at)
        try:
            drawing = build[part](doc, source=source, lines=doc_lines)  # every check of `hem fe`
        except InputError as exc:
            if source != path or not exc.where.startswith(path):
                raise
            loc, _, key = exc.where.rpartition(": ")  # an inline drawing's key, named as the study's
            raise InputError(exc.what, where=f"{loc}: {prefix}.{key}" if loc else f"{at}: {prefix}",
                             hint=exc.hint) from None
        base_values = {}
        for v in mine:
            entry = v.name[len(part) + 1:]
            base_values[entry] = base_entry(part, doc, drawing, entry, where=f"{where(f'variables.{v.name}')}: "
                                                                                f"variables.{v.name}")
        probe = Design(part, source, doc, base_values, (1.0, 1.0), "", DEFAULT_STROKE, MESH)
        for v in mine:
            entry = v.name[len(part) + 1:]
            ends = (v.low, v.high) if v.bounded else tuple(float(x) for x in v.from_unit([0.0, 1.0]))
            for x in ends:
                try:
                    probe.drawing({entry: x})
                except InputError as exc:
                    shown = format_si(x, v.unit)
                    raise InputError(f"variables.{v.name}: at {shown} the drawing is refused: {exc.what}",
                                     where=where(f"variables.{v.name}"), hint=exc.hint) from None
        level = str(options.get("mesh", MESH))
        if level not in LEVELS:
            raise InputError(f"geometry.{part}.mesh: '{level}' is not one of {', '.join(LEVELS)}",
                             where=where(f"geometry.{part}.mesh"))
        if "band" in options and "at" in options:
            raise InputError(f"geometry.{part}: give band or at, not both", where=at)
        band, band_from, own = None, "", False
        if options.get("band") == "variant" and part == "inertia_track":
            own = True
        elif "band" in options:
            band = parse_frequency_range(str(options["band"]), where=f"{where(f'geometry.{part}.band')}: geometry.{part}.band")
            band_from = "the study's band"
        elif "at" in options:
            f = parse_frequency(options["at"], where=f"{where(f'geometry.{part}.at')}: geometry.{part}.at")
            band, band_from = (f, f), "the study's frequency"
        stroke = DEFAULT_STROKE
        if "stroke" in options:
            stroke = parse_quantity(options["stroke"], "m", where=f"{where(f'geometry.{part}.stroke')}: geometry.{part}.stroke")
            if not stroke > 0:
                raise InputError(f"geometry.{part}.stroke: must be positive", where=where(f"geometry.{part}.stroke"))
        designs[part] = dc.replace(probe, band=band, band_from=band_from, stroke=stroke, mesh=level, own_band=own,
                                   asked=tuple((k, options[k]) for k in ("band", "at") if k in options))
        for v in variables:
            if v.kind == "parameter" and v.name in KEYS[part]:
                raise InputError(f"variables.{v.name}: also set by the {part} drawing's variables", where=where(
                    f"variables.{v.name}"), hint="vary either the parameter or the drawing, not both")
    return drawing_geometry(designs, base, where=where("geometry"))


def _spring(raw, variables, base, folder: Path, where):
    """The Spring (study.spring) of the `spring.` variables, its base FE run and calibrated
    against the base set; None when the study varies none (a geometry.spring file is then unused)."""
    from hem_cli.study.spring import KEYS, calibrated_spring

    names = [v.name for v in variables if v.kind == "spring"]
    if not names:
        return None
    if not isinstance(raw, str) or not raw:
        at = where("geometry.spring") if raw is not None else where(f"variables.{names[0]}")
        raise InputError(f"variables.{names[0]}: needs geometry.spring, the base spring geometry (a hem.spring/1 file)",
                         where=at, hint="add geometry: {spring: example-spring.yaml} (the manual, Design studies)")
    for v in variables:
        if v.kind == "parameter" and v.name in KEYS:
            raise InputError(f"variables.{v.name}: also set by the spring geometry variables", where=where(
                f"variables.{v.name}"), hint="vary either the parameter or the spring geometry, not both")
    source = _relative(folder, raw)
    from hem_cli.fe.geometry import geometry_from_dict
    from hem_cli.study.spring import entries
    from hem_cli.yamlio import read_mapping, read_text

    doc, lines = read_mapping(read_text(source, "spring geometry"), source, "spring geometry",
                              "with schema: hem.spring/1 and conical: or polygon:")
    geometry_from_dict(doc, source=source, lines=lines).require_cavity()  # its own errors first, as hem fe gives them
    known = entries(doc)
    for name in names:
        if name not in known:
            raise InputError(f"variables.{name}: not a length entry of the spring geometry {source}",
                             where=where(f"variables.{name}"), hint=_hint(name, known))
    return calibrated_spring(source, names, base, where=where("geometry.spring"))


def _dask(raw, where) -> tuple[str | None, int | None]:
    if raw is None:
        return None, None
    if not isinstance(raw, dict):
        raise InputError("dask: a mapping (scheduler: tcp://HOST:8786, batch: N)", where=where("dask"))
    for key in raw:
        if key not in ("scheduler", "batch"):
            raise InputError(f"dask.{key}: unknown key", where=where(f"dask.{key}"), hint="scheduler, batch")
    batch = None if raw.get("batch") is None else _count(raw["batch"], "dask.batch", where("dask.batch"), 1, 10000)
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
                             where=where("design.objectives"), hint=_hint(name, names))
    for name in design.constraints:
        if name not in names:
            raise InputError(f"design.constraints: '{name}' is not a response of this study",
                             where=where("design.constraints"), hint=_hint(name, names))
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
