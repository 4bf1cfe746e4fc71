"""hem: parameters and predictions for hydraulic engine mounts.

The library behind the `hem` commands, for notebooks and design studies (SI units throughout):

    import hem_cli as hem
    params = hem.lp_params(hem.load_params("out/mount.yaml"))
    result = hem.sweep(params, [5, 10, 20], [1e-3])              # the settled periodic state
    rig = hem.stepped_sweep(params, [5, 10, 20], [1e-3], hem.Protocol(dwell=20, measure=5))
    print(result.K_dyn, result.loss_angle, result.state)

    mount = hem.mount_of(hem.load_params("out/mount.yaml"))     # with its preload's static pressure
    settled = hem.Settled(hem.OrbitOptions(rtol=1e-9)).run(mount, [5, 10, 20], [1e-3])   # the same, as an object

    s = hem.steps.fit_ogden(None, uniaxial="data/treloar1944_uniaxial.csv")   # a step of the chain
    hem.write_params(s.params, "mount.yaml")

The names below are loaded on first use, so `import hem_cli` (and `hem --help`) stays fast.
"""

__version__ = "0.1.0"

_PUBLIC = {
    # parameter sets (hem.params/1 YAML) and the LP model's parameters
    "ParameterSet": "hem_cli.params", "load_params": "hem_cli.params", "parse_params_text": "hem_cli.params",
    "dump_params": "hem_cli.params", "write_params": "hem_cli.params", "lp_params": "hem_cli.params",
    "LPParams": "hem_cli.core.lp_model", "Decoupler": "hem_cli.core.lp_model",
    "closed_form_stiffness": "hem_cli.core.lp_model", "viscous_equivalent": "hem_cli.core.lp_model",
    "PARAMETERS": "hem_cli.core.parameters", "Parameter": "hem_cli.core.parameters",
    # the steps of the chain (ParameterSet in, StepResult out) and the whole chain from a config
    "steps": "hem_cli", "StepResult": "hem_cli.steps.result", "Quality": "hem_cli.steps.result",
    "pipeline": "hem_cli.cli.pipeline", "PipelineResult": "hem_cli.cli.pipeline",
    # a mount with its operating conditions, and the experiments run on it (each .run(mount, frequencies, amplitudes))
    "Mount": "hem_cli.core.mount", "mount_of": "hem_cli.params",
    "Experiment": "hem_cli.core.experiments", "Settled": "hem_cli.core.experiments",
    "Stepped": "hem_cli.core.experiments", "Linear": "hem_cli.core.experiments",
    "OrbitOptions": "hem_cli.core.orbits", "State": "hem_cli.core.orbits",
    # predictions
    "sweep": "hem_cli.core.sweep", "simulate": "hem_cli.core.sweep", "SweepResult": "hem_cli.core.sweep",
    "History": "hem_cli.core.sweep", "STATES": "hem_cli.core.sweep",
    "stepped_sweep": "hem_cli.core.stepped", "Protocol": "hem_cli.core.stepped",
    # an engine on the mount: a mass driven by a force
    "Engine": "hem_cli.core.engine", "forced_sweep": "hem_cli.core.engine", "forced_simulate": "hem_cli.core.engine",
    "closed_form_forced": "hem_cli.core.engine", "ForcedSweep": "hem_cli.core.engine",
    "ForcedHistory": "hem_cli.core.engine",
    # parameters from data
    "fit_ogden": "hem_cli.core.ogden", "static_stiffness": "hem_cli.core.stiffness",
    "rubber_dynamics": "hem_cli.core.stiffness", "chamber_compliance": "hem_cli.core.chamber",
    "piston_area": "hem_cli.core.chamber", "identify": "hem_cli.core.identify",
    "impedance_spectrum": "hem_cli.core.impedance", "ImpedanceSpectrum": "hem_cli.core.impedance",
    # calibration against a measured sweep
    "calibrate": "hem_cli.core.calibrate", "SteppedModel": "hem_cli.core.calibrate",
    "CalibrationModel": "hem_cli.core.calibration_models", "SweepModel": "hem_cli.core.calibration_models",
    "Estimate": "hem_cli.core.fitstats",
    "MeasuredSweep": "hem_cli.core.compare", "measured_sweep": "hem_cli.core.compare",
    "read_measured": "hem_cli.io.sweep_csv",
    "noise_floor": "hem_cli.core.compare",
    # K* from a rig's time histories
    "rig_stepped": "hem_cli.core.rig", "RigResult": "hem_cli.core.rig",
    "rig_h1": "hem_cli.core.rig", "RigSpectrum": "hem_cli.core.rig",
    # plots (matplotlib, on the Agg canvas)
    "plot_sweep": "hem_cli.plots.sweep", "plot_overlay": "hem_cli.plots.sweep",
    "plot_transmissibility": "hem_cli.plots.transmissibility",
    # design targets
    "Target": "hem_cli.core.spec", "evaluate": "hem_cli.core.spec",
    # exports for system simulation
    "stiffness_table": "hem_cli.export.table", "StiffnessTable": "hem_cli.export.table",
    "state_space_model": "hem_cli.export.statespace", "fit_state_space": "hem_cli.export.statespace",
    "StateSpaceFit": "hem_cli.export.statespace",
    "nastran_bushings": "hem_cli.export.nastran", "NastranBushings": "hem_cli.export.nastran",
    "build_fmu": "hem_cli.export.fmu", "FmuBuild": "hem_cli.export.fmu",
    # design studies (extra [study] for Dask, SALib and pymoo)
    "load_study": "hem_cli.study.file", "Study": "hem_cli.study.spec", "run_study": "hem_cli.study.runner",
    "StudyResult": "hem_cli.study.runner", "Executor": "hem_cli.study.executors",
    "SerialExecutor": "hem_cli.study.executors",
    "PoolExecutor": "hem_cli.study.executors", "DaskExecutor": "hem_cli.study.executors",
    "drawing_geometry": "hem_cli.study.geometry", "SectionCache": "hem_cli.fe.section_cache",
    "spring_estimates": "hem_cli.study.spring",
    # the fluid path from its drawing (extra [fe]: scikit-fem)
    "load_track": "hem_cli.fe.drawings", "load_decoupler": "hem_cli.fe.drawings",
    "section_mesh": "hem_cli.fe.section_mesh", "section_impedance": "hem_cli.fe.section",
    "track_impedance": "hem_cli.fe.track", "fit_track": "hem_cli.fe.track", "TrackFit": "hem_cli.fe.track",
    "decoupler_parts": "hem_cli.fe.decoupler", "fit_decoupler": "hem_cli.fe.decoupler",
    "DecouplerFit": "hem_cli.fe.decoupler",
    "static_deflection": "hem_cli.fe.model", "preload_table": "hem_cli.fe.preload",
}

__all__ = ["__version__", *_PUBLIC]


def __getattr__(name: str):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'hem_cli' has no attribute {name!r}")
    import importlib

    value = importlib.import_module(f"hem_cli.{name}") if module == "hem_cli" else getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
