"""The steps of the chain as library functions: each takes a `ParameterSet` and the command's
inputs and returns a `StepResult` (the new set, its quality with `.report()`, its provenance),
the same result the command of the same name writes (`steps.result`).

    import hem_cli as hem
    s = hem.steps.fit_ogden(None, uniaxial="data/treloar1944_uniaxial.csv")
    s = hem.steps.stiffness(s.params, fd="data/spring_fd.csv", loss_angle="4deg")
    print(s.quality.report())
"""

_STEPS = {
    "fit_ogden": "hem_cli.steps.ogden",
    "stiffness": "hem_cli.steps.rubber",
    "chamber": "hem_cli.steps.compliance",
    "identify_track": "hem_cli.steps.identification", "identify_decoupler": "hem_cli.steps.identification",
    "calibrate": "hem_cli.steps.calibration",
    "fe_stiffness": "hem_cli.steps.fe", "fe_track": "hem_cli.steps.fe", "fe_decoupler": "hem_cli.steps.fe",
    "fe_chamber": "hem_cli.steps.fe_compliance",
    "StepResult": "hem_cli.steps.result", "Quality": "hem_cli.steps.result",
}

__all__ = list(_STEPS)


def __getattr__(name: str):
    module = _STEPS.get(name)
    if module is None:
        raise AttributeError(f"module 'hem_cli.steps' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
