"""Ogden core: formulas against numerical derivatives, Treloar (1944) regression against Ogden's
1972 constants, recovery of known constants from noisy synthetic data, stability and bad input."""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from hem_cli.core.ogden import (
    constant_warnings,
    LoadCase,
    drucker_stability,
    fit_ogden,
    from_abaqus,
    initial_shear_modulus,
    nominal_stress,
    strain_energy,
    tangent_slope,
    to_abaqus,
)
from hem_cli.errors import InputError

DATA = Path(__file__).resolve().parents[1] / "data"
OGDEN_MU = (0.63e6, 0.0012e6, -0.01e6)  # Pa, Ogden (1972)
OGDEN_ALPHA = (1.3, 5.0, -2.0)
FILES = {"uniaxial": "treloar1944_uniaxial.csv", "biaxial": "treloar1944_equibiaxial.csv",
         "shear": "treloar1944_pureshear.csv"}


def treloar():
    out = []
    for mode, name in FILES.items():
        d = np.genfromtxt(DATA / name, delimiter=",", names=True)
        out.append(LoadCase(mode, d["stretch"], d["nominal_stress_MPa"] * 1e6, source=name))
    return out


def relative_cost(cases, mu, alpha):
    """0.5 sum (P_model/P_data - 1)^2 over non-zero points, with the stresses written out here."""
    k = {"uniaxial": 0.5, "biaxial": 2.0, "shear": 1.0}
    total = 0.0
    for c in cases:
        use = c.stress != 0
        lam = c.stretch[use]
        p = sum(m * (lam ** (a - 1) - lam ** (-k[c.mode] * a - 1)) for m, a in zip(mu, alpha))
        total += 0.5 * np.sum((p / c.stress[use] - 1) ** 2)
    return total


# ---------------------------------------------------------------- formulas


@pytest.mark.parametrize("mode", ["uniaxial", "biaxial", "shear"])
def test_nominal_stress_is_derivative_of_energy(mode):
    lam = np.array([0.3, 0.6, 0.9, 1.1, 1.7, 3.0, 6.0])
    h = 1e-5 * lam

    def w(l):
        # principal stretches written out independently of strain_energy
        l1, l2, l3 = {"uniaxial": (l, l**-0.5, l**-0.5), "biaxial": (l, l, l**-2.0),
                      "shear": (l, np.ones_like(l), 1 / l)}[mode]
        return sum(m / a * (l1**a + l2**a + l3**a - 3) for m, a in zip(OGDEN_MU, OGDEN_ALPHA))

    dw = (w(lam + h) - w(lam - h)) / (2 * h)
    expected = 0.5 * dw if mode == "biaxial" else dw
    got = nominal_stress(mode, lam, OGDEN_MU, OGDEN_ALPHA)
    np.testing.assert_allclose(got, expected, rtol=1e-6)
    np.testing.assert_allclose(strain_energy(mode, lam, OGDEN_MU, OGDEN_ALPHA), w(lam), rtol=1e-12)


@pytest.mark.parametrize("mode", ["uniaxial", "biaxial", "shear"])
def test_tangent_slope_is_derivative_of_stress(mode):
    lam = np.array([0.25, 0.8, 1.0, 1.3, 4.0, 7.5])
    h = 1e-6 * lam
    num = (nominal_stress(mode, lam + h, OGDEN_MU, OGDEN_ALPHA)
           - nominal_stress(mode, lam - h, OGDEN_MU, OGDEN_ALPHA)) / (2 * h)
    np.testing.assert_allclose(tangent_slope(mode, lam, OGDEN_MU, OGDEN_ALPHA), num, rtol=1e-6)


def test_initial_shear_modulus_ogden_1972():
    assert initial_shear_modulus(OGDEN_MU, OGDEN_ALPHA) == pytest.approx(0.4225e6, rel=1e-12)
    # small-strain uniaxial slope is Young's modulus 3 mu0
    assert tangent_slope("uniaxial", 1.0, OGDEN_MU, OGDEN_ALPHA) == pytest.approx(3 * 0.4225e6)


def test_to_abaqus_gives_same_energy():
    mu_a = to_abaqus(OGDEN_MU, OGDEN_ALPHA)
    np.testing.assert_allclose(mu_a, [409500.0, 3000.0, 10000.0])
    assert mu_a.sum() == pytest.approx(0.4225e6)
    rng = np.random.default_rng(1)
    l1, l2 = rng.uniform(0.3, 4.0, (2, 50))
    l3 = 1 / (l1 * l2)
    w_abaqus = sum(2 * m / a**2 * (l1**a + l2**a + l3**a - 3) for m, a in zip(mu_a, OGDEN_ALPHA))
    w_ogden = sum(m / a * (l1**a + l2**a + l3**a - 3) for m, a in zip(OGDEN_MU, OGDEN_ALPHA))
    np.testing.assert_allclose(w_abaqus, w_ogden, rtol=1e-12)
    np.testing.assert_allclose(from_abaqus(mu_a, OGDEN_ALPHA), OGDEN_MU)


