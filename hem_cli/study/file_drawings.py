"""The geometry: block of a study file (`study.file.load_study`): the base drawings of the
inertia track and the decoupler (`study.geometry`, through `hem fe track|decoupler`) and the
spring geometry (`study.spring`, through `hem fe`) that the design quantities among the
variables are entries of."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from hem_cli.errors import InputError
from hem_cli.study.fields import key_hint, relative_path

GEOMETRY_KEYS = ("inertia_track", "decoupler", "spring")


def read_geometry(raw: dict, variables, base, folder: Path, path: str, lines: dict, where):
    """The Geometry of the drawing entries the variables name (None when they name none): each
    part's base drawing (a file, a mapping inline, or {drawing:, band:, at:, stroke:, mesh:}), read
    by `hem fe`'s parser, every variable's range checked at both ends, then the base drawings' FE
    and the calibration rule (study.geometry.drawing_geometry)."""
    from hem_cli.study.geometry import PARTS, drawing_geometry

    for key in raw:
        if key not in GEOMETRY_KEYS:
            raise InputError(f"geometry.{key}: unknown key", where=where(f"geometry.{key}"),
                             hint="geometry has inertia_track:, decoupler: and spring:")
    parts = [p for p in PARTS if _part_variables(p, variables)]
    if not parts:
        return None
    try:
        import skfem  # noqa: F401
    except ImportError:
        raise InputError("the drawings' variables need scikit-fem", where=where("geometry"),
                         hint="pip install 'hem-cli[fe]'") from None
    designs = {}
    for part in parts:
        designs[part] = _part_design(part, raw.get(part), _part_variables(part, variables), folder, path, lines, where)
        _check_not_a_parameter_too(part, variables, where)
    return drawing_geometry(designs, base, where=where("geometry"))


def _part_variables(part: str, variables) -> list:
    """The variables that are entries of this part's drawing."""
    return [v for v in variables if v.kind == "geometry" and v.name.startswith(part + ".")]


def _drawing_reader(part: str):
    """(schema, reader of a parsed document) of a part's drawing: `hem fe track|decoupler`'s."""
    from hem_cli.fe.drawings import DECOUPLER_SCHEMA, TRACK_SCHEMA, decoupler_from_dict, track_from_dict

    return {"inertia_track": (TRACK_SCHEMA, track_from_dict), "decoupler": (DECOUPLER_SCHEMA, decoupler_from_dict)}[part]


def _part_design(part: str, body, mine: list, folder: Path, path: str, lines: dict, where):
    """The study.geometry.Design of one part: its base drawing read and checked as `hem fe` reads
    it, every variable's range checked at both ends, and the options (band, at, stroke, mesh)."""
    from hem_cli.study.geometry import DEFAULT_STROKE, MESH, Design, base_entry

    schema, _ = _drawing_reader(part)
    if body is None:
        raise InputError(f"variables.{mine[0].name}: needs geometry.{part}, the base drawing (a {schema} file "
                         "or mapping)", where=where(f"variables.{mine[0].name}"),
                         hint=f"add geometry: {{{part}: example-{part.split('_')[-1]}.yaml}} (the manual, Design studies)")
    options, body, prefix = _drawing_options(part, body, where)
    source, doc, doc_lines = _drawing_document(part, body, prefix, folder, path, lines, where)
    drawing = _checked_drawing(part, doc, source, doc_lines, path, prefix, where(f"geometry.{part}"))
    base_values = {_entry(part, v): base_entry(part, doc, drawing, _entry(part, v),
                                               where=f"{where(f'variables.{v.name}')}: variables.{v.name}")
                   for v in mine}
    probe = Design(part, source, doc, base_values, (1.0, 1.0), "", DEFAULT_STROKE, MESH)
    _check_range_ends(probe, part, mine, where)
    level = _mesh_level(part, options, where)
    band, band_from, own = _band(part, options, where)
    stroke = _stroke(part, options, where)
    return dataclasses.replace(probe, band=band, band_from=band_from, stroke=stroke, mesh=level, own_band=own,
                               asked=tuple((k, options[k]) for k in ("band", "at") if k in options))


def _entry(part: str, variable) -> str:
    """The drawing entry a variable names: inertia_track.length -> length."""
    return variable.name[len(part) + 1:]


def _drawing_options(part: str, body, where) -> tuple[dict, object, str]:
    """(options, drawing, key prefix of the drawing's entries) of geometry.PART: a drawing, or
    {drawing:, band:, at:, stroke:, mesh:}."""
    from hem_cli.study.geometry import OPTION_KEYS

    if not (isinstance(body, dict) and "drawing" in body):
        return {}, body, f"geometry.{part}"
    for key in body:
        if key not in OPTION_KEYS[part]:
            raise InputError(f"geometry.{part}.{key}: unknown key", where=where(f"geometry.{part}.{key}"),
                             hint=key_hint(key, OPTION_KEYS[part]))
    return body, body["drawing"], f"geometry.{part}.drawing"


