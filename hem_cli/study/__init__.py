"""Design studies (`hem study`): many variants of a mount through the same sweeps as the commands.

- `spec`: what a study is (Study, Variable, Design, SweepPlan); `file`: reading hem.study/1;
- `geometry`: design quantities (track length, area, bends; plate mass, area) -> LP parameters;
- `spring`: the rubber spring geometry's entries -> Ks, Kr, C1, Ap by the FE of `hem fe`;
- `designs`: the variants of a sampled design, and the sensitivity indices (SALib);
- `optimise`: differential evolution (one objective) or NSGA-II (several);
- `variant`: one variant's set, sweeps and row; `responses`: the named quantities of a row;
- `executors`: this process, a process pool, or dask.distributed;
- `runner`: the journal (resumable), running the study; `outputs`, `plots`, `report`: its files.
"""


def require(module: str, feature: str):
    """Import `module` (an optional dependency of the study extra), or say how to install it."""
    import importlib

    from hem_cli.errors import InputError

    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(f"{feature} needs {module.split('.')[0]}, which is not installed", where="hem study",
                         hint="pip install 'hem-cli[study]'") from None