# ---------------------------------------------------------------- stability


def test_ogden_1972_is_drucker_stable():
    checks = drucker_stability(OGDEN_MU, OGDEN_ALPHA, (0.2, 8.0))
    assert [c.mode for c in checks] == ["uniaxial", "biaxial", "shear"]
    assert all(c.stable and c.first_unstable_stretch is None for c in checks)


def test_negative_modulus_unstable_at_once():
    checks = drucker_stability([1e5], [-2.0])  # mu alpha < 0: mu0 < 0
    assert not any(c.stable for c in checks)
    assert all(c.first_unstable_stretch == 1.0 for c in checks)


def test_unstable_stretch_matches_root_of_slope():
    # stable near 1, softens in tension: the uniaxial slope changes sign at a root found by brentq
    mu, alpha = (4e5, -3e3), (2.0, 6.0)
    root = brentq(lambda l: tangent_slope("uniaxial", l, mu, alpha), 1.0, 8.0)
    chk = drucker_stability(mu, alpha, (0.2, 8.0))[0]
    assert not chk.stable
    assert chk.first_unstable_stretch == pytest.approx(root, rel=2e-3)
    assert chk.first_unstable_stretch >= root
    fit_warn = [c for c in drucker_stability(mu, alpha, (0.5, root * 0.99)) if c.mode == "uniaxial"]
    assert fit_warn[0].stable


# ---------------------------------------------------------------- Treloar regression


@pytest.fixture(scope="module")
def treloar_fit():
    return fit_ogden(treloar(), n_terms=3, weighting="relative")


def test_ogden_1972_cost_on_treloar():
    assert round(relative_cost(treloar(), OGDEN_MU, OGDEN_ALPHA), 2) == 0.18
    assert relative_cost(treloar(), OGDEN_MU, OGDEN_ALPHA) == pytest.approx(0.178, abs=0.001)


def test_treloar_global_fit(treloar_fit):
    fit = treloar_fit
    assert fit.cost <= 0.150
    assert fit.cost == pytest.approx(relative_cost(treloar(), fit.mu, fit.alpha), rel=1e-10)
    assert fit.cost < relative_cost(treloar(), OGDEN_MU, OGDEN_ALPHA)
    assert all(c.stable for c in fit.stability)
    assert all(c.stable for c in drucker_stability(fit.mu, fit.alpha, (0.2, 8.0)))
    assert fit.mu0 == pytest.approx(initial_shear_modulus(fit.mu, fit.alpha))
    assert 0.35e6 < fit.mu0 < 0.5e6  # near Ogden's 0.4225 MPa
    assert [c.n for c in fit.cases] == [24, 16, 13]
    assert all(c.r2 > 0.98 for c in fit.cases)
    assert fit.converged and fit.n_terms == 3 and fit.weighting == "relative"
    assert not any("unconstrained" in w or "unstable" in w.lower() for w in fit.warnings)
    assert all(x is not None and x > 0 for x in fit.mu_stderr + fit.alpha_stderr)
    corr = np.array(fit.correlation)
    np.testing.assert_allclose(np.diag(corr), 1.0)
    np.testing.assert_allclose(corr, corr.T)


def test_treloar_fit_is_bit_identical(treloar_fit):
    assert fit_ogden(treloar(), n_terms=3) == treloar_fit


# ---------------------------------------------------------------- synthetic recovery


def synthetic(mu, alpha, noise, seed, modes=("uniaxial", "biaxial", "shear")):
    """SYNTHETIC: true Ogden stresses times (1 + noise * N(0, 1))."""
    rng = np.random.default_rng(seed)
    ranges = {"uniaxial": (1.05, 7.0), "biaxial": (1.05, 4.0), "shear": (1.05, 4.5)}
    out = []
    for mode in modes:
        lam = np.linspace(*ranges[mode], 20)
        p = nominal_stress(mode, lam, mu, alpha) * (1 + noise * rng.standard_normal(lam.size))
        out.append(LoadCase(mode, lam, p, source=f"synthetic-{mode}"))
    return out


