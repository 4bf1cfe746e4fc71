"""The section solver (hem_cli.fe.section) against closed forms: Womersley's circle, the rectangle's
series, the annulus's Bessel solution; the closed forms against each other and their limits; the
mesh convergence rate; the track and decoupler drawings' checks."""

import math

import numpy as np
import pytest

pytest.importorskip("skfem")
from hem_cli.errors import InputError  # noqa: E402
from hem_cli.fe import closed_forms as cf  # noqa: E402
from hem_cli.fe.drawings import decoupler_from_dict, track_from_dict  # noqa: E402
from hem_cli.fe.section import section_impedance, stokes_layer  # noqa: E402
from hem_cli.fe.section_mesh import Annulus, Circle, Polygon, Rectangle, section_mesh  # noqa: E402

RHO, MU = 1070.0, 5e-3  # water-glycol
NU = MU / RHO
WOMERSLEY = (0.3, 1.0, 3.0, 10.0, 30.0, 100.0)


def _fe(shape, f, level="medium"):
    mesh = section_mesh(shape, layer=stokes_layer(f, RHO, MU), level=level)
    return complex(section_impedance(mesh, [f], RHO, MU).Z[0])


def _rel(z, ref):
    """Relative errors of R = Re Z and of I = Im Z / w (the same w)."""
    return abs(z.real / ref.real - 1), abs(z.imag / ref.imag - 1)


@pytest.mark.parametrize("wo", WOMERSLEY)
def test_circle_matches_womersley(wo):
    a = 4.37e-3
    w = (wo / a) ** 2 * NU
    err = _rel(_fe(Circle(2 * a), w / (2 * np.pi)), cf.circle(a, w, RHO, MU))
    assert max(err) < 1e-3, err


@pytest.mark.parametrize("wo", WOMERSLEY)
@pytest.mark.parametrize("shape", ["rectangle", "polygon"])
def test_rectangle_matches_the_series(wo, shape):
    width, height = 10e-3, 6e-3  # Womersley number on the half height
    w = (wo / (height / 2)) ** 2 * NU
    sec = Rectangle(width, height) if shape == "rectangle" else Polygon(((0, 0), (width, 0), (width, height), (0, height)))
    err = _rel(_fe(sec, w / (2 * np.pi)), cf.rectangle(width, height, w, RHO, MU))
    assert max(err) < 1e-3, err


def test_a_polygon_anywhere_in_the_plane_is_the_same_duct():
    """A 4 x 12 mm rectangle rotated by 30 deg and moved: the polygon mesher in general position."""
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    pts = [(0, 0), (12e-3, 0), (12e-3, 4e-3), (0, 4e-3)]
    moved = tuple((0.05 + c * x - s * y, -0.02 + s * x + c * y) for x, y in pts)
    w = 2 * np.pi * 30.0
    err = _rel(_fe(Polygon(moved), 30.0), cf.rectangle(12e-3, 4e-3, w, RHO, MU))
    assert max(err) < 1e-3, err


@pytest.mark.parametrize("radii", [(18e-3, 18.25e-3), (1e-3, 3e-3)], ids=["rim-clearance", "thick"])
@pytest.mark.parametrize("f", [1.0, 30.0, 300.0])
def test_annulus_matches_bessel(radii, f):
    a, b = radii
    err = _rel(_fe(Annulus(2 * a, 2 * b), f), cf.annulus(a, b, 2 * np.pi * f, RHO, MU))
    assert max(err) < 1e-3, err


