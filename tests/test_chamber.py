"""Chamber compliance and piston area against closed forms and recovery of the known truth of
the SYNTHETIC chamber data."""

import numpy as np
import pytest

from hem_cli.core.chamber import chamber_compliance, lower_compliance, piston_area, volume_from_piston
from hem_cli.errors import InputError
from hem_cli.synthetic import EXAMPLE_MOUNT
from hem_cli.synthetic import chamber as sc

C1, C2, AP = EXAMPLE_MOUNT["C1"], EXAMPLE_MOUNT["C2"], EXAMPLE_MOUNT["Ap"]


@pytest.mark.parametrize("seed", [sc.SEED, 0, 1, 2, 3])
def test_c1_recovered_from_noisy_pv(seed):
    pv = sc.generate_pv(seed)
    c = chamber_compliance(pv.x, pv.volume)
    assert c.method == "line" and c.n_points == 101
    assert c.C == pytest.approx(C1, rel=0.01)
    assert abs(c.C - C1) < 3.5 * c.stderr
    assert c.r2 > 0.99


@pytest.mark.parametrize("at", [5e3, 50e3, 95e3])  # Pa: near each end and inside
def test_tangent_compliance_of_a_stiffening_chamber(at):
    """V = C0 P0 (1 - exp(-P / P0)) (a bulge stiffening with pressure), noise-free, 101 points
    over 0-100 kPa: dV/dP = C0 exp(-P / P0) within 0.1 %, the error within two standard errors,
    and no warning about the line (it is not the result)."""
    P = np.linspace(0, 100e3, 101)
    P0 = 30e3
    c = chamber_compliance(P, C1 * P0 * (1 - np.exp(-P / P0)), at=at)
    true = C1 * np.exp(-at / P0)
    assert abs(c.C / true - 1) < 1e-3
    assert abs(c.C - true) <= 2 * c.stderr
    assert c.warnings == ()


def test_c2_recovered_from_lower_pv():
    lo = sc.generate_lower_pv()
    c = chamber_compliance(lo.x, lo.volume)
    assert c.C == pytest.approx(C2, rel=0.01)


def test_window_and_tangent_closed_form():
    pv = sc.generate_pv(noise=0.0)
    a, b = pv.truth["a"], pv.truth["b"]
    full = chamber_compliance(pv.x, pv.volume)
    assert full.C == pytest.approx(C1, rel=1e-9)
    # LS slope of P^2 over a uniform grid on [lo, hi] is lo + hi, so dV/dP of the line is a - b (lo + hi)
    half = chamber_compliance(pv.x, pv.volume, window=(0.0, 50e3))
    assert half.C == pytest.approx(a - b * 50e3, rel=1e-9)
    upper = chamber_compliance(pv.x, pv.volume, window=(50e3, 100e3))
    assert upper.C == pytest.approx(a - b * 150e3, rel=1e-9)
    assert upper.C < full.C < half.C  # softening curve
    assert half.n_points == 51
    t = chamber_compliance(pv.x, pv.volume, at=60e3)
    assert t.method == "tangent"
    assert t.C == pytest.approx(a - 2 * b * 60e3, rel=1e-9)
    assert t.volume_at == pytest.approx(a * 60e3 - b * 60e3**2, rel=1e-9)
    # nonlinearity: LS line of -b P^2 over [0, Pm] deviates by b Pm^2 / 4 at the ends... on a
    # continuum the residual of u^2 - (u - 1/6) is largest at u = 0, 1 (1/6): relative to the range
    vr = a * 1e5 - b * 1e10
    assert full.nonlinearity == pytest.approx(b * 1e10 / 6 / vr, rel=0.03)


def test_negative_compliance_names_sign_convention():
    pv = sc.generate_pv()
    with pytest.raises(InputError, match="negative") as e:
        chamber_compliance(pv.x, -pv.volume, source="pv.csv")
    assert "sign convention" in e.value.hint and e.value.where == "pv.csv"


def test_volume_from_piston():
    s = np.linspace(0, 2e-3, 11)
    v = volume_from_piston(s, 1.0e-4)
    assert v == pytest.approx(1.0e-4 * s)
    c = chamber_compliance(np.linspace(0, 1e5, 11), v)
    assert c.C == pytest.approx(2e-3 * 1e-4 / 1e5, rel=1e-9)
    with pytest.raises(InputError, match="face area must be positive"):
        volume_from_piston(s, 0.0)


P = np.linspace(0, 1e5, 101)
V = C1 * P


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(window=(10e3, 11e3)), "holds 2 points; need at least 3"),
        (dict(window=(200e3, 300e3)), "outside the data"),
        (dict(at=150e3), "outside the data range"),
        (dict(at=-1e3), "outside the data range"),
    ],
)
def test_compliance_bad_options(kwargs, match):
    with pytest.raises(InputError, match=match):
        chamber_compliance(P, V, **kwargs)


def test_compliance_bad_columns():
    with pytest.raises(InputError, match="pressure is constant"):
        chamber_compliance(np.full(5, 1e4), np.linspace(0, 1e-6, 5))
    v = V.copy()
    v[3] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        chamber_compliance(P, v)


