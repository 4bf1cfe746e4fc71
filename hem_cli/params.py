"""The parameter set: one YAML file per mount (DESIGN section 2). Load, validate, merge, dump.

Files store canonical SI as `{value, unit}` entries; the loader accepts any pint unit and the string
form `"1.6e5 mm^5/N"`, and converts. Key paths are fixed (other tools read them); unknown keys are
errors with a "did you mean" hint; a wrong dimension names the key, the unit and the dimension
expected. Every computed value points (`provenance: ID`) to a record under `provenance:` that says
which command made it from which inputs (sha256), by which method, with what fit quality.

A command calls `merge` with its results and one provenance record, then `write_params`, which
writes through `atomic_write.write_atomic`: the file is written to a temporary file beside the
target and renamed, so a failed run leaves the old file byte-identical (also when the input and
output are the same file).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Mapping

from hem_cli import __version__
from hem_cli.atomic_write import output_target, write_atomic  # noqa: F401 (re-exported)
from hem_cli.core.parameters import PARAMETERS, RUBBER_FORMS
from hem_cli.errors import InputError
from hem_cli.suggest import closest, suggestion
from hem_cli.units import DIMENSIONLESS, to_si
from hem_cli.yamlio import check_schema, key_lines, read_mapping, read_text, read_yaml  # noqa: F401 (re-exported)

SCHEMA = "hem.params/1"

# Dotted key -> canonical SI unit, in the order the file is written (core.parameters is the table).
# decoupler.E depends on contact.
QUANTITY_KEYS: dict[str, str] = {p.key: p.unit for p in PARAMETERS}
LIST_KEYS = frozenset(p.key for p in PARAMETERS if p.is_list)
SUBSECTIONS = frozenset(k.rsplit(".", 1)[0] for k in QUANTITY_KEYS if k.count(".") >= 2)  # rubber.ogden, ...
E_UNIT = {"stop": "Pa", "resistance": "N*s/m^5", "spring": "Pa"}
DEFAULT_CONTACT = "stop"  # a decoupler section that names no contact law (nor E, gamma) gets it
# Dotted key -> allowed values (None: any text).
TEXT_KEYS: dict[str, tuple[str, ...] | None] = {
    "mount.name": None,
    "mount.description": None,
    "rubber.ogden.convention": ("ogden", "abaqus"),
    "rubber.damping": RUBBER_FORMS,
    "decoupler.contact": ("stop", "resistance", "spring"),
    "chamber.cavitation": ("flag", "model"),
}
ENTRY_FIELDS = ("value", "unit", "stderr", "provenance", "note")
SECTION_ORDER = ("schema", "mount", "rubber", "fluid", "chamber", "inertia_track", "decoupler", "provenance")

# Which command writes a key, for "missing" messages.
PRODUCERS = {
    "rubber.ogden": "hem fit-ogden --uniaxial U.csv ... writes it",
    "rubber.Ks": "hem stiffness FD.csv writes it",
    "rubber.Kr": "hem stiffness FD.csv writes it",
    "rubber.Br": ("the rubber needs damping: hem stiffness FD.csv --loss-angle 4deg --at-frequency 10Hz writes "
                  "rubber.chain (causal), with --damping viscous rubber.Br"),
    "rubber.loss_factor": "hem stiffness FD.csv --loss-angle 4deg --damping hysteretic writes it",
    "rubber.chain": "hem stiffness FD.csv --loss-angle 4deg --at-frequency 10Hz writes it (or --dynamic DYN.csv)",
    "rubber.fractional": "set it in the parameter file (K0, K1, tau, alpha of the fractional Zener rubber)",
    "chamber.C1": "hem chamber --pv PV.csv writes it",
    "chamber.C2": "hem chamber --pv PV.csv writes it (C2 = 1000 C1 unless --lower-pv)",
    "chamber.Ap": "hem chamber --piston AP.csv writes it",
    "chamber.C1_chain": "hem chamber --pv-dynamic PV.csv writes chamber.C1_chain.k and .tau together",
    "inertia_track.Ii": "hem identify inertia-track REC.csv writes it",
    "inertia_track.Ri1": "hem identify inertia-track REC.csv writes it",
    "inertia_track.Ri2": "hem identify inertia-track REC.csv writes it",
    "decoupler.Id": "hem identify decoupler REC.csv writes it",
    "decoupler.Rd1": "hem identify decoupler REC.csv writes it",
    "decoupler.Rd2": "hem identify decoupler REC.csv writes it",
    "decoupler.Ad": "set it in the parameter file (decoupler plate area)",
    "decoupler.gap": "set it in the parameter file (half the plate's free travel)",
    "decoupler.E": "set it in the parameter file (the contact constant: the manual, Contact laws)",
    "decoupler.gamma": "set it in the parameter file (the contact exponent: the manual, Contact laws)",
}


@dataclass(frozen=True)
class Entry:
    """One value: SI `value` (float or tuple of floats) in canonical `unit`."""

    value: float | tuple[float, ...]
    unit: str
    stderr: float | tuple[float | None, ...] | None = None
    provenance: str | None = None
    note: str | None = None


@dataclass(frozen=True)
class ParameterSet:
    entries: Mapping[str, Entry] = field(default_factory=dict)
    text: Mapping[str, str] = field(default_factory=dict)
    provenance: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def value(self, key: str, default=None):
        entry = self.entries.get(key)
        return default if entry is None else entry.value

    def has(self, key: str) -> bool:
        return key in self.entries

    def require(self, key: str):
        if key not in self.entries:
            raise InputError("missing", where=key, hint=PRODUCERS.get(key, PRODUCERS.get(key.rsplit(".", 1)[0])))
        return self.entries[key].value

    @property
    def has_decoupler(self) -> bool:
        return "decoupler.contact" in self.text or any(k.startswith("decoupler.") for k in self.entries)


# ---------------------------------------------------------------- loading


def load_params(path: str | Path) -> ParameterSet:
    """Read and validate a parameter file. `-` is not handled here (see `parse_params_text`)."""
    path = str(path)
    return parse_params_text(read_text(path, "parameter set"), source=path, empty_ok=False)


def parse_params_text(text: str, *, source: str = "<stdin>", empty_ok: bool = True) -> ParameterSet:
    """A parameter set from YAML text (`yamlio.read_mapping`: strict YAML, a mapping), then
    `parse_params`. Empty text is the empty set, unless `empty_ok` is False (a file a user named)."""
    data, lines = read_mapping(text, source, "parameter set", f"with schema: {SCHEMA}", empty_ok=empty_ok)
    return parse_params(data, source=source, lines=lines)


def parse_params(data: Any, *, source: str = "<params>", lines: Mapping[str, int] | None = None) -> ParameterSet:
    """Validate a parsed YAML/JSON document into a ParameterSet (values converted to SI)."""
    lines = lines or {}

    def where(key: str) -> str:
        return f"{source}:{lines[key]}" if key in lines else source

    def fail(key: str, what: str, hint: str | None = None):
        raise InputError(f"{key}: {what}", where=where(key), hint=hint)

    if not isinstance(data, dict):
        raise InputError("a parameter set is a YAML mapping (schema: hem.params/1, mount:, rubber:, ...)", where=source)
    check_schema(data.get("schema", SCHEMA), SCHEMA, key="schema", where=where("schema"))
    raw_quantities, text, provenance = _read_sections(data, fail)
    contact = _contact_law(raw_quantities, text, fail)
    entries = {key: _parse_entry(key, raw, E_UNIT[contact] if key == "decoupler.E" else QUANTITY_KEYS[key], fail)
               for key, raw in raw_quantities.items()}
    entries = _ogden_pair(entries, text, fail)
    for key, entry in entries.items():
        if entry.provenance is not None and entry.provenance not in provenance:
            fail(key, f"provenance '{entry.provenance}' has no record under provenance:")
    return ParameterSet(entries, text, provenance)


def _read_sections(data: dict, fail) -> tuple[dict[str, Any], dict[str, str], dict[str, dict]]:
    """The document's sections in its order, unknown keys refused: (dotted key -> raw quantity entry,
    dotted key -> text value, record id -> provenance record)."""
    quantities: dict[str, Any] = {}
    text: dict[str, str] = {}
    provenance: dict[str, dict] = {}
    for section, body in data.items():
        section = str(section)
        if section == "schema":
            continue
        if section not in SECTION_ORDER:
            fail(section, "unknown key", hint=_did_you_mean(section, SECTION_ORDER))
        if section == "provenance":
            provenance = _provenance_records(body, fail)
            continue
        if not isinstance(body, dict):
            fail(section, "must be a mapping")
        _walk(section, body, quantities, text, fail)
    return quantities, text, provenance


def _provenance_records(body: Any, fail) -> dict[str, dict]:
    if not isinstance(body, dict):
        fail("provenance", "must be a mapping of record id to record")
    records = {}
    for rid, record in body.items():
        if not isinstance(record, dict):
            fail(f"provenance.{rid}", "a provenance record is a mapping (command, inputs, method, ...)")
        records[str(rid)] = _plain(record)
    return records


def _contact_law(quantities: Mapping[str, Any], text: Mapping[str, str], fail) -> str:
    """The decoupler's contact law (DEFAULT_CONTACT where none is named), checked against its
    constants: decoupler.E and gamma come with their law and together."""
    contact = text.get("decoupler.contact", DEFAULT_CONTACT)
    named = [k for k in ("decoupler.E", "decoupler.gamma") if k in quantities]
    if named and "decoupler.contact" not in text:
        fail(named[0], "says nothing without its contact law: add decoupler.contact",
             hint="contact: stop (the physical cage), resistance (the paper's Eq. 12) or spring "
                  "(the manual, Contact laws); leave out contact, E and gamma for the stop with its default constants")
    if len(named) == 1:
        missing = "decoupler.gamma" if named[0] == "decoupler.E" else "decoupler.E"
        fail(named[0], f"needs {missing} too (a contact law takes both)",
             hint="leave out both for the stop's default constants" if contact == "stop"
             else f"give {missing} for contact: {contact}")
    return contact


def _ogden_pair(entries: dict[str, Entry], text: dict[str, str], fail) -> dict[str, Entry]:
    """The entries with rubber.ogden in DESIGN's convention (Abaqus constants converted), mu and
    alpha given together and as long; `text` gets the convention (ogden) where the set has them."""
    if text.get("rubber.ogden.convention") == "abaqus":
        entries = _ogden_from_abaqus(entries, fail)
        text["rubber.ogden.convention"] = "ogden"
    if ("rubber.ogden.mu" in entries) != ("rubber.ogden.alpha" in entries):
        fail("rubber.ogden", "needs both mu and alpha")
    if "rubber.ogden.mu" in entries:
        if len(entries["rubber.ogden.mu"].value) != len(entries["rubber.ogden.alpha"].value):
            fail("rubber.ogden", "mu and alpha have different lengths")
        text.setdefault("rubber.ogden.convention", "ogden")
    return entries


def _walk(prefix: str, body: dict, quantities: dict, text: dict, fail) -> None:
    for name, value in body.items():
        key = f"{prefix}.{name}"
        if key in QUANTITY_KEYS:
            quantities[key] = value
        elif key in TEXT_KEYS:
            allowed = TEXT_KEYS[key]
            if not isinstance(value, str) or (allowed and value not in allowed):
                fail(key, f"'{value}' is not allowed", hint=f"one of: {', '.join(allowed)}" if allowed else "a text value")
            text[key] = value
        elif key in SUBSECTIONS and isinstance(value, dict):
            _walk(key, value, quantities, text, fail)
        else:
            fail(key, "unknown key", hint=_did_you_mean(key, list(QUANTITY_KEYS) + list(TEXT_KEYS)))


def _did_you_mean(key: str, valid) -> str:
    leaf = key.rsplit(".", 1)[-1]
    # a known leaf under the wrong section first (C1 under rubber -> chamber.C1), then spelling
    moved = [v for v in valid if v.rsplit(".", 1)[-1] == leaf and v != key]
    siblings = [v for v in valid if v.rsplit(".", 1)[0] == key.rsplit(".", 1)[0]]
    close = moved[0] if moved else closest(key, valid, cutoff=0.6) or closest(key, siblings, cutoff=0.3)
    return suggestion(close) or "the manual's The chain names the sections and their keys"


def _parse_entry(key: str, raw: Any, unit: str, fail) -> Entry:
    """One quantity entry (a mapping of ENTRY_FIELDS, a bare number or list, or a string with its
    unit) as an Entry in SI `unit`."""
    raw = _entry_mapping(key, raw, fail)
    value, given_unit = _value_and_unit(key, raw["value"], raw.get("unit"), fail)
    is_list = key in LIST_KEYS
    values = _numbers(key, value, is_list, fail)
    given_unit = _unit_or_zero(key, given_unit, unit, values, raw.get("stderr"), fail)
    try:
        si = [to_si(v, given_unit, unit) for v in values]
    except InputError as exc:
        fail(key, exc.what, exc.hint)
    if not all(math.isfinite(v) for v in si):
        fail(key, f"{value} {given_unit} is out of range in {unit}")
    stderr = _stderr(key, raw.get("stderr"), len(values) if is_list else None, given_unit, unit, fail)
    provenance = raw.get("provenance")
    note = raw.get("note")
    return Entry(
        value=tuple(si) if is_list else si[0],
        unit=unit,
        stderr=stderr,
        provenance=None if provenance is None else str(provenance),
        note=None if note is None else str(note),
    )


def _entry_mapping(key: str, raw: Any, fail) -> dict:
    """The entry as its mapping (a bare number, list or string is its value), its fields checked."""
    if isinstance(raw, str) or (isinstance(raw, (int, float, list)) and not isinstance(raw, bool)):
        raw = {"value": raw}
    if not isinstance(raw, dict):
        fail(key, "must be {value: ..., unit: ...} or a string like '1.6e5 mm^5/N'")
    for name in raw:
        if name not in ENTRY_FIELDS:
            fail(f"{key}.{name}", "unknown key", hint=_did_you_mean(str(name), ENTRY_FIELDS))
    if "value" not in raw:
        fail(key, "has no value")
    return raw


def _value_and_unit(key: str, value: Any, given_unit: Any, fail) -> tuple[Any, Any]:
    """(value, unit) of an entry: a string value `"1.6e5 mm^5/N"` split into its number and its
    unit (a unit in both places refused); any other value as it is, with `unit:`."""
    if not isinstance(value, str):
        return value, given_unit
    m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*", value)
    number, text_unit = (m.group(1), m.group(2)) if m else (value, "")
    if given_unit is not None and text_unit:
        if not re.match(r"[^\W\d_]|%", text_unit) or re.fullmatch(r"\s*[-+]?0[xob][0-9a-f_]+\s*", value, re.I):
            fail(key, f"'{value}' is not a number")  # '6:46:00', '0x10': YAML 1.1 numbers, text in 1.2
        fail(key, "has a unit both in the value and in unit:")
    return _number(key, number, fail), text_unit.strip() or given_unit


def _numbers(key: str, value: Any, is_list: bool, fail) -> list[float]:
    """The entry's numbers: a non-empty list for a list key, else one number."""
    if is_list:
        if not isinstance(value, list) or not value:
            fail(key, "must be a non-empty list of numbers")
        return [_number(key, v, fail) for v in value]
    if isinstance(value, list):
        fail(key, "must be a single number, not a list")
    return [_number(key, value, fail)]