def test_closed_forms_agree_with_each_other_and_their_limits():
    # the rectangle's single series is the double series summed in one index
    for w in (0.0, 100.0, 1e4):
        single = cf.rectangle(2e-3, 1e-3, w, RHO, MU)
        double = cf.rectangle_double_series(2e-3, 1e-3, w, RHO, MU, terms=400)
        assert abs(double / single - 1) < 1e-4
    # steady limits: Poiseuille in a circle; a square's Q = 0.0351443 a^4 G / mu (Shah & London 1978:
    # f Re = 56.908 on the side)
    assert cf.circle(1e-3, 1e-9, RHO, MU).real == pytest.approx(8 * MU / (math.pi * 1e-12), rel=1e-12)
    assert cf.rectangle(1e-3, 1e-3, 0.0, RHO, MU).real == pytest.approx(MU / (0.0351443 * 1e-12), rel=1e-5)
    # low-frequency inertance of Poiseuille flow: (4/3) rho / A in a circle
    w = 1e-3
    assert cf.circle(1e-3, w, RHO, MU).imag / w == pytest.approx(4 / 3 * RHO / (math.pi * 1e-6), rel=1e-6)
    # high Womersley number: plug flow, I -> rho / A
    w = 2 * np.pi * 1e6
    assert cf.circle(1e-3, w, RHO, MU).imag / w == pytest.approx(RHO / (math.pi * 1e-6), rel=5e-3)
    # a thin annulus is a slot of its mean circumference (curvature error ~ (c / R)^2)
    for w in (0.0, 1e-6, 100.0, 1e4):
        ann = cf.annulus(18e-3, 18.25e-3, w, RHO, MU)
        slot = cf.slot(0.25e-3, 2 * np.pi * 18.125e-3, w, RHO, MU)
        assert abs(ann / slot - 1) < 1e-5
    # the annulus's two numerical forms meet where it switches between them
    nu = NU
    w_switch = nu / (2e-3) ** 2
    lo, hi = cf.annulus(1e-3, 3e-3, [0.999 * w_switch, 1.001 * w_switch], RHO, MU)
    assert abs(hi / lo - 1) < 2e-3


def test_mesh_convergence_rate():
    """Errors against the closed forms fall by at least 2^2.5 a level on the circle (measured:
    about 2^4, the superconvergent rate of Q for P2) and 2^1.5 on the rectangle, whose corners
    (u ~ r^2 log r there) slow it (measured 2^2.8, then 2^1.7)."""
    a = 4.37e-3
    w = (30 / a) ** 2 * NU
    ref = cf.circle(a, w, RHO, MU)
    errors = [abs(_fe(Circle(2 * a), w / (2 * np.pi), level) / ref - 1) for level in ("coarse", "medium", "fine")]
    assert errors[0] / errors[1] > 2**2.5 and errors[1] / errors[2] > 2**2.5, errors
    w = (10 / 3e-3) ** 2 * NU
    ref = cf.rectangle(10e-3, 6e-3, w, RHO, MU)
    errors = [abs(_fe(Rectangle(10e-3, 6e-3), w / (2 * np.pi), level) / ref - 1) for level in ("coarse", "medium", "fine")]
    assert errors[0] / errors[1] > 2**1.5 and errors[1] / errors[2] > 2**1.5, errors


def test_one_mesh_serves_a_sweep():
    """The impedance of several frequencies on the mesh of the highest equals each solved alone."""
    sec = Rectangle(10e-3, 6e-3)
    mesh = section_mesh(sec, layer=stokes_layer(200.0, RHO, MU))
    f = np.array([1.0, 20.0, 200.0])
    z = section_impedance(mesh, f, RHO, MU).Z
    ref = cf.rectangle(10e-3, 6e-3, 2 * np.pi * f, RHO, MU)
    assert np.all(np.abs(z.real / ref.real - 1) < 1e-3) and np.all(np.abs(z.imag / ref.imag - 1) < 1e-3)


# ------------------------------------------------------------------ drawings


TRACK = {"schema": "hem.track/1", "section": {"shape": "rectangle", "width": "10 mm", "height": "6 mm"},
         "length": "110 mm", "bends": 2}


def _track(**changes):
    doc = {**TRACK, **changes}
    return track_from_dict({k: v for k, v in doc.items() if v is not None}, source="t.yaml")


