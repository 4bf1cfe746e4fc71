"""The track and the decoupler from their drawings (hem_cli.fe.track, .decoupler): the fit, the end
corrections, the minor and turbulent losses, each decoupler part against its closed form, and the
paper's record-based method as a check (a record through Z(w), identified by `hem identify`)."""

import math

import numpy as np
import pytest

pytest.importorskip("skfem")
from conftest import ROOT  # noqa: E402
from hem_cli.fe import closed_forms as cf  # noqa: E402
from hem_cli.fe.decoupler import decoupler_parts, fit_decoupler, hole_end_correction  # noqa: E402
from hem_cli.fe.drawings import decoupler_from_dict, load_decoupler, load_track, track_from_dict  # noqa: E402
from hem_cli.fe.track import (Drive, END_CORRECTION, fit_constants, fit_track, track_impedance,  # noqa: E402
                              track_resonance, track_velocity)

RHO, MU = 1070.0, 5e-3
C1, C2, AP = 1.6e-10, 1.6e-7, 8e-3
TRACK = ROOT / "configs" / "example-track.yaml"
DECOUPLER = ROOT / "configs" / "example-decoupler.yaml"


def _circle_track(diameter=8e-3, length=0.11, **extra):
    return track_from_dict({"schema": "hem.track/1", "section": {"shape": "circle", "diameter": f"{diameter * 1e3} mm"},
                            "length": f"{length * 1e3} mm", **extra})


def test_fit_constants_recovers_constants_exactly():
    f = np.linspace(2, 40, 30)
    R, I, se_R, se_I, misfit = fit_constants(f, 3e7 + 2j * np.pi * f * 2e6)
    assert (R, I) == (pytest.approx(3e7, rel=1e-12), pytest.approx(2e6, rel=1e-12))
    assert misfit < 1e-12 and se_R < 1e-6 * R


def test_circular_track_is_womersley_times_length_with_end_corrections():
    d = _circle_track()
    f = 12.0
    fit = fit_track(d, RHO, MU, at=f)
    z = cf.circle(4e-3, 2 * np.pi * f, RHO, MU) * 0.11
    assert fit.Ri1 == pytest.approx(z.real, rel=1e-3)
    assert fit.I_duct == pytest.approx(z.imag / (2 * np.pi * f), rel=1e-3)
    area = math.pi * 16e-6
    assert fit.end_length == pytest.approx(END_CORRECTION * 4e-3)
    assert fit.Ii == pytest.approx(fit.I_duct + 2 * RHO * END_CORRECTION * 4e-3 / area, rel=1e-12)
    assert fit.Ri2 == pytest.approx(RHO * 1.5 / (2 * area**2), rel=1e-12)  # sharp entry 0.5 + exit 1.0
    # the steady limit: Poiseuille, 8 mu L / (pi a^4)
    slow = track_impedance(d, [1e-3], RHO, MU)
    assert slow.R[0] == pytest.approx(8 * MU * 0.11 / (math.pi * 4e-3**4), rel=1e-3)


def test_default_band_is_around_the_track_resonance():
    d = load_track(TRACK)
    fit = fit_track(d, RHO, MU, C1=C1, C2=C2, level="coarse")
    assert fit.band == pytest.approx((fit.f_t / 2, 2 * fit.f_t))
    # the fixed point: f_t is the resonance of the Ii it gives (to the variation of I(w) over the band)
    assert track_resonance(fit.Ii, C1, C2) == pytest.approx(fit.f_t, rel=0.02)
    # I = rho L / A is the plug-flow floor; the oscillating profile adds to it at these Womersley numbers
    assert RHO * d.length / d.section.area < fit.I_duct < 1.2 * RHO * d.length / d.section.area


def test_turbulent_friction_where_the_peak_velocity_says_so():
    d = _circle_track()
    area, dh = math.pi * 16e-6, 8e-3
    laminar = fit_track(d, RHO, MU, band=(5, 20), velocity=0.5, level="coarse")
    assert not laminar.turbulent and laminar.Ri2_friction == 0.0
    fast = fit_track(d, RHO, MU, band=(5, 20), velocity=10.0, level="coarse")
    re = 10.0 * dh * RHO / MU
    assert fast.turbulent and fast.reynolds == pytest.approx(re)
    assert fast.Ri2_friction == pytest.approx((0.316 * re**-0.25 - 64 / re) * 0.11 / dh * RHO / (2 * area**2))
    assert fast.Ri2 == pytest.approx(fast.Ri2_minor + fast.Ri2_friction)


def test_track_velocity_is_the_lp_models_flow():
    """Linear (Ri2 = 0): |Qi| of the closed-form LP chain; with Ri2 the describing function lowers it."""
    w = 2 * np.pi * 8.0
    q = abs(AP * 1j * w * 1e-3 / (1 + 1j * w * C1 * (1e7 + 1j * w * 2e6) + C1 / C2))
    assert track_velocity(2e6, 1e7, 0.0, C1, C2, AP, 1e-3, [8.0], 60e-6) == pytest.approx(q / 60e-6, rel=1e-9)
    assert track_velocity(2e6, 1e7, 5e11, C1, C2, AP, 1e-3, [8.0], 60e-6) < 0.5 * q / 60e-6
    d = load_track(TRACK)
    fit = fit_track(d, RHO, MU, C1=C1, C2=C2, drive=Drive(C1, C2, AP, 1e-3), level="coarse")
    assert fit.velocity == pytest.approx(track_velocity(fit.Ii, fit.Ri1, fit.Ri2, C1, C2, AP, 1e-3,
                                                        fit.impedance.frequency, d.section.area), rel=1e-6)