def _unit_or_zero(key: str, given_unit: Any, unit: str, values: list[float], stderr: Any, fail) -> str:
    """The entry's unit as text. Units are never guessed: an entry without one is refused, unless
    its unit is dimensionless or it is zero (with a zero or no stderr), which is zero in every unit."""
    if given_unit is None:
        if unit != DIMENSIONLESS and (any(v != 0 for v in values) or stderr not in (None, 0)):
            fail(key, "has no unit", hint=f"write e.g. {{value: {values[0]}, unit: {unit}}}")
        given_unit = unit
    return str(given_unit)


def _stderr(key: str, stderr: Any, length: int | None, given_unit: str, unit: str, fail):
    """The entry's stderr in SI `unit`: None, one number, or (`length` not None, a list key) a list
    as long as the value, None where a value has none."""
    if stderr is None:
        return None
    if length is None:
        return to_si(_number(key, stderr, fail), given_unit, unit)
    if not isinstance(stderr, list) or len(stderr) != length:
        fail(f"{key}.stderr", "must be a list as long as value")
    return tuple(None if s is None else to_si(_number(key, s, fail), given_unit, unit) for s in stderr)


def _number(key: str, value: Any, fail) -> float:
    if isinstance(value, bool):
        fail(key, f"'{value}' is not a number")
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        fail(key, f"'{value}' is not a number")
    if not math.isfinite(number):
        fail(key, f"'{value}' is not a finite number")
    return number


