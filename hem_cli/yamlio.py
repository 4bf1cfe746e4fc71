"""Reading hem's YAML files (parameter sets, specs, pipeline configs, spring geometries), strictly.

Every YAML file a user hands to hem goes through here, so the same input is refused the same way
everywhere, with exit 3 and the file (and line) named:
- the file: a directory, a missing or unreadable file, one over MAX_BYTES, a binary file, or text
  that is not UTF-8 (latin-1, UTF-16) is refused before parsing (`read_text`);
- the YAML: syntax errors; duplicate keys in a mapping (YAML says they are an error; PyYAML keeps the
  last one silently); anchors and aliases (`&a`, `*a`, and `<<` merge keys), which hem's files
  never need and which let a few lines expand into gigabytes (an alias bomb); tags other than the
  plain ones (SafeLoader: no `!!python/...`);
- the document: `read_mapping` also wants a non-empty mapping at the top, and `check_schema` a
  schema this version reads, listing the ones it knows.
`read_yaml` returns the data and the 1-based line of every dotted key, for `file:line` in messages.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from hem_cli.errors import InputError

# A parameter set, spec or config is a few kB (the example mount's set: 10 kB). PyYAML's pure-Python
# loader takes about 0.4 GB and 13 s on the densest 1 MiB document (a list of 500k numbers), so this
# cap bounds memory and time, not use.
MAX_BYTES = 2**20
# Every schema this version reads, and what a file of it is.
SCHEMAS = {"hem.params/1": "parameter set", "hem.spec/1": "spec", "hem.pipeline/1": "pipeline config",
           "hem.spring/1": "spring geometry", "hem.study/1": "study",
           "hem.track/1": "track drawing", "hem.decoupler/1": "decoupler drawing"}


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of the file a user named as a `what` ("parameter set", "spec", ...).
    Other OSErrors (permission denied, I/O) propagate: the CLI maps them to exit 3 in one place."""
    from hem_cli.files import regular_file

    where = str(path)
    regular_file(path, what)  # a FIFO without a writer would block the open below forever
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except FileNotFoundError:  # removed since the check
        raise InputError(f"{what} not found", where=where) from None
    if len(raw) > MAX_BYTES:
        raise _too_large(where, what)
    return decode(raw, where, what)


def _too_large(where: str, what: str) -> InputError:
    return InputError(f"is larger than {MAX_BYTES // 2**20} MiB: not a {what}", where=where,
                      hint=f"a {what} is a small YAML text file")


def decode(raw: bytes, where: str, what: str) -> str:
    """UTF-8 text from bytes; binary data and other encodings are refused, naming the line."""
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise InputError("is UTF-16 text; hem reads UTF-8", where=where, hint="save the file as UTF-8")
    if b"\x00" in raw:
        raise InputError(f"is a binary file, not a {what}", where=where)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise InputError(f"is not UTF-8 text (byte 0x{raw[exc.start]:02x}; latin-1?)", where=f"{where}:{line}",
                         hint="save the file as UTF-8") from None


# The YAML 1.2 core schema's plain scalars (https://yaml.org/spec/1.2.2/#1032-tag-resolution), in
# place of PyYAML's YAML 1.1 ones: there `1:50` is the sexagesimal 110, `6:46:00` 24360, `010` the
# octal 8, `0x10` 16, `1_000` 1000, `yes`/`no`/`on`/`off` booleans and `2026-01-01` a date. Here those
# are text (the range `1:50` goes to the range parser; `yes` is not a boolean, a date not a date),
# and `0x10`/`0o17` are text too (not numbers: hem's values are decimal); `1e5` is a float.
_CORE_SCALARS = (
    ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", "tTfF"),
    ("tag:yaml.org,2002:int", r"^[-+]?[0-9]+$", "-+0123456789"),
    ("tag:yaml.org,2002:float", r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
                                r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$", "-+.0123456789"),
    ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    ("tag:yaml.org,2002:merge", r"^(?:<<)$", "<"),  # only so that a merge key is refused by name
)


@lru_cache(maxsize=1)
def _strict_loader():
    """A SafeLoader class on the YAML 1.2 core schema (`_CORE_SCALARS`) that refuses anchors,
    aliases, merge keys and duplicate keys."""
    import re

    import yaml

    class StrictLoader(yaml.SafeLoader):
        paths: dict[int, str] = {}  # id(mapping node) -> its dotted path + ".", for messages
        yaml_implicit_resolvers: dict = {}

        def construct_yaml_int(self, node):
            return int(self.construct_scalar(node), 10)  # '010' is ten (1.1: octal eight)

        def compose_node(self, parent, index):
            event = self.peek_event()
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
                raise _Refused("YAML anchors and aliases (&name, *name) are not allowed", event.start_mark,
                               "write each value out in full")
            return super().compose_node(parent, index)

        def construct_mapping(self, node, deep=False):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    raise _Refused("YAML merge keys (<<) are not allowed", key_node.start_mark,
                                   "write each key out in full")
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: the base class refuses it
                    continue
                if first is not None:
                    path = f"{self.paths.get(id(node), '')}{key}"
                    raise _Refused(f"duplicate key '{path}' (first at line {first})", key_node.start_mark,
                                   "each key may appear once in a mapping; remove one")
                seen[key] = key_node.start_mark.line + 1
            return super().construct_mapping(node, deep)

    for tag, pattern, first in _CORE_SCALARS:
        StrictLoader.add_implicit_resolver(tag, re.compile(pattern), list(first))
    StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)
    return StrictLoader


