"""The design: and variables: blocks of a study file (`study.file.load_study`): the design's
method and the keys it reads, and each variable's kind, unit and range or distribution."""

from __future__ import annotations

from hem_cli.errors import InputError
from hem_cli.study.fields import key_hint, whole_number
from hem_cli.study.spec import DESIGNS, DISTRIBUTIONS, SENSES, Design, Variable
from hem_cli.suggest import did_you_mean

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
# design method -> what its n is, for the hint when n is missing
N_MEANS = {"saltelli": "n: the base sample N (N (d + 2) variants; a power of 2)",
           "morris": "n: the number of trajectories r (r (d + 1) variants)",
           "optimise": "n: the population size"}
MAX_SAMPLES = 2**20
BOUNDED = ("uniform", "loguniform")  # the distributions of a range lo:hi
NEEDS_RANGE = ("factorial", "morris", "optimise")  # the designs that read every variable's range


def read_design(raw, where) -> Design:
    """The Design of a study's design: block; `where(key)` is the file:line of a dotted key."""
    at = where("design")
    method = _design_method(raw, where)
    _check_design_keys(raw, method, where)
    if "seed" not in raw and method != "factorial":
        raise InputError("design.seed: needed, so that the study is reproducible", where=at, hint="add seed: 1")
    seed = whole_number(raw.get("seed", 0), "design.seed", where("design.seed"), 0, 2**32 - 1)
    n = 0 if method == "factorial" else _design_n(raw, method, where)
    levels = whole_number(raw.get("levels", 3 if method == "factorial" else 4), "design.levels", where("design.levels"),
                          2, 1000)
    generations = whole_number(raw.get("generations", 10), "design.generations", where("design.generations"), 1, 10000)
    objectives = read_objectives(raw.get("objectives"), where("design.objectives"))
    constraints = raw.get("constraints") or []
    if not isinstance(constraints, list) or not all(isinstance(c, str) for c in constraints):
        raise InputError("design.constraints: a list of responses that must be >= 0 (spec margins)",
                         where=where("design.constraints"))
    if method != "optimise" and (objectives or constraints):
        raise InputError("design.objectives and constraints go with method: optimise", where=at)
    return Design(method, n, seed, levels, objectives, tuple(constraints), generations)


def _design_method(raw, where) -> str:
    if not isinstance(raw, dict) or "method" not in raw:
        raise InputError("needs design: {method: ..., n: ..., seed: ...}", where=where("design"),
                         hint="methods: " + ", ".join(DESIGNS))
    method = str(raw["method"])
    if method not in DESIGNS:
        raise InputError(f"design.method: '{method}' is not a design", where=where("design.method"),
                         hint=key_hint(method, DESIGNS))
    return method


def _check_design_keys(raw: dict, method: str, where) -> None:
    """Only the keys the method reads (DESIGN_USES)."""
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


def _design_n(raw: dict, method: str, where) -> int:
    """design.n of a sampled design: given, in range, a power of 2 for Sobol' sequences."""
    if "n" not in raw:
        raise InputError(f"design.n: needed for {method}", where=where("design"),
                         hint=N_MEANS.get(method, "n: the number of variants"))
    n = whole_number(raw["n"], "design.n", where("design.n"), 2 if method in ("morris", "optimise") else 1, MAX_SAMPLES)
    if method in ("saltelli", "sobol") and n & (n - 1):
        raise InputError(f"design.n: {n} is not a power of 2 (Sobol' sequences balance only there)",
                         where=where("design.n"), hint=f"n: {1 << (n.bit_length() - 1)} or {1 << n.bit_length()}")
    return n


def read_objectives(raw, where: str) -> tuple[tuple[str, str], ...]:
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


def read_variables(raw, base, design: Design, where, drawn=frozenset()) -> tuple[Variable, ...]:
    """The variables; for an uncertainty design without any, every scalar value of the set that
    has a standard error. drawn : the parts the study gives a drawing of (a drawing entry that is
    also a parameter key, decoupler.gap, is the drawing's there and the parameter elsewhere)."""
    from hem_cli.params import LIST_KEYS, QUANTITY_KEYS
    from hem_cli.study.geometry import QUANTITIES

    raw = _given_or_stderr(raw, base, design, where)
    known = [k for k in QUANTITY_KEYS if k not in LIST_KEYS] + list(QUANTITIES)
    out = []
    for name, body in raw.items():
        name = str(name)
        at, label = where(f"variables.{name}"), f"variables.{name}"
        kind, unit = _kind_and_unit(name, base, drawn, known, label, at)
        out.append(read_variable(name, kind, unit, body, base, design, label, at))
    _check_design_reads(out, design, where)
    return tuple(out)


def _given_or_stderr(raw, base, design: Design, where) -> dict:
    """The variables: mapping; an uncertainty design without one draws every scalar value of the
    base set that has a standard error."""
    from hem_cli.params import LIST_KEYS

    if raw is None and design.method == "uncertainty":
        raw = {k: "stderr" for k, e in base.entries.items() if k not in LIST_KEYS and e.stderr}
        if not raw:
            raise InputError("the base set has no standard errors to draw from", where=where("base"),
                             hint="give variables: with distributions")
    if not isinstance(raw, dict) or not raw:
        raise InputError("needs variables: {name: range or distribution}", where=where("variables"),
                         hint='e.g. variables: {inertia_track.Ii: "1.5e6:2.5e6 kg/m^4"}')
    return raw