def _ogden_from_abaqus(entries: dict, fail) -> dict:
    """Abaqus/felupe constants mu_i (W = sum 2 mu_i/alpha_i^2 (...)) -> DESIGN's mu_n = 2 mu_i / alpha_i."""
    if "rubber.ogden.mu" not in entries or "rubber.ogden.alpha" not in entries:
        fail("rubber.ogden", "needs both mu and alpha")
    mu, alpha = entries["rubber.ogden.mu"], entries["rubber.ogden.alpha"]
    if len(mu.value) != len(alpha.value):
        fail("rubber.ogden", "mu and alpha have different lengths")
    converted = tuple(2.0 * m / a for m, a in zip(mu.value, alpha.value))
    stderr = None
    if mu.stderr is not None:
        stderr = tuple(None if s is None else abs(2.0 * s / a) for s, a in zip(mu.stderr, alpha.value))
    return {**entries, "rubber.ogden.mu": replace(mu, value=converted, stderr=stderr)}


def _plain(value: Any) -> Any:
    """numpy scalars and tuples -> plain Python (YAML and JSON refuse numpy types)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and callable(value.item):
        return value.item()
    return value


# ---------------------------------------------------------------- merging


def file_record(path: str | Path) -> dict:
    """{path, sha256} of an input file, for a provenance record."""
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return {"path": str(path), "sha256": digest}


def provenance_record(command: str, *, inputs=(), method: str, quality: Mapping | None = None,
                      warnings=(), **extra) -> dict:
    """A provenance record: command line, hem version, inputs (with sha256), method, quality."""
    record = {"command": command, "hem_version": __version__, "inputs": [dict(i) for i in inputs], "method": method}
    if quality:
        record["quality"] = _plain(dict(quality))
    if warnings:
        record["warnings"] = [str(w) for w in warnings]
    record.update(_plain(extra))
    return record


def merge(pset: ParameterSet, updates: Mapping[str, Entry], *, record: Mapping | None = None,
          record_prefix: str | None = None, text: Mapping[str, str] | None = None,
          remove: Iterable[str] = ()) -> ParameterSet:
    """A new set with `updates` (and `text`) replacing what `pset` had, the keys in `remove`
    left out (a value this run makes meaningless, e.g. rubber.Br beside a new rubber.loss_factor);
    everything else kept.

    The new values point to one new provenance record `record_prefix-N` (N the smallest free
    number); records that no value points to any more are dropped.
    """
    gone = set(remove)
    entries = {k: v for k, v in pset.entries.items() if k not in updates and k not in gone}
    referenced = {e.provenance for e in entries.values() if e.provenance}
    provenance = {rid: r for rid, r in pset.provenance.items() if rid in referenced}
    rid = None
    if record is not None:
        prefix = record_prefix or "record"
        n = 1
        while f"{prefix}-{n}" in provenance:
            n += 1
        rid = f"{prefix}-{n}"
        provenance[rid] = _plain(dict(record))
    for key, entry in updates.items():
        if key not in QUANTITY_KEYS:
            raise KeyError(f"not a parameter key: {key}")
        entries[key] = replace(entry, provenance=rid) if rid else entry
    new_text = {**pset.text, **(text or {})}
    return ParameterSet(entries, new_text, provenance)


def entry(value, key: str, *, stderr=None, note: str | None = None) -> Entry:
    """An Entry for `key` with its canonical unit (the value already SI)."""
    value = tuple(float(v) for v in value) if key in LIST_KEYS else float(value)
    if stderr is not None:
        stderr = tuple(None if s is None else float(s) for s in stderr) if key in LIST_KEYS else float(stderr)
    return Entry(value=value, unit=QUANTITY_KEYS[key], stderr=stderr, note=note)


# ---------------------------------------------------------------- dumping


def to_document(pset: ParameterSet) -> dict:
    """The parameter set as plain nested dicts, in the file's order (for YAML and JSON)."""
    doc: dict[str, Any] = {"schema": SCHEMA}
    nested: dict[str, dict] = {}

    def put(key: str, value: Any) -> None:
        parts = key.split(".")
        node = nested.setdefault(parts[0], {})
        for part in parts[1:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value

    contact = pset.text.get("decoupler.contact", DEFAULT_CONTACT)
    for key in TEXT_KEYS:
        if key in pset.text and key != "decoupler.contact" and key != "rubber.ogden.convention":
            put(key, pset.text[key])
    if "rubber.ogden.mu" in pset.entries:
        put("rubber.ogden.convention", "ogden")
    for key in QUANTITY_KEYS:
        if key in pset.entries:
            e = pset.entries[key]
            unit = E_UNIT[contact] if key == "decoupler.E" else e.unit
            item: dict[str, Any] = {"value": list(e.value) if isinstance(e.value, tuple) else e.value, "unit": unit}
            if e.stderr is not None:
                item["stderr"] = list(e.stderr) if isinstance(e.stderr, tuple) else e.stderr
            if e.provenance:
                item["provenance"] = e.provenance
            if e.note:
                item["note"] = e.note
            put(key, _Flow(item))
    if "decoupler.contact" in pset.text or pset.has_decoupler:
        put("decoupler.contact", contact)
    for section in SECTION_ORDER[1:-1]:
        if section in nested:
            doc[section] = nested[section]
    if pset.provenance:
        doc["provenance"] = {rid: dict(r) for rid, r in sorted(pset.provenance.items())}
    return doc


class _Flow(dict):
    """A mapping written in YAML flow style: `{value: 1.6e-10, unit: m^5/N}`."""


def dump_params(pset: ParameterSet, *, header: str | None = None) -> str:
    """YAML text of the set; load_params(dump_params(s)) == s."""
    import yaml

    from hem_cli.yamlio import safe_dumper

    class Dumper(safe_dumper()):
        pass

    def flow_dict(dumper, data):
        return dumper.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=True)

    def flow_list(dumper, data):
        flow = all(not isinstance(v, (dict, list)) for v in data)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)

    Dumper.add_representer(_Flow, flow_dict)
    Dumper.add_representer(list, flow_list)
    body = yaml.dump(to_document(pset), Dumper=Dumper, sort_keys=False, width=120, allow_unicode=True)
    head = f"# {header}\n" if header else f"# hem {__version__} parameter set (values in SI; see provenance)\n"
    return head + body


