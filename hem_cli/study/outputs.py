"""The files of a finished study, made from its rows (every write atomic, params.write_atomic).
`hem study` writes them into a new staging folder and renames each into --out (cli.study._write),
so that no write goes through a link there.

- results.parquet and results.csv: one row per variant, in variant order, the same columns:
  variant, key, the inputs [SI unit], the parameters design quantities set (`set:KEY [unit]`),
  the responses [unit], status, error, the state counts and time [s]. Headers carry their unit,
  `name [unit]`, as every hem CSV does.
- curves.parquet: Kd [N/mm] and loss angle [deg] of every sweep point of every variant (long
  form: variant, sweep, frequency [Hz], amplitude [mm], K_dyn [N/mm], loss_angle [deg], converged).
- sensitivity.csv (Morris and Saltelli designs): the indices with their confidence half-widths.
- best-N.yaml: the best designs as parameter sets (hem.params/1), with a provenance record.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from hem_cli.params import write_atomic

STATUS_COLUMNS = ("status", "error")


def columns(study) -> dict[str, str]:
    """Row key -> column header (with its unit), in the results' order."""
    from hem_cli.params import QUANTITY_KEYS
    from hem_cli.study.responses import response_units
    from hem_cli.study.spring import KEYS as SPRING_KEYS
    from hem_cli.study.variant import count_names

    out = {"variant": "variant", "key": "key"}
    for v in study.variables:
        out[v.name] = f"{v.name} [{v.unit}]"
    derived = [] if study.geometry is None else list(study.geometry.parameters({}))
    derived += [] if study.spring is None else list(SPRING_KEYS)  # without an FE run
    for k in derived:
        if k not in study.names:
            out[f"set:{k}"] = f"set:{k} [{QUANTITY_KEYS[k]}]"
    out.update({k: f"{k} [{u}]" for k, u in response_units(study).items()})
    out.update({k: k for k in STATUS_COLUMNS})
    out.update({k: k for k in count_names()})
    out["time"] = "time [s]"
    return out


def results_frame(study, rows):
    """The results table (pandas DataFrame, headers with units, variant order)."""
    import pandas as pd

    heads = columns(study)
    frame = pd.DataFrame([{h: r.get(k, np.nan) for k, h in heads.items()} for r in rows], columns=list(heads.values()))
    frame["error"] = frame["error"].fillna("").astype(str)
    return frame.sort_values("variant", kind="stable").reset_index(drop=True)


def curves_frame(study, rows):
    """Kd and loss angle over every sweep point of every variant (module docstring)."""
    import pandas as pd

    parts = []
    for r in rows:
        if not r.get("curves"):
            continue
        for k, (plan, c) in enumerate(zip(study.sweeps, r["curves"]), start=1):
            n = plan.frequencies.size * plan.amplitudes.size
            parts.append(pd.DataFrame({
                "variant": np.full(n, r["variant"]), "sweep": np.full(n, k),
                "frequency [Hz]": np.tile(plan.frequencies, plan.amplitudes.size),
                "amplitude [mm]": np.repeat(plan.amplitudes * 1e3, plan.frequencies.size),
                "K_dyn [N/mm]": c["K_dyn"], "loss_angle [deg]": c["loss_angle"], "converged": c["converged"]}))
    if not parts:
        return pd.DataFrame(columns=["variant", "sweep", "frequency [Hz]", "amplitude [mm]", "K_dyn [N/mm]",
                                     "loss_angle [deg]", "converged"])
    return pd.concat(parts, ignore_index=True).sort_values(["variant", "sweep"], kind="stable").reset_index(drop=True)


def parquet_bytes(frame) -> bytes:
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False, engine="pyarrow")
    return buffer.getvalue()


def csv_text(frame) -> str:
    return frame.to_csv(index=False, float_format="%.10g", lineterminator="\n")


def sensitivity_frame(study, indices):
    """One row per (response, variable) with the indices and their 95 % half-widths."""
    import pandas as pd

    rows = []
    for name, ix in indices.items():
        if "skipped" in ix:
            continue
        for j, variable in enumerate(study.names):
            rows.append({"response": name, "variable": variable,
                         **{k: float(v[j]) for k, v in ix.items() if k != "dropped"},
                         "blocks_dropped": ix["dropped"]})
    return pd.DataFrame(rows)


def best_set(study, row, command: str):
    """The parameter set of a best design, with a provenance record naming the study and variant."""
    from hem_cli.params import provenance_record
    from hem_cli.study.variant import variant_set

    values = [row[v.name] for v in study.variables]
    inputs = [{"path": study.source}] + ([{"path": study.base_source}] if study.base_source else [])
    record = provenance_record(command, inputs=inputs, method=f"design study ({study.design.method}), variant "
                               f"{row['variant']}: " + ", ".join(f"{v.name} = {row[v.name]:.6g} {v.unit}"
                                                                   for v in study.variables))
    return variant_set(study, values, record)


def write_tables(result, folder) -> list[str]:
    """results.parquet, results.csv, curves.parquet and (sensitivity designs) sensitivity.csv;
    the names written."""
    folder = Path(folder)
    frame = results_frame(result.study, result.rows)
    write_atomic(folder / "results.parquet", parquet_bytes(frame))
    write_atomic(folder / "results.csv", csv_text(frame))
    write_atomic(folder / "curves.parquet", parquet_bytes(curves_frame(result.study, result.rows)))
    names = ["results.parquet", "results.csv", "curves.parquet"]
    if result.indices:
        write_atomic(folder / "sensitivity.csv", csv_text(sensitivity_frame(result.study, result.indices)))
        names.append("sensitivity.csv")
    return names


def write_best(result, folder, command: str) -> list[str]:
    """best-N.yaml for each best design; the names written."""
    from hem_cli.params import dump_params

    by_variant = {r["variant"]: r for r in result.rows}
    names = []
    for n, variant in enumerate(result.best, start=1):
        pset = best_set(result.study, by_variant[variant], command)
        name = f"best-{n}.yaml"
        write_atomic(Path(folder) / name, dump_params(pset, header=f"hem study: variant {variant} of {result.study.source}"))
        names.append(name)
    return names
