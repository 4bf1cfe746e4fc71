"""FE of the rubber spring (hem_cli.fe): closed forms, reciprocity, mesh convergence, bad input."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hem_cli.errors import InputError, NotTrustworthy
from hem_cli.fe.convergence import fe_convergence, fe_spring, richardson
from hem_cli.fe.geometry import SpringGeometry, conical_spring, geometry_from_dict, load_geometry

fem = pytest.importorskip("felupe")
from hem_cli.fe.model import fe_chamber, fe_stiffness, felupe_ogden_parameters, ogden_umat  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MU, ALPHA = (6.3e5, 1.2e3, -1.0e4), (1.3, 5.0, -2.0)  # Ogden (1972)
MU0 = 0.5 * sum(m * a for m, a in zip(MU, ALPHA))  # 0.4225 MPa
# Richardson-extrapolated values of the example spring (benchmarks/bench_fe.py: 3 levels up to
# 1296 Q2 cells); the default mesh must be within about 2% of them
REF = {"Ks": 232.08e3, "C1": 1.7233e-11, "Ap": 4.8164e-3}


@pytest.fixture(scope="module")
def example():
    return load_geometry(ROOT / "configs" / "example-spring.yaml")


def test_ogden_conversion_matches_design_uniaxial_stress():
    mu_f, alpha_f = felupe_ogden_parameters(MU, ALPHA)
    assert mu_f == pytest.approx([m * a / 2 for m, a in zip(MU, ALPHA)])
    assert sum(mu_f) == pytest.approx(MU0)  # felupe: initial shear modulus = sum mu_i
    umat = ogden_umat(MU, ALPHA)
    for lam in (0.6, 1.5, 2.5):
        F = np.diag([lam, lam**-0.5, lam**-0.5]).reshape(3, 3, 1, 1)
        P = umat.gradient([F, np.zeros((0, 1, 1))])[0][..., 0, 0]
        # incompressible uniaxial: the pressure makes the lateral stress vanish
        p_uni = P[0, 0] - P[1, 1] * lam**-0.5 / lam
        design = sum(m * (lam ** (a - 1) - lam ** (-a / 2 - 1)) for m, a in zip(MU, ALPHA))
        assert p_uni == pytest.approx(design, rel=1e-7)  # tensortrax perturbs equal eigenvalues


def _bush(a, b, length, h):
    # rubber between two coaxial cylinders r = a (insert) and r = b (housing), free ends
    pts = ((a, 0.0), (b, 0.0), (b, length), (a, length))
    return SpringGeometry(points=pts, tags=("free", "housing", "free", "insert"), size=h, name="bush")


def test_long_bonded_bush_axial_shear_closed_form():
    a, b, h = 0.01, 0.02, 0.0025
    stroke = 1e-5  # small strain
    k = []
    for length in (0.06, 0.12):
        r = fe_stiffness(_bush(a, b, length, h), MU, ALPHA, stroke, mesh=h, steps=1)
        k.append(r.force[-1] / r.displacement[-1])
    # the free-end effects are equal for both lengths and cancel in the difference
    closed = 2 * math.pi * MU0 * (0.12 - 0.06) / math.log(b / a)
    assert k[1] - k[0] == pytest.approx(closed, rel=0.02)
    assert k[1] == pytest.approx(2 * math.pi * MU0 * 0.12 / math.log(b / a), rel=0.1)


def test_pressure_force_equals_projected_area_and_reciprocity(example):
    p, x = 100.0, 1e-5  # linear range
    pv, piston = fe_chamber(example, MU, ALPHA, pressure=p, stroke=x, mesh="coarse", steps=1, piston_steps=1)
    r_a = 0.030  # insert radius: the wetted insert face
    r_b = 0.050  # housing radius: the outer end of the cavity
    assert pv.insert_face_radius == pytest.approx(r_a)
    # the fluid's axial force on the wetted surface, taken by insert and housing together
    assert pv.force[-1] - pv.housing_force[-1] == pytest.approx(p * math.pi * r_b**2, rel=1e-9)
    ap_force = pv.force[-1] / p
    ap_volume = piston.displaced_volume[-1] / piston.displacement[-1]
    assert ap_volume == pytest.approx(ap_force, rel=0.01)
    assert math.pi * r_a**2 < ap_force < math.pi * r_b**2
    assert pv.volume[-1] > 0 and piston.displaced_volume[-1] > 0
    assert piston.force[-1] > 0  # compressing the mount needs a push


@pytest.mark.slow
def test_example_spring_default_mesh(example):
    est = fe_spring(example, MU, ALPHA)  # mesh "medium"
    assert 200e3 < est.Ks < 400e3 and 3e-3 < est.Ap < 8e-3
    for name in ("Ks", "C1", "Ap"):
        assert getattr(est, name) == pytest.approx(REF[name], rel=0.025), name
    assert est.Ap_force == pytest.approx(est.Ap, rel=0.01)
    assert est.stiffness.mesh.elements == 324 and est.stiffness.mesh.level == 1
    assert len(est.stiffness.convergence.iterations) == 4 and est.stiffness.convergence.cutbacks == 0
    assert est.stiffness.displacement[0] == 0.0 and est.stiffness.force[0] == 0.0


def test_convergence_study_extrapolates_towards_reference(example):
    study = fe_convergence(example, MU, ALPHA, levels=(0, 1), order=1, steps=1, pressure_steps=1,
                           stroke=1e-3, pressure=10e3)
    assert study.levels == (0, 1) and study.C1.assumed
    # Q1 converges from the other side for Ks; extrapolation moves towards the reference
    for name in ("Ks", "C1", "Ap"):
        ex = getattr(study, name)
        assert abs(ex.value - REF[name]) < abs(ex.values[-1] - REF[name]) or ex.errors[-1] < 0.01, name


def test_richardson_recovers_known_limit():
    f = [3.0 + 0.5 * h**1.5 for h in (1.0, 0.5, 0.25)]
    ex = richardson(f)
    assert ex.order == pytest.approx(1.5) and ex.value == pytest.approx(3.0)
    assert ex.errors[-1] == pytest.approx(0.5 * 0.25**1.5 / 3.0)
    with pytest.raises(InputError, match="at least 2"):
        richardson([1.0])


def test_unstructured_polygon_matches_structured():
    g4 = conical_spring(0.03, 0.05, 0.05, 0.05, 0.04, size=0.006)
    p = g4.array
    mid = 0.5 * (p[2] + p[3])  # split the free top edge: five points, unstructured mesher
    g5 = SpringGeometry(points=(*map(tuple, p[:3]), tuple(mid), tuple(p[3])),
                        tags=("cavity", "housing", "free", "free", "insert"), size=0.006)
    k = [fe_stiffness(g, MU, ALPHA, 1e-4, mesh=0.006, steps=1).force[-1] / 1e-4 for g in (g4, g5)]
    assert k[1] == pytest.approx(k[0], rel=0.02)


def test_plot_deformed(tmp_path, example):
    from hem_cli.plots.fe import plot_deformed

    r = fe_stiffness(example, MU, ALPHA, 2e-3, mesh="coarse", steps=1, order=1)
    out = tmp_path / "fe.png"
    plot_deformed(r, out, scale=3)
    assert out.stat().st_size > 5000
    assert r.final_displacement[:, 1].min() == pytest.approx(-2e-3, rel=1e-9)  # the insert moved down


# ---------------------------------------------------------------------------------------------
# bad input

def _doc(points, tags):
    return {"polygon": {"points": points, "tags": tags}}


SQUARE = [["10 mm", "0 mm"], ["40 mm", "0 mm"], ["40 mm", "30 mm"], ["10 mm", "30 mm"]]


def test_open_outline():
    with pytest.raises(InputError, match="outline is open"):
        geometry_from_dict(_doc(SQUARE, ["cavity", "housing", "free"]), source="s.yaml")


def test_self_intersecting_outline():
    bow = [SQUARE[0], SQUARE[2], SQUARE[1], SQUARE[3]]
    with pytest.raises(InputError, match="intersects itself"):
        geometry_from_dict(_doc(bow, ["cavity", "housing", "free", "insert"]))


@pytest.mark.parametrize("missing", ["insert", "housing", "cavity"])
def test_missing_edge_tags(tmp_path, missing):
    tags = [t if t != missing else "free" for t in ["cavity", "housing", "free", "insert"]]
    f = tmp_path / "g.yaml"
    f.write_text("polygon:\n  points: [[10 mm, 0 mm], [40 mm, 0 mm], [40 mm, 30 mm], [10 mm, 30 mm]]\n"
                 f"  tags: [{', '.join(tags)}]\n")
    with pytest.raises(InputError, match=f"no edge is tagged '{missing}'") as e:
        load_geometry(f)
    assert e.value.where == str(f)


def test_open_cavity_chain():
    g = SpringGeometry(points=((0.01, 0), (0.025, 0), (0.04, 0), (0.04, 0.03), (0.01, 0.03)),
                       tags=("cavity", "free", "housing", "free", "insert"), size=0.005)
    with pytest.raises(InputError, match="chamber is open"):
        g.require_cavity()


def test_no_ogden_constants(example):
    with pytest.raises(InputError, match="no Ogden constants"):
        fe_stiffness(example, None, None, 1e-3, mesh="coarse")
    with pytest.raises(InputError, match="2 mu but 3 alpha"):
        fe_stiffness(example, MU[:2], ALPHA, 1e-3, mesh="coarse")


def test_zero_load_and_bad_mesh(example):
    with pytest.raises(InputError, match="stroke must be finite and non-zero"):
        fe_stiffness(example, MU, ALPHA, 0.0)
    with pytest.raises(InputError, match="unknown mesh 'huge'"):
        fe_stiffness(example, MU, ALPHA, 1e-3, mesh="huge")


def test_newton_failure_names_the_step(example):
    with pytest.raises(NotTrustworthy, match=r"load step 1 of 1 \(stiffness, x = 80 mm\) after 1 cut-backs \(last tried x = 40 mm"):
        fe_stiffness(example, MU, ALPHA, 0.08, mesh="coarse", steps=1, max_cutbacks=1, order=1)


def test_package_imports_without_felupe():
    code = ("import sys; sys.modules['felupe'] = None\n"
            "import hem_cli.fe as fe, hem_cli.fe.geometry, hem_cli.fe.mesh\n"
            "from hem_cli.errors import InputError\n"
            "try:\n    fe.require_felupe()\nexcept InputError as e:\n"
            "    print(e.what, '|', e.hint)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "felupe is not installed | pip install 'hem-cli[fe]'"


def test_cutback_recovers_a_failed_step(example):
    one = fe_stiffness(example, MU, ALPHA, 0.03, mesh="coarse", steps=1, order=1)
    six = fe_stiffness(example, MU, ALPHA, 0.03, mesh="coarse", steps=6, order=1)
    assert one.convergence.cutbacks >= 1 and six.convergence.cutbacks == 0
    assert len(one.convergence.iterations) == 1 + one.convergence.cutbacks
    assert one.warnings and "cut-back" in one.warnings[0]
    assert one.force[-1] == pytest.approx(six.force[-1], rel=1e-6)  # same path-independent state