def write_params(pset: ParameterSet, path: str | Path) -> None:
    """Write the set to `path` as hem.params/1 YAML (or JSON for a .json path), atomically: the
    file `hem` commands write with -o (load_params reads it back equal)."""
    write_atomic(path, dump_json(pset) if str(path).endswith(".json") else dump_params(pset))


def dump_json(pset: ParameterSet) -> str:
    return json.dumps(to_document(pset), indent=2) + "\n"


# ---------------------------------------------------------------- to the LP model


def rubber_damping(pset: ParameterSet) -> str:
    """The set's rubber damping form (core.parameters.RUBBER_FORMS): rubber.damping where given, else
    the form whose keys the set has (chain, fractional, hysteretic rubber.loss_factor, else viscous).
    InputError where the set holds the keys of two forms (a hysteretic loss factor beside a Br is
    read as hysteretic, as it always was) or rubber.damping names a form whose keys it lacks."""
    def holds(prefix):  # rubber.chain.frequency is the fractional form's reference frequency too
        return any(k.startswith(prefix) and k != "rubber.chain.frequency" for k in pset.entries)

    named = pset.text.get("rubber.damping")
    present = [f for f, prefix in (("chain", "rubber.chain."), ("fractional", "rubber.fractional."),
                                   ("hysteretic", "rubber.loss_factor")) if holds(prefix)]
    if len(present) > 1:
        raise InputError(f"the set holds the keys of two rubber forms ({' and '.join(present)}); a set holds one",
                         where="rubber", hint="hem params convert SET.yaml --rubber chain -o NEW.yaml writes one")
    inferred = present[0] if present else "viscous"
    if named is None:
        return inferred
    if named != inferred and not (named == "viscous" and not present):
        need = {"chain": "rubber.chain", "fractional": "rubber.fractional", "hysteretic": "rubber.loss_factor",
                "viscous": "rubber.Br"}[named]
        raise InputError(f"says {named}, but the set has no {need}" + (f" (it has {inferred}'s keys)" if present else ""),
                         where="rubber.damping", hint=PRODUCERS.get(need))
    return named


