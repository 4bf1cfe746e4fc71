"""Design targets at the edge: a spec file (schema hem.spec/1) read into `core.spec.Target`s,
evaluated on the columns of sweep CSVs, and their results shown in display units. Used by
`hem check`, `hem pipeline` and its report."""

from __future__ import annotations

from hem_cli.errors import InputError

SPEC_SCHEMA = "hem.spec/1"

TARGET_KEYS = ("quantity", "statistic", "amplitude", "band", "at", "min", "max", "target", "tolerance",
               "allow_cavitation")
SPEC_KEYS = ("spec", "targets", "allow_cavitation")

UNIT_OF = {"K_dyn": "N/m", "K_storage": "N/m", "K_loss": "N/m", "loss_angle": "deg", "dynamic_ratio": "1"}

SHOW_UNIT = {"K_dyn": "N/mm", "K_storage": "N/mm", "K_loss": "N/mm", "loss_angle": "deg", "dynamic_ratio": ""}

SPEC_START = "with spec: hem.spec/1 and targets: {name: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 400 N/mm}}"


def load_spec(path: str):
    """Targets from a spec file (see `load_spec_text`); a file that is not UTF-8 YAML is refused."""
    from hem_cli.yamlio import read_text

    return load_spec_text(read_text(path, "spec"), path)


def load_spec_text(text: str, source: str):
    """Targets from spec YAML text: {spec: hem.spec/1, targets: {name: {...}}}; a spec file states
    its schema."""
    from hem_cli.yamlio import read_mapping

    data, lines = read_mapping(text, source, "spec", SPEC_START)
    return parse_spec(data, source, lines, schema_required=True)


def parse_spec(data, source: str, lines: dict | None = None, *, schema_required: bool = False):
    """Targets from a parsed spec. Every bound, target and tolerance carries its unit (units are
    never guessed; zero needs none): bounds and targets in the quantity's unit (N/mm, deg), a
    tolerance in % (relative) or in the quantity's unit (absolute). Frequencies (at, band) take Hz
    when bare, as everywhere. `allow_cavitation: true` (the spec's default for its targets, or a
    target's own) lets a target pass on points where the upper chamber cavitates. A spec file
    states `spec: hem.spec/1` (`schema_required`); a spec block inside a pipeline config or a
    study is covered by that file's schema. Errors name `source:line: targets.NAME.KEY`."""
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
        if key not in SPEC_KEYS:
            raise InputError(f"{key}: unknown key", where=where(str(key)),
                             hint=did_you_mean(key, SPEC_KEYS, otherwise="a spec has spec:, targets: and allow_cavitation:"))
    if schema_required and "spec" not in data:
        raise InputError(f"has no spec: {SPEC_SCHEMA} line: hem reads a spec that says it is one", where=source,
                         hint=f"add the line 'spec: {SPEC_SCHEMA}' at the top")
    check_schema(data.get("spec", SPEC_SCHEMA), SPEC_SCHEMA, key="spec", where=where("spec"))
    allow_all = _flag(data, "allow_cavitation", False, where)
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
                        tolerance=tolerance, relative=relative,
                        allow_cavitation=_flag(body, "allow_cavitation", allow_all, where, prefix))
        try:
            check_target(target)
        except InputError as exc:
            raise InputError(f"{prefix}: {exc.what}", where=where(prefix), hint=exc.hint) from None
        targets.append(target)
    return targets


def _flag(body: dict, key: str, default: bool, where, prefix: str = "") -> bool:
    """A true/false key of a spec or a target (YAML true/false only: 'yes' is text)."""
    if key not in body:
        return default
    if not isinstance(body[key], bool):
        name = f"{prefix}.{key}" if prefix else key
        raise InputError(f"{name}: '{body[key]}' is not true or false", where=where(name))
    return body[key]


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


def evaluate_spec(targets, sweeps: dict, static_stiffness: float | None = None):
    """The targets on sweep columns (read_sweeps); dynamic_ratio targets need the static
    stiffness Ks [N/m] (the set's rubber.Ks). `hem check` first refuses two rows at one frequency
    and amplitude (`refuse_repeated_points`: which one would a target read?); a pipeline's own
    sweeps may overlap (the model at one point twice)."""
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
                                converged=sweeps["converged"], cavitation=sweeps.get("cavitation")))
    return results


def refuse_repeated_points(sweeps: dict) -> None:
    """InputError naming the rows (`file:line`, read_sweeps' "row") when two rows of the sweep CSVs
    are at one frequency and amplitude (to 1e-9 and 1e-6 relative, the amplitude match of a target)."""
    import numpy as np

    f = np.asarray(sweeps["frequency"], float)
    a = np.asarray(sweeps["amplitude"], float)
    key = np.stack([np.round(np.log(f) / 1e-9), np.round(np.log(a) / 1e-6)], axis=1)
    _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    if (counts == 1).all():
        return
    i = int(np.sort(first[counts > 1])[0])
    same = np.flatnonzero((key == key[i]).all(axis=1))
    rows = sweeps.get("row", np.array([f"row {k + 1}" for k in range(f.size)]))
    places = [str(r) for r in rows[same]]
    path = places[0].rsplit(":", 1)[0]
    others = ["the same line again: the file is given twice" if p == places[0] else
              f"line {p.rsplit(':', 1)[1]}" if p.rsplit(":", 1)[0] == path else p for p in places[1:]]
    raise InputError(f"{len(same)} rows at {f[i]:.6g} Hz and {a[i] * 1e3:.6g} mm (also {', '.join(others)}): "
                     "a sweep has one row per frequency and amplitude", where=places[0],
                     hint="remove the repeated rows, or give each file once")


def result_text(r) -> tuple[str, str, str]:
    """(value, bound, margin) of a target result as text in display units (`display_unit`): value
    '412.3 N/mm', bound '<= 400' (without the unit), margin '-12.3 N/mm' or '+4.5%' (a relative
    tolerance); 4 significant digits."""
    from hem_cli.core.spec import bound_text
    from hem_cli.units import from_si

    unit = display_unit(r.target)
    k = from_si(1.0, unit) if unit not in ("deg", "Hz", "") else 1.0
    margin = (f"{100 * r.margin:+.3g}%" if r.target.margin_is_relative else f"{r.margin * k:+.4g} {unit}")
    return f"{r.value * k:.4g} {unit}", bound_text(r.target, k, ".4g"), margin
