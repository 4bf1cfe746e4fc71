"""report.md of a study: what ran, what moved the responses, and the best designs as parameter
sets with the commands that reproduce each (`hem sweep` of the pipeline's sweeps, `hem check`)."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np


def _number(x, digits: int = 4) -> str:
    return "—" if x is None or x != x else f"{x:.{digits}g}"


def reproduce(study, best_file: str, stem: str) -> list[str]:
    """The commands that reproduce a best design's sweeps (into STEM-sweep-K.csv in the working
    folder: the study's folder holds only what a study writes) and check its targets."""
    lines, csvs = [], []
    for k, plan in enumerate(study.sweeps, start=1):
        csv = f"{stem}-sweep-{k}.csv"
        csvs.append(csv)
        lines.append(shlex.join(["hem", "sweep", best_file, *plan.argv, "-o", csv]))
    if study.spec and study.spec_source and Path(study.spec_source).is_file():
        params = ["--params", best_file] if any(t.quantity == "dynamic_ratio" for t in study.spec) else []
        lines.append(shlex.join(["hem", "check", *csvs, "--spec", study.spec_source, *params]))
    return lines


def ranking(study, indices, name: str) -> list[tuple[str, float, float]]:
    """(variable, index, half-width) by decreasing total index ST (Sobol') or mu* (Morris)."""
    ix = indices.get(name) or {}
    if "skipped" in ix or not ix:
        return []
    key = "ST" if "ST" in ix else "mu_star"
    conf = ix[key + "_conf"]
    order = np.argsort(-ix[key], kind="stable")
    return [(study.names[j], float(ix[key][j]), float(conf[j])) for j in order]


def write_report(result, folder, best_files: list[str], plots: list[str], command: str, shown=None) -> None:
    """report.md into `folder`; it names the files as in `shown` (default `folder`), where they will be."""
    from hem_cli.params import write_atomic
    from hem_cli.study.responses import response_units

    units = response_units(result.study)
    out = (_summary(result, command) + _models(result) + _sensitivities(result, units)
           + _best_designs(result, units, best_files, Path(shown or folder)) + _failures(result.rows) + _plots(plots)
           + ["Files: `results.parquet` and `results.csv` (one row per variant), `curves.parquet` (Kd and loss angle "
              "of every sweep point), `journal.jsonl` (the finished rows; a re-run skips them).", ""])
    write_atomic(Path(folder) / "report.md", "\n".join(out))


def _summary(result, command: str) -> list[str]:
    """The heading and what ran: base, sweeps, design, variants by status, cavitation, executor."""
    study, rows, d = result.study, result.rows, result.study.design
    status = {s: sum(r["status"] == s for r in rows) for s in ("ok", "not-converged", "failed")}
    times = [r["time"] for r in rows if r["status"] != "failed" and r.get("time")]
    return [f"# Design study: {study.source}", "",
            f"Command: `{command}`", "",
            f"- base: `{study.base_source}`; sweeps: " + "; ".join(f"`hem sweep {' '.join(p.argv)}`" for p in study.sweeps),
            f"- design: {d.method}" + (f", n = {d.n}" if d.n else "") + f", seed {d.seed}; variables: "
            + ", ".join(f"`{v.name}` ({_describe(v)})" for v in study.variables),
            f"- variants: {len(rows)} ({status['ok']} ok, {status['not-converged']} with points not converged, "
            f"{status['failed']} failed); run now {result.ran}, found in the journal {result.reused}, "
            f"duplicates of another variant {result.duplicates} (counts with the base design)",
            f"- cavitation: {sum(1 for r in rows if r.get('n_cavitating'))} variants have sweep points where the upper "
            "chamber's absolute pressure falls below the fluid's vapour pressure (column n_cavitating; the LP model's "
            "incompressible fluid does not hold there)",
            f"- executor: {result.executor} ({result.workers} worker{'s' if result.workers > 1 else ''}); "
            f"{result.elapsed:.1f} s"
            + (f"; a variant takes {np.median(times):.3g} s (median) on one core" if times else ""),
            ""]