def rubber_chain(pset: ParameterSet):
    """The set's rubber as a core.rubber.MaxwellChain (unscaled: as written), for a chain or a
    fractional set (its own fitted chain, `core.rubber.fit_fractional`); None for the other forms."""
    from hem_cli.core.rubber import FractionalZener, MaxwellChain, fit_fractional

    form = rubber_damping(pset)
    f_ref = pset.value("rubber.chain.frequency", 10.0)
    try:
        if form == "chain":
            k, tau = pset.require("rubber.chain.k"), pset.require("rubber.chain.tau")
            return MaxwellChain(pset.require("rubber.chain.K_inf"), k, tau, f_ref=f_ref)
        if form == "fractional":
            z = FractionalZener(*(pset.require(f"rubber.fractional.{n}") for n in ("K0", "K1", "tau", "alpha")))
            return fit_fractional(z, f_ref=f_ref).chain
    except InputError as exc:
        if exc.where:
            raise
        raise InputError(exc.what, where=f"rubber.{form}", hint=exc.hint) from None
    return None


def converted_to_chain(pset: ParameterSet, f_ref: float | None = None):
    """A hysteretic or fractional set's rubber as a Maxwell chain: (the chain, its rubber.Kr, the
    method). Hysteretic (Kr, eta): the chain of the constant loss angle atan(eta) with the set's K*
    at f_ref [Hz] (default 10 Hz) exactly, |K*| = Kr sqrt(1 + eta^2) there (`core.rubber.fit_loss_angle`;
    the hysteretic storage Kr at every frequency is not causal, the chain's rises). Fractional: its
    fitted chain (`core.rubber.fit_fractional`) scaled as the LP model scales it (`lp_params`), with
    f_ref its reference frequency (default rubber.chain.frequency, else 10 Hz). InputError for a
    viscous or chain set."""
    from hem_cli.core.rubber import fit_loss_angle

    form = rubber_damping(pset)
    if form in ("viscous", "chain"):
        raise InputError(f"the set's rubber is {form}: it has a time-domain form already", where="--rubber",
                         hint="hem params convert takes a hysteretic (rubber.loss_factor) or fractional set")
    if form == "hysteretic":
        eta, Kr = pset.require("rubber.loss_factor"), pset.require("rubber.Kr")
        f = 10.0 if f_ref is None else float(f_ref)
        Kd = Kr * math.hypot(1.0, eta)
        chain = fit_loss_angle(math.atan(eta), Kd, f).chain  # K* = Kd e^{j atan(eta)} = Kr (1 + j eta) at f
        return chain, Kd, (f"the Maxwell chain of the hysteretic rubber's constant loss angle atan({eta:.6g}) = "
                           f"{math.degrees(math.atan(eta)):.4g} deg, its K* = Kr (1 + j eta) matched at {f:g} Hz "
                           f"(|K*| = {Kd:.6g} N/m); core.rubber.fit_loss_angle")
    chain = rubber_chain(pset)
    if f_ref is not None:
        chain = replace(chain, f_ref=float(f_ref))
    Kr = pset.value("rubber.Kr")
    if Kr is not None:  # as lp_params does: the chain scaled to Kr at rubber.chain.frequency
        chain = chain.scaled(Kr / abs(rubber_chain(pset).K_ref))
    return chain, abs(chain.K_ref), ("the fractional Zener rubber's fitted chain (core.rubber.fit_fractional: "
                                     "within 0.08 % over 1-200 Hz)")


