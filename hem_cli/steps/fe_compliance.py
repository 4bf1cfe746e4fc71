"""The fe chamber step (extra [fe]): the chamber compliance C1, C2 and the piston area Ap of the
rubber spring by FE on its geometry (felupe), evaluated as the chamber step evaluates measured P-V
and piston records (`steps.compliance`), and the wall's chain C1_chain from the set's rubber chain.

Two FE runs per mesh: the P-V run (insert held, the cavity loaded by a follower pressure
0..pressure; the volume increase of the deformed cavity wall) and the piston run (zero pressure,
the insert moved 0..stroke; the displaced volume). C1 = dV/dP (line over `window` or tangent at
`at`), Ap = plateau mean of V/x over |x| >= `min_displacement`, C2 = `c2_ratio` x C1 unless the set
has a C2 this run did not measure. With a preload (`preload`, or the set's mount.preload) both runs
start from the insert held at its static deflection under it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from hem_cli.errors import InputError
from hem_cli.steps.fe import (check_meshes, check_steps, check_stroke, convergence_quality, convergence_warnings,
                              curves_path, describe, fe_options, fe_quality, parse_mesh, plot_scale, positive_load,
                              preload_of, preload_quality, start, write_csv)
from hem_cli.steps.result import StepResult, command_text, defaults_of, finish

FLAGS = {"geometry": None, "pressure": "--pressure", "stroke": "--stroke", "pressure_steps": "--pressure-steps",
         "steps": "--steps", "mesh": "--mesh", "convergence": "--convergence", "levels": "--levels", "bulk": "--bulk",
         "order": "--order", "max_cutbacks": "--max-cutbacks", "preload": "--preload", "pv_csv": "--pv-csv",
         "piston_csv": "--piston-csv", "window": "--range", "at": "--at", "min_displacement": "--min-displacement",
         "c2_ratio": "--c2-ratio", "wall_chain": "--wall-chain", "static_wall": "--static-wall"}
WALL_KEYS = ("chamber.C1_chain.k", "chamber.C1_chain.tau")


def fe_chamber(pset=None, *, geometry: str, pressure: str = "50kPa", stroke: str = "4mm", pressure_steps: int = 5,
               steps: int = 8, mesh: str = "medium", convergence: bool = False, levels: int = 2,
               bulk: Optional[str] = None, order: int = 2, max_cutbacks: int = 6, preload: Optional[str] = None,
               pv_csv: Optional[str] = None, piston_csv: Optional[str] = None, window: Optional[str] = None,
               at: Optional[str] = None, min_displacement: str = "0mm", c2_ratio: Optional[float] = None,
               wall_chain: Optional[bool] = None, command: Optional[str] = None) -> StepResult:
    """`hem fe chamber`: C1, C2, Ap (and chamber.C1_chain) of the spring `geometry` (YAML,
    hem.spring/1) by FE with the set's rubber.ogden: the P-V run to `pressure` in `pressure_steps`
    steps, the piston run of `stroke` in `steps` steps (module docstring). mesh: coarse, medium,
    fine or an element size; convergence: a mesh study of `levels` meshes (Richardson); bulk,
    order, max_cutbacks: the FE's material and solver. wall_chain: None derives C1_chain where the
    set's rubber is a chain, True requires one, False keeps the static C1 (`wall_spectrum`).
    pv_csv, piston_csv: write the FE curves there (recorded in the provenance's data; the command
    writes them beside -o unless told where). detail: (pv, piston, c1, ap, study)."""
    values = {k: v for k, v in locals().items() if k in FLAGS}
    values.update(wall_chain=wall_chain is True, static_wall=wall_chain is False)
    command = command or command_text("fe chamber", FLAGS, values, defaults_of(fe_chamber))
    o = _options(pressure, stroke, pressure_steps, steps, mesh, bulk, order, max_cutbacks, levels, c2_ratio, window,
                 at, min_displacement)
    geom, mu, alpha, pset = start(geometry, pset, needs_cavity=True)
    check_stroke(o.stroke, stroke, geom)
    load, load_from = preload_of(preload, pset)
    spectrum, wall_note, remove = wall_spectrum(pset, wall_chain)
    from hem_cli.fe.convergence import study_meshes

    meshes = study_meshes(geom, o.mesh, levels) if convergence else [o.mesh]
    check_meshes(geom, meshes)
    sources = (pv_csv or f"{geometry} (FE P-V)", piston_csv or f"{geometry} (FE piston)")
    runs = _runs(geom, mu, alpha, meshes, o, load, sources)
    study = None
    if convergence:
        study = {"C1": convergence_quality([c.C for c in runs.c1s], runs.pvs),
                 "Ap": convergence_quality([a.Ap for a in runs.aps], runs.pistons)}
    pv, piston, c1, ap = runs.pvs[-1], runs.pistons[-1], runs.c1s[-1], runs.aps[-1]
    r = _records(pset, o, runs, c2_ratio, spectrum, wall_note, study, sources)
    if load is not None:
        r.quality["preload"] = preload_quality(load, load_from, runs.x0)
    if study:
        r.quality["convergence"] = study
    extra = _write_curves(pv, piston, geom, pv_csv, piston_csv)
    methods = [f"{describe(pv, geom)}" + (f" (preload from {load_from})" if load is not None else ""), *r.methods]

    def draw(path):
        from hem_cli.plots.chamber import plot_chamber
        from hem_cli.plots.fe import plot_deformed

        plot_deformed(pv, path, scale=plot_scale(pv, geom))
        plot_chamber(c1, pv.pressure, pv.volume, ap, piston.displacement, piston.displaced_volume, curves_path(path))

    from hem_cli.steps.compliance import summary_table

    return finish("fe chamber", pset, r.updates, command=command, inputs=[geometry], method="; ".join(methods),
                  quality=r.quality, warnings=r.warnings, table=summary_table(c1, None, ap, r.updates),
                  detail=(pv, piston, c1, ap, study), draw=draw, remove=remove, uncertainty=r.uncertainty, **extra)


@dataclass(frozen=True)
class _Options:
    """The options of fe chamber, checked and in SI (before the set is read)."""

    pressure: float
    stroke: float
    pressure_steps: int
    steps: int
    mesh: object
    fe: dict  # bulk, max_cutbacks, order: `steps.fe.fe_options`
    ratio: float
    window: object
    at: object
    min_displacement: float


def _options(pressure, stroke, pressure_steps, steps, mesh, bulk, order, max_cutbacks, levels, c2_ratio, window, at,
             min_displacement) -> _Options:
    from hem_cli.steps.compliance import DEFAULT_C2_RATIO, pressure_window
    from hem_cli.units import check_number

    p_max = positive_load(pressure, "Pa", "--pressure", "50kPa")
    x_max = positive_load(stroke, "m", "--stroke", "4mm")
    mesh_spec = parse_mesh(mesh)
    check_steps(pressure_steps, "--pressure-steps")
    check_steps(steps, "--steps")
    kwargs = fe_options(bulk, max_cutbacks, order, levels)
    if c2_ratio is not None:
        check_number(c2_ratio, where="--c2-ratio", lo=0.0, lo_open=True)
    ratio = DEFAULT_C2_RATIO if c2_ratio is None else c2_ratio
    win, at_pa, md = pressure_window(window, at, min_displacement)
    return _Options(p_max, x_max, pressure_steps, steps, mesh_spec, kwargs, ratio, win, at_pa, md)


@dataclass(frozen=True)
class _Runs:
    """The FE runs and their evaluations, one per mesh (coarse first); x0 the static deflection."""

    pvs: list
    pistons: list
    c1s: list
    aps: list
    x0: float


def _runs(geom, mu, alpha, meshes, o: _Options, load, sources) -> _Runs:
    """The P-V and piston runs on each mesh (from the static deflection under `load`, if any),
    evaluated as the chamber step evaluates records: C1 by `chamber_compliance`, Ap by `piston_area`."""
    from hem_cli.core.chamber import chamber_compliance, piston_area
    from hem_cli.fe import model as fe_model
    from hem_cli.steps.compliance import PISTON_OPTIONS

    pvs, pistons, c1s, aps, x0 = [], [], [], [], 0.0
    for m in meshes:
        if load is not None:
            x0, _ = fe_model.static_deflection(geom, mu, alpha, load, mesh=m, steps=o.steps, **o.fe)
        pv, piston = fe_model.fe_chamber(geom, mu, alpha, pressure=o.pressure, stroke=o.stroke, mesh=m,
                                         steps=o.pressure_steps, piston_steps=o.steps, preload_displacement=x0, **o.fe)
        pvs.append(pv)
        pistons.append(piston)
        c1s.append(chamber_compliance(pv.pressure, pv.volume, window=o.window, at=o.at, source=sources[0]))
        try:
            aps.append(piston_area(piston.displacement, piston.displaced_volume, min_displacement=o.min_displacement,
                                   source=sources[1]))
        except InputError as exc:
            raise exc.renamed(PISTON_OPTIONS) from None
    return _Runs(pvs, pistons, c1s, aps, x0)


@dataclass(frozen=True)
class _Records:
    updates: dict
    uncertainty: dict
    quality: dict
    warnings: list
    methods: list  # the method's lines after the FE's description


def _records(pset, o: _Options, runs: _Runs, c2_ratio, spectrum, wall_note, study, sources) -> _Records:
    """The values, their uncertainty, the quality record, the warnings and the method of a run."""
    from hem_cli.core.chamber import lower_compliance
    from hem_cli.params import entry
    from hem_cli.steps.compliance import (c2_notes, compliance_method, compliance_quality, keeps_c2,
                                          piston_quality)

    pv, piston, c1, ap = runs.pvs[-1], runs.pistons[-1], runs.c1s[-1], runs.aps[-1]
    updates = {
        "chamber.C1": entry(c1.C, "chamber.C1", stderr=c1.stderr),
        "chamber.C2": entry(lower_compliance(c1.C, o.ratio), "chamber.C2"),
        "chamber.Ap": entry(ap.Ap, "chamber.Ap", stderr=ap.stderr),
    }
    kept = keeps_c2(pset, c2_ratio)
    if kept:  # a C2 this run did not measure stays (--c2-ratio replaces it)
        del updates["chamber.C2"]
    wall = None
    if spectrum is not None:
        from hem_cli.core.wall import scaled_chain

        wall = scaled_chain(c1.C, spectrum.K_inf, spectrum.k, spectrum.tau)
        updates["chamber.C1_chain.k"] = entry(wall.k, "chamber.C1_chain.k")
        updates["chamber.C1_chain.tau"] = entry(wall.tau, "chamber.C1_chain.tau")
    disc = "; see quality.convergence" if study else "; run with --convergence"
    uncertainty = {
        "chamber.C1": "the stderr is the least-squares slope's over the FE P-V curve, not the discretisation error" + disc,
        "chamber.C2": f"C2 = {o.ratio:g} x C1 of this run (--c2-ratio), no uncertainty",
        "chamber.Ap": "the stderr is the spread of V/x over the FE piston steps, not the discretisation error" + disc,
    }
    if kept:
        del uncertainty["chamber.C2"]
    if wall is not None:
        uncertainty["chamber.C1_chain"] = "the rubber chain's spectrum scaled to this run's C1: no uncertainty of its own"
    quality = {
        "r2": c1.r2, "nonlinearity": c1.nonlinearity,
        "C1": compliance_quality(c1, sources[0]),
        "C2": {"kept": "from the input set"} if kept else {"ratio": o.ratio, "C1": c1.C},
        "Ap": {**piston_quality(ap, sources[1]), "force_route": force_route(pv)},
        "fe": {"pv": fe_quality(pv), "piston": fe_quality(piston)},
    }
    warnings = list(pv.warnings) + list(piston.warnings) + list(c1.warnings) + list(ap.warnings)
    warnings += c2_notes(pset, c2_ratio, not kept)
    if wall is None and wall_note:
        warnings.append(wall_note)
    warnings += convergence_warnings(study) if study else []
    methods = [f"P-V run 0..{o.pressure * 1e-3:.6g} kPa in {o.pressure_steps} steps, insert held; C1 "
               + compliance_method(c1, None),
               f"piston run 0..{o.stroke * 1e3:.6g} mm in {o.steps} steps at zero pressure; Ap = mean of V_r/x_r over "
               f"|x_r| >= {ap.min_displacement * 1e3:.6g} mm",
               "C2 of the input set kept" if kept else f"C2 = {o.ratio:g} x C1 of this run"]
    if wall is not None:
        methods.append(wall_note)
    return _Records(updates, uncertainty, quality, warnings, methods)


def _write_curves(pv, piston, geom, pv_path, ap_path) -> dict:
    """The FE curves to their CSVs (where given); the provenance's data records of them."""
    from hem_cli.params import file_record

    if pv_path:
        write_csv(pv_path, "pressure [kPa],volume [mm^3]", (pv.pressure * 1e-3, pv.volume * 1e9),
                  f"{describe(pv, geom)}; hem fe chamber, insert held, cavity pressurised; computed, not measured")
    if ap_path:
        write_csv(ap_path, "displacement [mm],volume [mm^3]", (piston.displacement * 1e3, piston.displaced_volume * 1e9),
                  f"{describe(piston, geom)}; hem fe chamber, insert moved at zero pressure, volume displaced; "
                  "computed, not measured")
    files = [file_record(p) for p in (pv_path, ap_path) if p is not None and str(p) != "-"]
    return {"data": files} if pv_path or ap_path else {}


