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
    for column in ("amplitude [mm]", "n", "Kd error mean", "Kd error max", "loss angle error mean", "max"):
        table.add_column(column, justify="right")
    for e in errors:
        table.add_row(f"{e.amplitude * 1e3:g}", str(e.n), f"{100 * e.kd_rel_mean:.2f}%", f"{100 * e.kd_rel_max:.2f}%",
                      f"{e.phase_abs_mean:.2f} deg", f"{e.phase_abs_max:.2f} deg")
    return table