# ---- piston area --------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [sc.SEED + 2, 0, 1, 2, 3])
def test_ap_recovered_from_noisy_piston_curve(seed):
    pi = sc.generate_piston(seed)
    a = piston_area(pi.x, pi.volume)
    assert a.Ap == pytest.approx(AP, rel=0.01)
    assert a.slope == pytest.approx(AP, rel=0.01)
    assert a.n_plateau == 42 and a.min_displacement == 2e-3
    assert a.spread < 0.03 and a.warnings == ()  # noise alone does not warn


def test_plateau_option_changes_result_as_documented():
    pi = sc.generate_piston(noise=0.0)
    plateau = piston_area(pi.x, pi.volume)
    assert plateau.Ap == pytest.approx(AP, rel=3e-4)
    assert plateau.spread < 1e-3
    # including the small displacements, where V/x drops towards 0.7 Ap, lowers Ap
    allpts = piston_area(pi.x, pi.volume, min_displacement=0.0)
    assert allpts.n_plateau == 60
    x = pi.x[pi.x != 0]
    ratio = 1 - 0.3 * np.exp(-((x / 0.7e-3) ** 2))  # closed form V/(Ap x)
    assert allpts.Ap == pytest.approx(AP * ratio.mean(), rel=1e-9)
    assert allpts.Ap < 0.98 * AP
    assert plateau.slope == pytest.approx(AP, rel=3e-4)


def test_warns_when_ap_not_constant():
    x = np.linspace(-6e-3, 6e-3, 61)
    v = AP * x * (1 + 0.05 * np.abs(x) / 6e-3)  # Ap(x) grows by 3.3% from 2 to 6 mm
    a = piston_area(x, v)
    assert a.spread == pytest.approx(0.05 * 4 / 6 / (1 + 0.05 * 4.5 / 6), rel=0.1)
    assert any("not constant" in w for w in a.warnings)


def test_piston_bad_input():
    pi = sc.generate_piston()
    with pytest.raises(InputError, match="holds 0 points") as e:
        piston_area(pi.x, pi.volume, min_displacement=10e-3)
    assert "min_displacement" in e.value.hint
    with pytest.raises(InputError, match="negative"):
        piston_area(pi.x, -pi.volume)
    with pytest.raises(InputError, match="displacement is constant"):
        piston_area(np.full(5, 3e-3), np.linspace(1e-6, 2e-6, 5))
    with pytest.raises(InputError, match="min_displacement must be non-negative"):
        piston_area(pi.x, pi.volume, min_displacement=-1e-3)


def test_lower_compliance():
    assert lower_compliance(C1) == pytest.approx(C2)
    assert lower_compliance(C1, 500.0) == pytest.approx(500 * C1)
    with pytest.raises(InputError, match="ratio must be positive"):
        lower_compliance(C1, 0.0)
    with pytest.raises(InputError, match="C1 must be positive"):
        lower_compliance(-C1)


# ---- examples and plot ------------------------------------------------------------------------


def test_write_examples_roundtrip(tmp_path):
    paths = {p.name: p for p in sc.write_examples(tmp_path)}
    assert set(paths) == {"chamber_pv.csv", "lower_pv.csv", "chamber_piston.csv"}
    for p in paths.values():
        assert p.read_text().startswith("# SYNTHETIC") and "seed=" in p.read_text().splitlines()[0]
    assert paths["chamber_pv.csv"].read_text().splitlines()[1] == "pressure [kPa],volume [mm^3]"
    assert paths["chamber_piston.csv"].read_text().splitlines()[1] == "displacement [mm],volume [mm^3]"
    pv = np.loadtxt(paths["chamber_pv.csv"], delimiter=",", skiprows=2)
    assert chamber_compliance(pv[:, 0] * 1e3, pv[:, 1] * 1e-9).C == pytest.approx(C1, rel=0.01)
    lo = np.loadtxt(paths["lower_pv.csv"], delimiter=",", skiprows=2)
    assert chamber_compliance(lo[:, 0] * 1e3, lo[:, 1] * 1e-9).C == pytest.approx(C2, rel=0.01)
    ap = np.loadtxt(paths["chamber_piston.csv"], delimiter=",", skiprows=2)
    assert piston_area(ap[:, 0] * 1e-3, ap[:, 1] * 1e-9).Ap == pytest.approx(AP, rel=0.01)


def test_plot_chamber(tmp_path):
    from hem_cli.plots.chamber import plot_chamber

    pv, pi = sc.generate_pv(), sc.generate_piston()
    c = chamber_compliance(pv.x, pv.volume, at=50e3)
    a = piston_area(pi.x, pi.volume)
    for name, args in {
        "both": (c, pv.x, pv.volume, a, pi.x, pi.volume),
        "pv": (c, pv.x, pv.volume, None, None, None),
        "ap": (None, None, None, a, pi.x, pi.volume),
    }.items():
        out = tmp_path / f"{name}.png"
        plot_chamber(*args, out)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lo = sc.generate_lower_pv()
    out = tmp_path / "three.png"  # C1, C2 (the lower chamber) and Ap: three panels
    plot_chamber(c, pv.x, pv.volume, a, pi.x, pi.volume, out, lower=(chamber_compliance(lo.x, lo.volume), lo.x, lo.volume))
    assert out.stat().st_size > (tmp_path / "both.png").stat().st_size
    with pytest.raises(ValueError):
        plot_chamber(None, None, None, None, None, None, tmp_path / "none.png")
