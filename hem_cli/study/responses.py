"""The named responses of a study variant, read off its sweeps (SweepResult, one per sweep plan).

Per sweep and amplitude A (named `@1mm`; `@1mm/s2` when two sweeps share an amplitude), over the
points that converged:
- peak_loss_angle@A [deg] and peak_frequency@A [Hz]: the largest loss angle and where it is,
  refined between grid points (core.spec.extremum, as `hem check`);
- notch_kd@A [N/mm] and notch_frequency@A [Hz]: the interior minimum of Kd (the notch below the
  inertia track's resonance), refined the same way; nan where Kd has no interior minimum;
- kd@F@A [N/mm]: Kd at each `responses.kd_at` frequency F inside the sweep, interpolated linearly
  in log frequency (as a spec's `at`).
Per design target of the spec (core.spec.evaluate on all sweeps together, as `hem check`):
- margin:NAME in the target's unit as `hem check` shows it (N/mm, deg, Hz; [-] for a relative
  tolerance), negative when missed, nan when undecided (points it reads did not converge);
- min_margin [-]: the smallest margin relative to its bound (margin / |bound|; a relative
  tolerance's margin as it is), the single objective an optimisation maximises by default.
"""

from __future__ import annotations

import numpy as np

SHOW = {"K_dyn": ("N/mm", 1e-3), "K_storage": ("N/mm", 1e-3), "K_loss": ("N/mm", 1e-3), "loss_angle": ("deg", 1.0),
        "dynamic_ratio": ("-", 1.0)}


def _labels(study) -> list[list[str]]:
    """The amplitude label of each (sweep, amplitude)."""
    seen: dict[float, int] = {}
    for s in study.sweeps:
        for a in s.amplitudes:
            seen[float(a)] = seen.get(float(a), 0) + 1
    return [[f"@{a * 1e3:g}mm" + (f"/s{k}" if seen[float(a)] > 1 else "") for a in s.amplitudes]
            for k, s in enumerate(study.sweeps, start=1)]


def response_units(study) -> dict[str, str]:
    """Response name -> unit, in the order of the results' columns."""
    out: dict[str, str] = {}
    for s, labels in zip(study.sweeps, _labels(study)):
        lo, hi = float(s.frequencies.min()), float(s.frequencies.max())
        for label in labels:
            out.update({f"peak_loss_angle{label}": "deg", f"peak_frequency{label}": "Hz",
                        f"notch_kd{label}": "N/mm", f"notch_frequency{label}": "Hz"})
            for f in study.kd_at:
                if lo <= f <= hi:
                    out[f"kd@{f:g}Hz{label}"] = "N/mm"
    for t in study.spec:
        out[f"margin:{t.name}"] = margin_unit(t)
    if study.spec:
        out["min_margin"] = "-"
    return out


def response_names(study) -> list[str]:
    return list(response_units(study))


def margin_unit(target) -> str:
    if target.margin_is_relative:
        return "-"
    return "Hz" if target.reads_frequency else SHOW[target.quantity][0]


def _extremum(f, v, ok, kind: str, interior: bool = False):
    from hem_cli.core.spec import extremum

    f, v = f[ok], v[ok]
    if f.size == 0:
        return np.nan, np.nan
    order = np.argsort(f)
    f, v = f[order], v[order]
    i = int(np.argmax(v) if kind == "max" else np.argmin(v))
    if interior and not 0 < i < f.size - 1:
        return np.nan, np.nan
    return extremum(f, v, kind)


def responses(study, results, static_stiffness: float | None) -> dict[str, float]:
    """Response name -> value (units of `response_units`) of one variant: `results` are its
    SweepResults, one per study.sweeps; static_stiffness [N/m] is the variant's rubber.Ks (for
    dynamic_ratio targets)."""
    from hem_cli.core.spec import evaluate

    out: dict[str, float] = {}
    for s, r, labels in zip(study.sweeps, results, _labels(study)):
        lo, hi = float(s.frequencies.min()), float(s.frequencies.max())
        for a, label in zip(s.amplitudes, labels):
            m = r.amplitude == a
            f, ok = r.frequency[m], np.asarray(r.converged[m], bool)
            kd, phi = r.K_dyn[m], r.loss_angle[m]
            fp, vp = _extremum(f, phi, ok, "max")
            fn, vn = _extremum(f, kd, ok, "min", interior=True)
            out.update({f"peak_loss_angle{label}": vp, f"peak_frequency{label}": fp,
                        f"notch_kd{label}": vn * 1e-3, f"notch_frequency{label}": fn})
            for fq in study.kd_at:
                if lo <= fq <= hi:
                    order = np.argsort(f)
                    k = int(np.searchsorted(f[order], fq))
                    near = order[max(k - 1, 0):k + 1]
                    value = float(np.interp(np.log(fq), np.log(f[order]), kd[order])) * 1e-3
                    out[f"kd@{fq:g}Hz{label}"] = value if ok[near].all() else np.nan
    if study.spec:
        columns = {"frequency": np.concatenate([r.frequency for r in results]),
                   "amplitude": np.concatenate([r.amplitude for r in results]),
                   "converged": np.concatenate([np.asarray(r.converged, bool) for r in results])}
        for q in ("K_dyn", "K_storage", "K_loss", "loss_angle"):
            columns[q] = np.concatenate([getattr(r, q) for r in results])
        columns["dynamic_ratio"] = columns["K_dyn"] / static_stiffness if static_stiffness else columns["K_dyn"] * np.nan
        relative = []
        for t in study.spec:
            res = evaluate(t, columns["frequency"], columns["amplitude"], columns[t.quantity], columns["converged"])
            unit = margin_unit(t)
            scale = 1.0 if unit in ("-", "Hz", "deg") else SHOW[t.quantity][1]
            out[f"margin:{t.name}"] = res.margin * scale
            relative.append(res.margin / _bound_scale(t))
        out["min_margin"] = float(np.min(relative)) if not np.isnan(relative).any() else np.nan
    return {k: float(v) for k, v in out.items()}


def _bound_scale(target) -> float:
    """|bound| of a target (margins relative to it are comparable); 1 for a relative tolerance."""
    if target.margin_is_relative:
        return 1.0
    for value in (target.target, target.min, target.max):
        if value is not None and value != 0:
            return abs(value)
    return 1.0
