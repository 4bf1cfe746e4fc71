"""Rich tables for people (stderr or a terminal); never used for machine output."""

from __future__ import annotations

from hem_cli.core.parameters import PARAMETERS

# Engineering units for display (core.parameters); files keep SI. decoupler.E: by contact law.
DISPLAY_UNITS = {p.key: p.display for p in PARAMETERS if p.display is not None}


def display_unit(key: str, pset=None) -> str:
    if key == "decoupler.E":
        from hem_cli.params import DEFAULT_CONTACT, E_UNIT

        contact = DEFAULT_CONTACT if pset is None else pset.text.get("decoupler.contact", DEFAULT_CONTACT)
        return E_UNIT[contact]
    return DISPLAY_UNITS[key]


def shown(value, unit: str, digits: int = 5) -> str:
    from hem_cli.units import from_si

    if value is None:
        return "-"
    if isinstance(value, tuple):
        return ", ".join(shown(v, unit, digits) for v in value)
    return f"{from_si(value, unit):.{digits}g}"


def params_table(pset, title: str | None = None):
    from rich.table import Table

    name = pset.text.get("mount.name")
    table = Table(title=title or (f"mount {name}" if name else "parameter set"), title_justify="left")
    for column in ("key", "value", "stderr", "unit", "source"):
        table.add_column(column, justify="right" if column in ("value", "stderr") else "left", no_wrap=column == "key")
    for key, entry in pset.entries.items():
        unit = display_unit(key, pset)
        source = entry.provenance or ""
        if entry.note:
            source = f"{source} ({entry.note})" if source else entry.note
        table.add_row(key, shown(entry.value, unit), shown(entry.stderr, unit, 2), unit, source)
    for key, text in pset.text.items():
        table.add_row(key, text, "", "", "")
    return table


def records_table(pset):
    from rich.table import Table

    table = Table(title="provenance", title_justify="left")
    table.add_column("id")
    table.add_column("command")
    table.add_column("method")
    table.add_column("inputs")
    table.add_column("quality")
    for rid, record in sorted(pset.provenance.items()):
        inputs = ", ".join(f"{i.get('path')} ({str(i.get('sha256', ''))[:8]})" for i in record.get("inputs", []))
        quality = record.get("quality", {})
        qtext = ", ".join(f"{k}={_short(v)}" for k, v in quality.items() if not isinstance(v, (dict, list)))
        table.add_row(rid, str(record.get("command", "")), str(record.get("method", "")), inputs, qtext)
    return table


def _short(value) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def errors_table(errors, title: str):
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    for column in ("amplitude", "n", "Kd error mean", "Kd error max", "loss angle error mean", "max"):
        table.add_column(column, justify="right")
    for e in errors:
        table.add_row(f"{e.amplitude * 1e3:g} mm", str(e.n), f"{100 * e.kd_rel_mean:.2f}%", f"{100 * e.kd_rel_max:.2f}%",
                      f"{e.phase_abs_mean:.2f} deg", f"{e.phase_abs_max:.2f} deg")
    return table


# The terminal table of `hem sweep`: (header with its unit, cell of a `sweep_csv.sweep_rows` row).
# The first five and the flags always show; the others join, in this order, as the width allows
# (the CSV keeps every column).
_SWEEP_ALWAYS = (("f [Hz]", lambda r: f"{r[0]:.4g}"), ("X [mm]", lambda r: f"{r[1]:.4g}"),
                 ("Kd [N/mm]", lambda r: f"{r[4]:.4g}"), ("loss angle [deg]", lambda r: f"{r[5]:.4g}"),
                 ("state", lambda r: r[10]))
_SWEEP_MORE = (("K' [N/mm]", lambda r: f"{r[2]:.4g}"), ("K'' [N/mm]", lambda r: f"{r[3]:.4g}"),
               ("P1 min [kPa]", lambda r: f"{r[13]:.4g}"), ("offset [gap]", lambda r: f"{r[8]:.3g}"),
               ("contact [-]", lambda r: f"{r[12]:.3g}"), ("residual [-]", lambda r: f"{r[7]:.3g}"),
               ("distortion [-]", lambda r: f"{r[6]:.3g}"))
_SWEEP_ORDER = ("f [Hz]", "X [mm]", "Kd [N/mm]", "loss angle [deg]", "K' [N/mm]", "K'' [N/mm]", "state",
                "offset [gap]", "contact [-]", "P1 min [kPa]", "residual [-]", "distortion [-]", "flags")


def _flags(row) -> str:
    """What a reader must not miss about a point: not converged, cavitation, an unstable centred orbit."""
    return ", ".join(word for word, on in (("NOT CONVERGED", not row[11]), ("cavitates", row[14]),
                                          ("centre unstable", row[9])) if on)


def sweep_table(rows, title: str, width: int):
    """The sweep as a rich table that fits `width` columns of text: frequency, amplitude, Kd, loss
    angle, state and flags always; K', K'', P1 min, decoupler offset, contact, residual and
    distortion as space allows. Units in the headers."""
    from rich.table import Table
    from rich.text import Text

    def columns_width(columns):  # rich's: 1 space either side and a rule between columns
        return 1 + sum(3 + max([len(h)] + [len(cell(r)) for r in rows]) for h, cell in columns)

    flags = ("flags", _flags)
    chosen = list(_SWEEP_ALWAYS)
    room = width - columns_width(chosen + [("flags", lambda r: _flags(r)[:16])])  # longer flags may wrap
    for column in _SWEEP_MORE:
        extra = columns_width([column]) - 1
        if extra <= room:
            chosen.append(column)
            room -= extra
    chosen.append(flags)
    chosen.sort(key=lambda c: _SWEEP_ORDER.index(c[0]))
    table = Table(title=title, title_justify="left")
    for header, _ in chosen:
        table.add_column(Text(header), justify="left" if header in ("state", "flags") else "right",
                         no_wrap=header != "flags")
    for row in rows:
        table.add_row(*(cell(row) for _, cell in chosen))
    return table


def output_format(fmt: str, out) -> str:
    """The format of a command's rows: `fmt` ("csv", "json", "table"), or for "auto" CSV to a
    file or a pipe and a table on a terminal."""
    import sys

    if fmt != "auto":
        return fmt
    return "csv" if (out and out != "-") or not sys.stdout.isatty() else "table"


def json_rows(columns, rows) -> str:
    """The rows as a JSON list of {column: value} (strict JSON: NaN written as null)."""
    import json

    return json.dumps([{c: None if v != v else v for c, v in zip(columns, r)} for r in rows], indent=1) + "\n"