def with_rubber_chain(pset: ParameterSet, updates: Mapping[str, Entry]) -> dict:
    """`updates` plus, where they change rubber.Kr or rubber.chain.loss_angle of a chain set, the
    chain's K_inf and k as the LP model then has them (`lp_model.rubber_form`), so that the written
    chain is the model's: |K*| = Kr at its frequency (its standard errors dropped: a rescaled chain)."""
    out = dict(updates)
    if rubber_damping(pset) != "chain" or not ({"rubber.Kr", "rubber.chain.loss_angle"} & set(updates)):
        return out
    from hem_cli.core.lp_model import rubber_form

    Kr = updates["rubber.Kr"].value if "rubber.Kr" in updates else pset.require("rubber.Kr")
    phi = updates["rubber.chain.loss_angle"].value if "rubber.chain.loss_angle" in updates else \
        pset.value("rubber.chain.loss_angle")
    model = replace(lp_params(pset), Kr=Kr, loss_angle=phi)
    c = rubber_form(model)
    out["rubber.chain.K_inf"] = entry(c.K_inf, "rubber.chain.K_inf")
    out["rubber.chain.k"] = entry(c.k, "rubber.chain.k")
    return out


def lp_params(pset: ParameterSet):
    """The LP model's parameters (core.lp_model.LPParams) from a set; missing keys name their producer.

    Defaults: Ri2 = Rd2 = 0 when absent (a linear track or decoupler); Br = 0 when only a
    hysteretic rubber.loss_factor is given. The rubber's form is `rubber_damping`'s; a chain (or a
    fractional rubber's fitted chain) is scaled to |K*| = rubber.Kr at rubber.chain.frequency (Kr,
    where the set has none, is the chain's |K*| there). Without any decoupler key the model has no decoupler.
    The stop contact (the default law) takes E and gamma from `lp_model.stop_defaults` (from Ap
    and C1) where the set gives neither; the other laws need both. `chamber.cavitation: model`
    gives the model the upper chamber's gas-vapour bubble (`core.cavitation.Cavitation`: gas
    volume chamber.gas_volume, default 0.1 cm^3 at atmospheric; the vapour and static pressures
    of `cavitation_conditions`); `flag` (the default) only flags cavitation. chamber.C1_chain
    (k and tau) gives the wall its Maxwell chain (`core.wall.WallChain`).
    """
    from hem_cli.core.cavitation import DEFAULT_GAS_VOLUME, Cavitation
    from hem_cli.core.lp_model import Decoupler, LPParams, stop_defaults
    from hem_cli.core.wall import WallChain

    chain = rubber_chain(pset)
    loss_factor = pset.value("rubber.loss_factor") if chain is None else None
    br = pset.value("rubber.Br") if pset.has("rubber.Br") or loss_factor is None else 0.0
    if chain is not None:
        br = 0.0
    elif br is None:
        pset.require("rubber.Br")
    Kr = pset.require("rubber.Kr") if chain is None or pset.has("rubber.Kr") else abs(chain.K_ref)
    decoupler = None
    if pset.has_decoupler:
        contact = pset.text.get("decoupler.contact", DEFAULT_CONTACT)
        if contact == "stop" and not (pset.has("decoupler.E") or pset.has("decoupler.gamma")):
            E, gamma = stop_defaults(pset.require("chamber.Ap"), pset.require("chamber.C1"))
        else:
            E, gamma = pset.require("decoupler.E"), pset.require("decoupler.gamma")
        decoupler = Decoupler(
            Id=pset.require("decoupler.Id"), Rd1=pset.require("decoupler.Rd1"), Rd2=pset.value("decoupler.Rd2", 0.0),
            Ad=pset.require("decoupler.Ad"), gap=pset.require("decoupler.gap"), E=E, gamma=gamma, contact=contact,
        )
    wall = None
    if pset.has("chamber.C1_chain.k") or pset.has("chamber.C1_chain.tau"):
        wall = WallChain(k=pset.require("chamber.C1_chain.k"), tau=pset.require("chamber.C1_chain.tau"))
        wall.check(where="chamber.C1_chain")
    cavitation = None
    if pset.text.get("chamber.cavitation", "flag") == "model":
        p_static, vapour = cavitation_conditions(pset)
        cavitation = Cavitation(gas_volume=pset.value("chamber.gas_volume", DEFAULT_GAS_VOLUME),
                                vapour_pressure=vapour, static_pressure=p_static)
    return LPParams(
        Kr=Kr, Br=br, Ap=pset.require("chamber.Ap"), C1=pset.require("chamber.C1"),
        C2=pset.require("chamber.C2"), Ii=pset.require("inertia_track.Ii"), Ri1=pset.require("inertia_track.Ri1"),
        Ri2=pset.value("inertia_track.Ri2", 0.0), loss_factor=loss_factor, decoupler=decoupler, chain=chain,
        loss_angle=pset.value("rubber.chain.loss_angle") if chain is not None else None,
        cavitation=cavitation, wall=wall,
    )