def test_track_drawing_reads_its_units_and_defaults():
    d = _track()
    assert d.length == pytest.approx(0.11) and d.section.area == pytest.approx(60e-6)
    assert (d.K_entry, d.K_exit, d.K_bends) == (0.5, 1.0, pytest.approx(2.2))
    spiral = _track(length=None, spiral={"mean_radius": "25 mm", "angle": "252 deg"})
    assert spiral.length == pytest.approx(0.025 * math.radians(252))
    smooth = _track(bends=[{"angle": "90 deg", "radius": "10 mm"}, {"angle": "45 deg"}],
                    loss_coefficients={"entry": 0.2})
    assert smooth.K_bends == pytest.approx(0.3 + 1.1 / 2) and smooth.K_entry == 0.2
    circle = _track(section={"shape": "circle", "diameter": {"value": 8, "unit": "mm"}})
    assert circle.section.diameter == pytest.approx(8e-3)


@pytest.mark.parametrize("change,words", [
    ({"length": 110}, "has no unit"),
    ({"section": {"shape": "circle", "diameter": "-8 mm"}}, "must be positive"),
    ({"section": {"shape": "circle", "diamter": "8 mm"}}, "unknown key 'diamter'"),
    ({"lenght": "1 mm"}, "unknown key 'lenght'"),
    ({"section": {"shape": "hexagon"}}, "unknown shape"),
    ({"section": {"shape": "polygon", "points": [["0 mm", "0 mm"], ["10 mm", "0 mm"], ["10 mm", "5 mm"]]}}, "not closed"),
    ({"section": {"shape": "polygon", "points": [["0 mm", "0 mm"], ["10 mm", "5 mm"], ["10 mm", "0 mm"], ["0 mm", "5 mm"],
                                                 ["0 mm", "0 mm"]]}}, "intersects itself"),
    ({"entry": "bevelled"}, "not one of"),
    ({"loss_coefficients": {"exit": -1}}, "loss coefficient"),
    ({"length": "5 mm"}, "not a duct"),
    ({"schema": "hem.spring/1"}, "is a spring geometry"),
], ids=["bare", "negative", "key-typo", "top-key", "shape", "open-polygon", "bow-tie", "edge", "K", "short", "schema"])
def test_track_drawing_refuses(change, words):
    with pytest.raises(InputError) as exc:
        _track(**change)
    assert words in str(exc.value) + (exc.value.hint or "")
    assert "t.yaml" in str(exc.value)


DECOUPLER = {"schema": "hem.decoupler/1", "plate": {"diameter": "36 mm", "thickness": "3 mm", "density": "1200 kg/m^3"},
             "cage": {"holes": 12, "hole_diameter": "5 mm", "grid_thickness": "2 mm"},
             "rim_clearance": "0.25 mm", "gap": "0.5 mm"}


def test_decoupler_drawing_reads_mass_or_density():
    d = decoupler_from_dict(DECOUPLER)
    assert d.plate_mass == pytest.approx(1200 * math.pi * 0.018**2 * 0.003)
    assert (d.grids, d.K_entry, d.K_exit) == (2, 0.5, 1.0)
    d = decoupler_from_dict({**DECOUPLER, "plate": {"area": "1000 mm^2", "thickness": "3 mm", "mass": "4 g"}})
    assert d.plate_mass == pytest.approx(4e-3) and d.plate_diameter == pytest.approx(math.sqrt(4e-3 / math.pi))


@pytest.mark.parametrize("change,words", [
    ({"gap": 0.5}, "has no unit"),
    ({"rim_clearance": "-0.1 mm"}, "must be positive"),
    ({"cage": {"holes": 0, "hole_diameter": "5 mm", "grid_thickness": "2 mm"}}, "whole number"),
    ({"cage": {"holes": 200, "hole_diameter": "5 mm", "grid_thickness": "2 mm"}}, "not less than the plate"),
    ({"plate": {"diameter": "36 mm", "thickness": "3 mm"}}, "exactly one of 'mass' and 'density'"),
    ({"plates": {}}, "unknown key 'plates'"),
], ids=["bare", "negative", "no-holes", "too-open", "no-mass", "key"])
def test_decoupler_drawing_refuses(change, words):
    with pytest.raises(InputError) as exc:
        decoupler_from_dict({**DECOUPLER, **change}, source="d.yaml")
    assert words in str(exc.value) + (exc.value.hint or "")