def _models(result) -> list[str]:
    """How the design quantities map to parameters (drawings, spring), and the base design's margin."""
    study = result.study
    out = []
    if study.geometry is not None:
        out += study.geometry.report_lines()
    if study.spring is not None:
        from hem_cli.study.spring import MESH

        out += [f"The spring geometry `{study.spring.source}` maps to parameters by FE (`hem fe`, mesh {MESH}), scaled "
                "by calibration factors against the base set (identified / FE at the base geometry): "
                + ", ".join(f"`{k}` x {f:.4g}" for k, f in study.spring.factors.items()) + ".", ""]
    if study.spec and result.base:
        out += [f"The base design's worst relative margin (min_margin) on `{study.spec_source}`: "
                f"{_number(result.base.get('min_margin'))}.", ""]
    return out


def _sensitivities(result, units: dict) -> list[str]:
    """Each response's four most influential variables (ST or mu*), or why it was not analysed."""
    if not result.indices:
        return []
    out = ["## What moves the responses", ""]
    for name in result.indices:
        ranked = ranking(result.study, result.indices, name)
        if not ranked:
            out.append(f"- `{name}`: not analysed ({result.indices[name]['skipped']})")
            continue
        kind = "ST" if "ST" in result.indices[name] else "mu*"
        dropped = result.indices[name]["dropped"]
        out.append(f"- `{name}` [{units[name]}], by {kind}: " + ", ".join(
            f"`{v}` {x:.3g} ± {c:.2g}" for v, x, c in ranked[:4])
            + (f" ({dropped} {'trajectories' if kind == 'mu*' else 'base samples'} without a value left out)"
               if dropped else ""))
    return out + [""]


def _best_designs(result, units: dict, best_files: list[str], shown: Path) -> list[str]:
    """The best designs' table (their variables, margins and objectives, the base design first) and
    the commands that reproduce each."""
    if not result.best:
        return []
    study, d = result.study, result.study.design
    by_variant = {r["variant"]: r for r in result.rows}
    out = ["## Best designs", "",
           "Ranked by " + ("the Pareto set of the objectives" if result.pareto else
                           "the objective" if d.method == "optimise" and d.objectives else
                           "the worst relative margin (min_margin: margin / |bound|, the smallest over the spec's targets)")
           + ". Each is a parameter set; the commands reproduce its sweeps and check its targets.", ""]
    heads = [v.name for v in study.variables] + [n for n in units if n.startswith("margin:") or n == "min_margin"
                                                 or n in dict(d.objectives)]
    out.append("| design | variant | " + " | ".join(f"{h} [{units.get(h) or _unit(study, h)}]" for h in heads) + " |")
    out.append("|---|---|" + "---|" * len(heads))
    if result.base:
        out.append("| base | — | " + " | ".join(_number(result.base.get(h)) for h in heads) + " |")
    for variant, file in zip(result.best, best_files):
        r = by_variant[variant]
        out.append(f"| `{file}` | {variant} | " + " | ".join(_number(r.get(h)) for h in heads) + " |")
    out.append("")
    for variant, file in zip(result.best, best_files):
        out += [f"`{file}` (variant {variant}):", "", "```sh",
                *reproduce(study, str(shown / file), f"{shown.name}-{Path(file).stem}"), "```", ""]
    return out


def _failures(rows) -> list[str]:
    """The first ten failed variants with their errors."""
    failed = [r for r in rows if r["status"] == "failed"]
    if not failed:
        return []
    return (["## Failed variants", ""] + [f"- variant {r['variant']}: {r['error']}" for r in failed[:10]]
            + ([f"- ... and {len(failed) - 10} more (results.csv, column error)"] if len(failed) > 10 else []) + [""])


def _plots(plots: list[str]) -> list[str]:
    return ["## Plots", ""] + [f"![{p}]({p})" for p in plots] + [""] if plots else []


def _unit(study, name: str) -> str:
    for v in study.variables:
        if v.name == name:
            return v.unit
    return ""


def _describe(v) -> str:
    if v.bounded:
        return f"{v.low:.4g}..{v.high:.4g} {v.unit}" + (", log" if v.distribution == "loguniform" else "")
    if v.distribution == "normal":
        return f"normal {v.mean:.4g} ± {v.sd:.2g} {v.unit}"
    return f"lognormal, median {v.mean:.4g} {v.unit}, log-sd {v.sd:.2g}"