# ------------------------------------------------------------------ decoupler


def test_each_decoupler_part_matches_its_closed_form():
    d = load_decoupler(DECOUPLER)
    f = np.array([20.0, 200.0])
    w = 2 * np.pi * f
    parts = decoupler_parts(d, f, RHO, MU)
    # plate: Newton's law
    assert np.allclose(parts.plate, 1j * w * d.plate_mass / d.plate_area**2, rtol=1e-14)
    # holes: Womersley flow in each, the grid's holes in parallel, end corrections on both faces
    hole = cf.circle(d.hole_diameter / 2, w, RHO, MU) * (d.grid_thickness + 2 * hole_end_correction(d)) / d.holes
    assert np.all(np.abs(parts.holes.real / hole.real - 1) < 1e-3) and np.all(np.abs(parts.holes.imag / hole.imag - 1) < 1e-3)
    # rim leak: the annulus's Bessel solution over the plate's thickness
    r = d.plate_diameter / 2
    leak = cf.annulus(r, r + d.rim_clearance, w, RHO, MU) * d.plate_thickness
    assert np.all(np.abs(parts.leak.real / leak.real - 1) < 1e-3) and np.all(np.abs(parts.leak.imag / leak.imag - 1) < 1e-3)
    # the assembly
    total = parts.plate + 2 * hole * (1 + parts.plate / leak)
    assert np.all(np.abs(parts.total / total - 1) < 1e-3)


def test_decoupler_fit_and_losses():
    d = load_decoupler(DECOUPLER)
    fit = fit_decoupler(d, RHO, MU, level="coarse")
    assert fit.band == (20.0, 200.0) and (fit.Ad, fit.gap) == (d.plate_area, d.gap)
    assert fit.Rd2 == pytest.approx(2 * 1.5 * RHO / (2 * d.hole_area**2), rel=1e-12)
    # Id: the plate plus the fluid in and beyond the holes (plug flow is the floor)
    plug = 2 * RHO * (d.grid_thickness + 2 * hole_end_correction(d)) / d.hole_area
    assert fit.Id_plate + plug < fit.Id < fit.Id_plate + 4 / 3 * plug
    # the leak passes a small part of the flow while the plate floats
    assert 0 < fit.leak_fraction < 0.1
    r = d.plate_diameter / 2
    slot = 12 * MU * d.plate_thickness / (2 * math.pi * (r + d.rim_clearance / 2) * d.rim_clearance**3)
    assert fit.R_leak == pytest.approx(slot, rel=1e-4)


def test_decoupler_without_leak_is_plate_plus_holes():
    """A rim clearance far smaller than any other size: the leak carries nothing, Z_d = Z_p + 2 Z_h."""
    doc = {"schema": "hem.decoupler/1", "plate": {"diameter": "36 mm", "thickness": "3 mm", "mass": "4 g"},
           "cage": {"holes": 12, "hole_diameter": "5 mm", "grid_thickness": "2 mm"},
           "rim_clearance": "0.005 mm", "gap": "0.5 mm"}
    d = decoupler_from_dict(doc)
    fit = fit_decoupler(d, RHO, MU, at=50.0)
    w = 2 * np.pi * 50
    hole = cf.circle(2.5e-3, w, RHO, MU) * (2e-3 + 2 * hole_end_correction(d)) / 12
    assert fit.Id == pytest.approx(4e-3 / d.plate_area**2 + 2 * hole.imag / w, rel=1e-3)
    assert fit.Rd1 == pytest.approx(2 * hole.real, rel=1e-3)


# ------------------------------------------------------------------ the record round trip (item 3 of issue 29)


def test_identify_on_a_record_through_z_returns_the_fitted_constants(run, tmp_path):
    """The paper's method as a check: a random pressure load (flat-spectrum random-phase dp over the
    fit band), the flow through Z(w) of the duct plus its end corrections, and `hem identify
    inertia-track` on the record (Ri2 held at 0: Z(w) is linear) returns the Ii and Ri1 that
    `fit_track` fitted to Z(w), within the identification's standard errors. --max-frequency is
    set well above the band so that the integral method's window (T = 1/(2 f_max)) weights the
    band evenly, as the fit does."""
    from hem_cli.params import parse_params_text
    from hem_cli.synthetic.impedance_record import impedance_record, write_record

    d = load_track(TRACK)
    fit = fit_track(d, RHO, MU, C1=C1, C2=C2, level="coarse")
    lo, hi = fit.band

    def z(f):
        return track_impedance(d, f, RHO, MU, level="coarse").Z + 2j * np.pi * f * fit.I_ends

    record = impedance_record(z, fit.band, C2=C2, seed=3)
    path = tmp_path / "track_fe.csv"
    write_record(path, record, header="impedance_record(example-track Z(w), seed=3)")
    result = run(["identify", "inertia-track", path, "--fix", "Ri2=0", "--max-frequency", f"{10 * hi:.6g}Hz",
                  "--format", "yaml"])
    assert result.exit_code == 0, result.stderr
    got = parse_params_text(result.stdout)
    ii, ri1 = got.entries["inertia_track.Ii"], got.entries["inertia_track.Ri1"]
    assert abs(ii.value - fit.Ii) < ii.stderr, (ii.value, fit.Ii, ii.stderr)
    assert abs(ri1.value - fit.Ri1) < ri1.stderr, (ri1.value, fit.Ri1, ri1.stderr)
    # and the check can fail: the plug-flow inertia rho L / A (the study's formula) is far outside
    assert abs(ii.value - RHO * d.length / d.section.area) > 10 * ii.stderr