@pytest.mark.parametrize("weighting", ["relative", "absolute"])
def test_recovers_known_material_from_noisy_data(weighting):
    cases = synthetic(OGDEN_MU, OGDEN_ALPHA, 0.01, seed=3)
    fit = fit_ogden(cases, n_terms=3, weighting=weighting)
    for mode, (lo, hi) in {"uniaxial": (1.05, 7.0), "biaxial": (1.05, 4.0), "shear": (1.05, 4.5)}.items():
        lam = np.linspace(lo, hi, 200)
        truth = nominal_stress(mode, lam, OGDEN_MU, OGDEN_ALPHA)
        pred = nominal_stress(mode, lam, fit.mu, fit.alpha)
        assert np.max(np.abs(pred / truth - 1)) < 0.02, mode
    assert fit.mu0 == pytest.approx(0.4225e6, rel=0.03)
    assert all(0.007 < c.rms_rel < 0.013 for c in fit.cases)  # residuals at the noise level
    assert all(c.stable for c in fit.stability)


def test_standard_error_matches_scatter_over_noise_realisations():
    # one term: the fit is well conditioned, so s^2 (J^T J)^-1 should match repeated experiments
    mu, alpha = (4e5,), (2.0,)
    fits = [fit_ogden(synthetic(mu, alpha, 0.02, seed=s), n_terms=1, n_starts=3) for s in range(40)]
    mus = np.array([f.mu[0] for f in fits])
    alphas = np.array([f.alpha[0] for f in fits])
    assert np.mean(mus) == pytest.approx(4e5, rel=0.01)
    assert np.std(mus) / np.mean([f.mu_stderr[0] for f in fits]) == pytest.approx(1.0, abs=0.35)
    assert np.std(alphas) / np.mean([f.alpha_stderr[0] for f in fits]) == pytest.approx(1.0, abs=0.35)


def test_uniaxial_only_warns_unconstrained():
    cases = synthetic(OGDEN_MU, OGDEN_ALPHA, 0.01, seed=4, modes=("uniaxial",))
    fit = fit_ogden(cases, n_terms=3)
    assert any("other modes" in w and "unconstrained" in w and "not unique" in w for w in fit.warnings)
    assert fit.cases[0].rms_rel < 0.02


def test_no_degrees_of_freedom_gives_no_stderr_with_reason():
    lam = np.array([1.5, 2.0, 3.0, 4.0])
    case = LoadCase("uniaxial", lam, nominal_stress("uniaxial", lam, OGDEN_MU[:2], OGDEN_ALPHA[:2]))
    fit = fit_ogden([case], n_terms=2)
    assert fit.mu_stderr == (None, None) and fit.alpha_stderr == (None, None) and fit.mu0_stderr is None
    assert any("no standard errors" in w and "degrees of freedom" in w for w in fit.warnings)


def test_unstable_material_warned():
    # tension-only data from a material whose slope turns negative at l = 2.35: the fit follows it
    mu, alpha = (4e5, -3e3), (2.0, 6.0)
    lam = np.linspace(1.1, 3.0, 15)
    case = LoadCase("uniaxial", lam, nominal_stress("uniaxial", lam, mu, alpha))
    fit = fit_ogden([case], n_terms=2, stability_range=(0.5, 8.0))
    assert any("Drucker-unstable in uniaxial" in w for w in fit.warnings)
    assert any("no start reached a Drucker-stable" in w for w in fit.warnings)


def test_exact_one_term_recovery_has_no_spurious_warnings():
    lam = np.linspace(1.1, 3.0, 10)
    case = LoadCase("uniaxial", lam, nominal_stress("uniaxial", lam, [2e5], [2.0]))
    fit = fit_ogden([case], n_terms=1)
    assert fit.mu[0] == pytest.approx(2e5, rel=1e-8) and fit.alpha[0] == pytest.approx(2.0, rel=1e-8)
    assert fit.mu0 == pytest.approx(2e5, rel=1e-8)
    assert not any("mu0" in w or "degenerate" in w for w in fit.warnings)


def test_constant_warnings():
    assert constant_warnings(OGDEN_MU, OGDEN_ALPHA) == ()
    assert any("mu0 = -1e+05 Pa <= 0" in w for w in constant_warnings([1e5], [-2.0]))
    assert any("term 2: |alpha| = 0.05 < 0.1" in w for w in constant_warnings([1e5, 1e3], [2.0, 0.05]))
    assert any("term 1: |mu| = 1e+09 Pa > 1000 mu0" in w
               for w in constant_warnings([1e9, -1e9, 1e5], [2.001, 2.0, 1.0]))
    assert any("terms 1 and 2: nearly equal alpha (2, 2.02)" in w
               for w in constant_warnings([1e5, 1e4], [2.0, 2.02]))


def test_superfluous_term_flagged():
    lam = np.linspace(1.1, 3.0, 10)
    case = LoadCase("uniaxial", lam, nominal_stress("uniaxial", lam, [2e5], [2.0]))
    fit = fit_ogden([case], n_terms=2)
    assert any("degenerate term" in w and "use fewer terms" in w for w in fit.warnings)


# ---------------------------------------------------------------- bad input