def safe_dumper():
    """A SafeDumper class that quotes every string either YAML 1.1 or the 1.2 core schema would
    read as something else ('1:50', 'yes' for 1.1; '1e5' for 1.2), so that hem's own files read
    back the same in hem (`read_yaml`) and in other YAML tools."""
    import re

    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    for tag, pattern, first in _CORE_SCALARS:
        Dumper.add_implicit_resolver(tag, re.compile(pattern), list(first))
    return Dumper


class _Refused(Exception):
    def __init__(self, what: str, mark, hint: str):
        super().__init__(what)
        self.what, self.mark, self.hint = what, mark, hint


def read_yaml(text: str, source: str) -> tuple[Any, dict[str, int]]:
    """Parsed YAML and the line of each dotted key; every problem is an InputError naming file:line."""
    import yaml

    if len(text) > MAX_BYTES:
        raise _too_large(source, "YAML document")
    loader, lines, paths = None, {}, {}
    try:
        loader = _strict_loader()(text)
        root = loader.get_single_node()
        if root is not None:
            _index(root, "", lines, paths)
        loader.paths = paths
        data = loader.construct_document(root) if root is not None else None
    except _Refused as exc:
        raise InputError(exc.what, where=f"{source}:{exc.mark.line + 1}", hint=exc.hint) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f":{mark.line + 1}" if mark is not None else ""
        raise InputError(f"YAML syntax error: {exc.problem or exc.context}", where=f"{source}{line}") from None
    except yaml.reader.ReaderError as exc:
        line = text[:exc.position].count("\n") + 1
        raise InputError(f"character #x{exc.character:04x} is not allowed in YAML", where=f"{source}:{line}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"YAML error: {' '.join(str(exc).split())}", where=source) from None
    except RecursionError:
        raise InputError("YAML nested too deeply", where=source) from None
    except (ValueError, TypeError, OverflowError) as exc:
        # PyYAML's constructors raise these on some malformed scalars (dates, huge ints)
        raise InputError(f"YAML value error: {' '.join(str(exc).split())}", where=source) from None
    finally:
        if loader is not None:
            loader.dispose()
    return data, lines


def _index(node, prefix: str, lines: dict[str, int], paths: dict[int, str]) -> None:
    """Walk the node tree: lines[dotted key] = 1-based line ('targets.kd.min'; list items as
    'steps[1]', their keys 'steps[1].stiffness'), paths[id(mapping node)] = its prefix ('targets.kd.')."""
    import yaml

    if isinstance(node, yaml.MappingNode):
        paths[id(node)] = prefix
        for key_node, value_node in node.value:
            key = f"{prefix}{key_node.value}" if isinstance(key_node, yaml.ScalarNode) else f"{prefix}?"
            lines.setdefault(key, key_node.start_mark.line + 1)
            _index(value_node, key + ".", lines, paths)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value, start=1):
            key = f"{prefix[:-1]}[{i}]" if prefix else f"[{i}]"
            lines.setdefault(key, item.start_mark.line + 1)
            _index(item, key + ".", lines, paths)


def key_lines(node, prefix: str = "") -> dict[str, int]:
    """Dotted key -> 1-based line in the YAML text, from the composed node tree."""
    lines: dict[str, int] = {}
    _index(node, prefix, lines, {})
    return lines


def read_mapping(text: str, source: str, what: str, example: str, *, empty_ok: bool = False) -> tuple[dict, dict[str, int]]:
    """`read_yaml` for a document that must be a mapping; `example` shows how one starts. An empty
    document (nothing but comments) is refused, or with `empty_ok` read as an empty mapping."""
    data, lines = read_yaml(text, source)
    if data is None and empty_ok:
        return {}, {}
    if data is None:
        raise InputError(f"is empty: no {what} in it", where=source, hint=f"a {what} starts {example}")
    if not isinstance(data, dict):
        kind = "a list" if isinstance(data, list) else f"the {type(data).__name__} {str(data)[:40]!r}"
        raise InputError(f"is not a {what}: its top level is {kind}, not a YAML mapping", where=source,
                         hint=f"a {what} starts {example}")
    return data, lines


def check_schema(value: Any, expected: str, *, key: str, where: str) -> None:
    """Refuse (naming `key` at `where`) a schema this version does not read, or a file of another kind."""
    if value == expected:
        return
    what = SCHEMAS[expected]
    other = SCHEMAS.get(value) if isinstance(value, str) else None
    if other is not None:
        raise InputError(f"{key}: '{value}' is a {other}, not a {what}", where=where,
                         hint=f"a {what} has {key}: {expected}")
    known = ", ".join(f"{s} ({k})" for s, k in SCHEMAS.items())
    raise InputError(f"{key}: '{value}' is not a schema this version reads", where=where,
                     hint=f"a {what} has {key}: {expected}; known schemas: {known}")