def wall_spectrum(pset, wanted: Optional[bool]):
    """(the rubber chain whose spectrum the wall takes, or None; the method or warning line; keys
    to remove) for fe chamber: the set's rubber chain as the LP model takes it (its loss angle
    applied where the set names one), which `core.wall.scaled_chain` scales to the FE C1.
    wanted None: the chain where the set's rubber has one, else None; True: InputError where it
    has none; False: None (the static C1). A C1_chain the set had is replaced, or removed where
    none is derived (it belonged to another C1)."""
    from hem_cli.params import rubber_chain, rubber_damping

    had = [k for k in WALL_KEYS if pset.has(k)]
    dropped = " (the set's chamber.C1_chain, of another C1, dropped)" if had else ""
    if wanted is False:
        return None, ("--static-wall: the static C1" + dropped) if had else "", had
    chain = rubber_chain(pset)
    if chain is None:
        form = rubber_damping(pset)
        if wanted:
            raise InputError(f"the set's rubber is {form}, not a Maxwell chain: no relaxation spectrum to give the wall",
                             where="--wall-chain", hint="hem stiffness ... --loss-angle 4deg writes a rubber chain; "
                             "or --static-wall")
        return None, f"the wall keeps the static C1: the set's rubber is {form}, not a chain" + dropped, had
    phi = pset.value("rubber.chain.loss_angle") if rubber_damping(pset) == "chain" else None
    if phi is not None:
        chain = chain.with_loss_angle(phi)
    if not chain.K_inf > 0:
        raise InputError("the rubber chain's K_inf is 0: no equilibrium stiffness to scale the wall's 1/C1 by",
                         where="rubber.chain.K_inf", hint="--static-wall keeps the static C1")
    note = (f"C1_chain: the rubber chain's {len(chain.k)} branches scaled to this C1 (core.wall.scaled_chain: "
            f"k_wj = k_j / (K_inf C1), tau_j the rubber's; the wall's loss angle the rubber's, "
            f"{math.degrees(math.atan2(chain.K_ref.imag, chain.K_ref.real)):.3g} deg at {chain.f_ref:g} Hz)")
    return chain, note, []


def force_route(pv) -> float:
    """Ap [m^2] by reciprocity: force on the held insert per chamber pressure (final step)."""
    return float(pv.force[-1] / pv.pressure[-1])