def _drawing_document(part: str, body, prefix: str, folder: Path, path: str, lines: dict, where):
    """(source, document, dotted key -> line) of a drawing given as a file or inline."""
    from hem_cli.yamlio import read_mapping, read_text

    schema, _ = _drawing_reader(part)
    what = f"{part.replace('_', ' ')} drawing"
    if isinstance(body, str) and body:
        source = relative_path(folder, body)
        doc, doc_lines = read_mapping(read_text(source, what), source, what, f"with schema: {schema}")
        return source, doc, doc_lines
    if isinstance(body, dict):
        doc = body if "schema" in body else {"schema": schema, **body}
        return path, doc, {k[len(prefix) + 1:]: n for k, n in lines.items() if k.startswith(prefix + ".")}
    raise InputError(f"geometry.{part}: a {schema} drawing (a file, or its mapping)", where=where(f"geometry.{part}"))


def _checked_drawing(part: str, doc: dict, source: str, doc_lines: dict, path: str, prefix: str, at: str):
    """The drawing by `hem fe`'s reader, every check of `hem fe`; an inline drawing's errors name
    its key as the study file has it."""
    _, build = _drawing_reader(part)
    try:
        return build(doc, source=source, lines=doc_lines)
    except InputError as exc:
        if source != path or not exc.where.startswith(path):
            raise
        loc, _, key = exc.where.rpartition(": ")
        raise InputError(exc.what, where=f"{loc}: {prefix}.{key}" if loc else f"{at}: {prefix}",
                         hint=exc.hint) from None


def _check_range_ends(probe, part: str, mine: list, where) -> None:
    """The drawing takes every variable at both ends of its range (a distribution: at u = 0, 1)."""
    from hem_cli.units import format_si

    for v in mine:
        ends = (v.low, v.high) if v.bounded else tuple(float(x) for x in v.from_unit([0.0, 1.0]))
        for x in ends:
            try:
                probe.drawing({_entry(part, v): x})
            except InputError as exc:
                raise InputError(f"variables.{v.name}: at {format_si(x, v.unit)} the drawing is refused: {exc.what}",
                                 where=where(f"variables.{v.name}"), hint=exc.hint) from None


def _mesh_level(part: str, options: dict, where) -> str:
    from hem_cli.fe.section_mesh import LEVELS
    from hem_cli.study.geometry import MESH

    level = str(options.get("mesh", MESH))
    if level not in LEVELS:
        raise InputError(f"geometry.{part}.mesh: '{level}' is not one of {', '.join(LEVELS)}",
                         where=where(f"geometry.{part}.mesh"))
    return level


def _band(part: str, options: dict, where) -> tuple[tuple[float, float] | None, str, bool]:
    """(band [Hz] or None, what it is, whether each variant takes its own): the band or the
    frequency the study gives for the part's FE, or each variant's own (a track's band: variant)."""
    from hem_cli.units import parse_frequency, parse_frequency_range

    if "band" in options and "at" in options:
        raise InputError(f"geometry.{part}: give band or at, not both", where=where(f"geometry.{part}"))
    if options.get("band") == "variant" and part == "inertia_track":
        return None, "", True
    if "band" in options:
        key = f"geometry.{part}.band"
        return parse_frequency_range(str(options["band"]), where=f"{where(key)}: {key}"), "the study's band", False
    if "at" in options:
        key = f"geometry.{part}.at"
        f = parse_frequency(options["at"], where=f"{where(key)}: {key}")
        return (f, f), "the study's frequency", False
    return None, "", False


def _stroke(part: str, options: dict, where) -> float:
    """The stroke [m] of the part's FE: the study's (positive), else the default."""
    from hem_cli.study.geometry import DEFAULT_STROKE
    from hem_cli.units import parse_quantity

    if "stroke" not in options:
        return DEFAULT_STROKE
    key = f"geometry.{part}.stroke"
    stroke = parse_quantity(options["stroke"], "m", where=f"{where(key)}: {key}")
    if not stroke > 0:
        raise InputError(f"geometry.{part}.stroke: must be positive", where=where(key))
    return stroke


def _check_not_a_parameter_too(part: str, variables, where) -> None:
    """No variable is a parameter key that the part's drawing sets."""
    from hem_cli.study.geometry import KEYS

    for v in variables:
        if v.kind == "parameter" and v.name in KEYS[part]:
            raise InputError(f"variables.{v.name}: also set by the {part} drawing's variables", where=where(
                f"variables.{v.name}"), hint="vary either the parameter or the drawing, not both")


def read_spring(raw, variables, base, folder: Path, where):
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
    source = relative_path(folder, raw)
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
                             where=where(f"variables.{name}"), hint=key_hint(name, known))
    return calibrated_spring(source, names, base, where=where("geometry.spring"))