def mount_of(pset: ParameterSet):
    """The `core.mount.Mount` of a set: its LP parameters (`lp_params`) and operating conditions
    (`cavitation_conditions`)."""
    from hem_cli.core.mount import Mount

    p_static, vapour = cavitation_conditions(pset)
    return Mount(lp_params(pset), static_pressure=p_static, vapour_pressure=vapour)


def cavitation_conditions(pset: ParameterSet) -> tuple[float, float]:
    """(p_static, vapour pressure) [Pa] for `core.cavitation`: the static pressure from mount.preload
    (0 without one; with rubber.Ks, else rubber.Kr, as the static stiffness) and fluid.vapour_pressure
    (default: water-glycol, `core.cavitation.WATER_GLYCOL_VAPOUR_PRESSURE`)."""
    from hem_cli.core.cavitation import WATER_GLYCOL_VAPOUR_PRESSURE, static_pressure

    vapour = pset.value("fluid.vapour_pressure", WATER_GLYCOL_VAPOUR_PRESSURE)
    preload = pset.value("mount.preload", 0.0)
    for key, v in (("fluid.vapour_pressure", vapour), ("mount.preload", preload)):
        if not (v >= 0 and v < float("inf")):
            raise InputError(f"must not be negative (is {v:g})", where=key,
                             hint="hem params validate lists every such value")
    if not preload:
        return 0.0, vapour
    Ks = pset.value("rubber.Ks") or pset.require("rubber.Kr")
    return static_pressure(preload, Ks, pset.require("chamber.Ap"), pset.require("chamber.C1"),
                           pset.require("chamber.C2")), vapour