def _kind_and_unit(name: str, base, drawn, known: list[str], label: str, at: str) -> tuple[str, str]:
    """(kind, SI unit) of a variable: a drawing's entry ("geometry"), the spring geometry's
    ("spring", checked with the spring file) or a parameter key of the set ("parameter")."""
    from hem_cli.params import LIST_KEYS, QUANTITY_KEYS
    from hem_cli.study.geometry import QUANTITIES
    from hem_cli.study.spring import PREFIX as SPRING_PREFIX

    if name in LIST_KEYS:
        raise InputError(f"{label}: a list of values (the Ogden constants) is not a variable", where=at)
    if name in QUANTITIES and (name not in QUANTITY_KEYS or name.split(".")[0] in drawn):
        return "geometry", QUANTITIES[name][0]
    if name.startswith(SPRING_PREFIX):
        return "spring", "m"
    if name in QUANTITY_KEYS:
        return "parameter", _unit_of(name, base)
    raise InputError(f"{label}: not a parameter key or design quantity", where=at, hint=key_hint(name, known))


def _check_design_reads(variables: list[Variable], design: Design, where) -> None:
    """An uncertainty design draws from distributions; a factorial, Morris or optimise design
    reads ranges."""
    for v in variables:
        if design.method == "uncertainty" and v.bounded:
            raise InputError(f"variables.{v.name}: an uncertainty study draws from distributions, not ranges",
                             where=where(f"variables.{v.name}"), hint="write stderr, or a normal distribution")
        if design.method in NEEDS_RANGE and not v.bounded:
            raise InputError(f"variables.{v.name}: design {design.method} needs a range lo:hi",
                             where=where(f"variables.{v.name}"), hint=f"write e.g. {v.name}: \"lo:hi UNIT\"")


def _unit_of(key: str, base) -> str:
    from hem_cli.params import DEFAULT_CONTACT, E_UNIT, QUANTITY_KEYS

    if key == "decoupler.E":
        return E_UNIT[base.text.get("decoupler.contact", DEFAULT_CONTACT)]
    return QUANTITY_KEYS[key]


def read_variable(name: str, kind: str, unit: str, body, base, design: Design, label: str, at: str) -> Variable:
    """One variable from its entry: stderr (the base set's), a range 'lo:hi UNIT', or a mapping
    (range, scale, levels, distribution, mean, sd)."""
    if isinstance(body, str) and body.strip() == "stderr":
        return _stderr_variable(name, kind, unit, base, label, at)
    body = _variable_mapping(body, label, at)
    if "levels" in body and design.method != "factorial":
        raise InputError(f"{label}.levels: design {design.method} does not use it (a factorial design's points "
                         "along this variable)", where=at, hint="leave it out, or use design: {method: factorial}")
    levels = None if body.get("levels") is None else whole_number(body["levels"], f"{label}.levels", at, 2, 1000)
    distribution = str(body.get("distribution", "uniform"))
    if distribution not in DISTRIBUTIONS:
        raise InputError(f"{label}.distribution: '{distribution}' is not one of {', '.join(DISTRIBUTIONS)}", where=at)
    scale = str(body.get("scale", "linear"))
    if scale not in ("linear", "log"):
        raise InputError(f"{label}.scale: '{scale}' is not linear or log", where=at)
    if distribution in BOUNDED:
        return _ranged_variable(name, kind, unit, body, distribution, scale, levels, label, at)
    return _distributed_variable(name, kind, unit, body, distribution, levels, label, at)


def _stderr_variable(name: str, kind: str, unit: str, base, label: str, at: str) -> Variable:
    """A normal distribution of the base set's value and standard error."""
    entry = base.entries.get(name) if kind == "parameter" else None
    if entry is None or not entry.stderr:
        raise InputError(f"{label}: the base set has no standard error for it", where=at,
                         hint="give a distribution: {distribution: normal, mean: ..., sd: ...}")
    return Variable(name, unit, kind, "normal", mean=float(entry.value), sd=float(entry.stderr))


def _variable_mapping(body, label: str, at: str) -> dict:
    """A variable's entry as a mapping of known keys (a text is its range)."""
    if isinstance(body, str):
        body = {"range": body}
    if not isinstance(body, dict):
        raise InputError(f"{label}: a range 'lo:hi UNIT', stderr, or a mapping (range, distribution, ...)", where=at)
    for key in body:
        if key not in VARIABLE_KEYS:
            raise InputError(f"{label}.{key}: unknown key", where=at, hint=key_hint(key, VARIABLE_KEYS))
    return body


def _ranged_variable(name, kind, unit, body: dict, distribution: str, scale: str, levels, label, at) -> Variable:
    """A uniform (or, on a log scale, loguniform) variable over its range."""
    from hem_cli.units import parse_range

    if "range" not in body:
        raise InputError(f"{label}: needs range: 'lo:hi UNIT'", where=at)
    lo, hi = parse_range(str(body["range"]), unit, where=f"{at}: {label}.range")
    if (scale == "log" or distribution == "loguniform") and not lo > 0:
        raise InputError(f"{label}: a log scale needs a positive range", where=at)
    return Variable(name, unit, kind, "loguniform" if scale == "log" else distribution, low=lo, high=hi, levels=levels)


def _distributed_variable(name, kind, unit, body: dict, distribution: str, levels, label, at) -> Variable:
    """A normal (mean, sd) or lognormal (median, log-sd) variable."""
    from hem_cli.units import parse_quantity

    if "mean" not in body or "sd" not in body:
        raise InputError(f"{label}: a {distribution} distribution needs mean and sd", where=at)
    mean = parse_quantity(body["mean"], unit, where=f"{at}: {label}.mean")
    sd = parse_quantity(body["sd"], unit if distribution == "normal" else "1", where=f"{at}: {label}.sd")
    if not sd > 0 or (distribution == "lognormal" and not mean > 0):
        raise InputError(f"{label}: sd must be positive (and a lognormal's median too)", where=at)
    return Variable(name, unit, kind, distribution, mean=mean, sd=sd, levels=levels)
