"""Optional finite-element estimates from drawings (extra [fe]: felupe, tensortrax, scikit-fem).

Importable without felupe: the FE functions are loaded lazily, and `require_felupe()` raises
`InputError` with an install hint when felupe is missing. Submodules:
- geometry : the spring's meridian outline (YAML -> SpringGeometry), no felupe
- mesh     : quad meshes of the outline, no felupe
- model    : felupe model, `fe_stiffness`, `fe_chamber`, `static_deflection` (the spring at a preload)
- preload  : Ks, C1, Ap over preload
- convergence : mesh study with Richardson extrapolation of Ks, C1, Ap
- drawings : the track's and the decoupler's drawings (YAML -> TrackDrawing, DecouplerDrawing)
- section_mesh, section : duct cross-sections, their meshes, and Z'(w) of the oscillating flow on
  them (scikit-fem); closed_forms : the Womersley, rectangle, annulus and slot references
- track, decoupler : Z(w) of the track and the decoupler, and their LP constants
"""

from __future__ import annotations

from hem_cli.errors import InputError

_LAZY = {
    "SpringGeometry": "geometry", "conical_spring": "geometry", "load_geometry": "geometry",
    "geometry_from_dict": "geometry",
    "build_mesh": "mesh",
    "FEResult": "model", "fe_stiffness": "model", "fe_chamber": "model",
    "felupe_ogden_parameters": "model",
    "fe_spring": "convergence", "fe_convergence": "convergence", "SpringEstimate": "convergence",
    "MeshStudy": "convergence",
    "load_track": "drawings", "load_decoupler": "drawings", "TrackDrawing": "drawings",
    "DecouplerDrawing": "drawings",
    "section_mesh": "section_mesh", "section_impedance": "section",
    "track_impedance": "track", "fit_track": "track", "TrackFit": "track",
    "decoupler_parts": "decoupler", "fit_decoupler": "decoupler", "DecouplerFit": "decoupler",
    "static_deflection": "model", "preload_table": "preload", "PreloadTable": "preload",
}

__all__ = ["require_felupe", *_LAZY]


def require_felupe():
    """Return the felupe module, or raise InputError when the [fe] extra is not installed."""
    try:
        import felupe
    except ImportError:
        raise InputError("felupe is not installed", hint="pip install 'hem-cli[fe]'") from None
    return felupe


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module = importlib.import_module(f"hem_cli.fe.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'hem_cli.fe' has no attribute {name!r}")