def good(n=10, **kw):
    lam = np.linspace(1.1, 4.0, n)
    args = dict(mode="uniaxial", stretch=lam, stress=nominal_stress("uniaxial", lam, OGDEN_MU, OGDEN_ALPHA),
                source="ut.csv", lines=tuple(range(2, n + 2)))
    args.update(kw)
    return LoadCase(**args)


def with_value(name, i, value):
    c = good()
    arr = getattr(c, name).copy()
    arr[i] = value
    return good(**{name: arr})


@pytest.mark.parametrize(
    "case, pattern",
    [
        (lambda: with_value("stretch", 3, 0.0), r"ut\.csv:5: stretch 0 <= 0"),
        (lambda: with_value("stretch", 4, -1.2), r"ut\.csv:6: stretch -1\.2 <= 0"),
        (lambda: with_value("stretch", 2, np.nan), r"ut\.csv:4: stretch is nan"),
        (lambda: with_value("stress", 1, np.inf), r"ut\.csv:3: stress is inf"),
        (lambda: with_value("stress", 5, -2e5), r"ut\.csv:7: tension \(stretch > 1\) with negative stress"),
        (lambda: with_value("stretch", 6, 0.5), r"ut\.csv:8: compression \(stretch < 1\) with positive stress"),
    ],
)
def test_bad_points_name_file_and_line(case, pattern):
    with pytest.raises(InputError, match=pattern):
        fit_ogden([case()])


def test_point_number_when_no_lines():
    c = with_value("stretch", 3, 0.0)
    c = LoadCase(c.mode, c.stretch, c.stress, source="ut.csv")
    with pytest.raises(InputError, match=r"ut\.csv \(point 4\)"):
        fit_ogden([c])


def test_sign_noise_near_one_is_accepted():
    """Stresses of the wrong sign within 1 % of l = 1 are noise, not a sign error: the fit takes
    them, and (weighted absolutely, so those few pascals count for little) follows Ogden's curve
    through the other points to 0.1 % and recovers his mu0 = 0.4225 MPa to 1 %."""
    lam = np.array([0.995, 1.002, 1.5, 2.0, 3.0, 4.0, 5.0])
    p = nominal_stress("uniaxial", lam, OGDEN_MU, OGDEN_ALPHA)
    p[0], p[1] = 50.0, -30.0  # sign flipped by noise right at l ~ 1
    fit = fit_ogden([LoadCase("uniaxial", lam, p)], n_terms=2, weighting="absolute")
    assert fit.n_points == 7
    model = nominal_stress("uniaxial", lam[2:], fit.mu, fit.alpha)
    assert np.max(np.abs(model / p[2:] - 1)) < 1e-3
    assert fit.mu0 == pytest.approx(0.4225e6, rel=0.01)


def test_too_few_points():
    with pytest.raises(InputError, match=r"5 usable points .* for 6 parameters"):
        fit_ogden([good(n=5)], n_terms=3)
    # the (1, 0) point does not count
    lam = np.array([1.0, 1.5, 2.0, 3.0])
    p = nominal_stress("uniaxial", lam, [4e5, 1e3], [2.0, 5.0])
    with pytest.raises(InputError, match=r"3 usable points"):
        fit_ogden([LoadCase("uniaxial", lam, p)], n_terms=2)


@pytest.mark.parametrize("n_terms", [0, 7, 2.5, True])
def test_bad_n_terms(n_terms):
    with pytest.raises(InputError, match=r"n_terms is .*; must be an integer 1\.\.6"):
        fit_ogden([good()], n_terms=n_terms)


def test_unknown_mode():
    with pytest.raises(InputError, match=r"ut\.csv: unknown load case mode 'torsion'"):
        good(mode="torsion")
    with pytest.raises(InputError, match="unknown load case mode"):
        nominal_stress("compression", [1.5], OGDEN_MU, OGDEN_ALPHA)


def test_mode_aliases():
    assert good(mode="equibiaxial").mode == "biaxial"
    assert good(mode="pure shear").mode == "shear"
    assert good(mode="Planar").mode == "shear"


def test_bad_weighting():
    with pytest.raises(InputError, match=r"weighting 'log' is unknown"):
        fit_ogden([good()], weighting="log")


def test_mismatched_lengths_and_empty():
    with pytest.raises(InputError, match="10 stretch values but 9 stress values"):
        good(stress=np.ones(9))
    with pytest.raises(InputError, match="no load cases"):
        fit_ogden([])
    with pytest.raises(InputError, match="holds no points"):
        fit_ogden([LoadCase("uniaxial", [], [], source="e.csv")])


def test_plot_writes_png(tmp_path, treloar_fit):
    from hem_cli.plots.ogden import plot_ogden_fit

    out = tmp_path / "ogden.png"
    plot_ogden_fit(treloar_fit, treloar(), out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
