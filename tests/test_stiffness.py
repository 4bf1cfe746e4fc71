"""Static stiffness, loop branches, hysteresis and rubber dynamics against closed forms and
recovery of the known truth of the SYNTHETIC spring data."""

import math

import numpy as np
import pytest

from hem_cli.core.stiffness import hysteresis, rubber_dynamics, split_branches, static_stiffness
from hem_cli.errors import InputError
from hem_cli.synthetic import EXAMPLE_MOUNT
from hem_cli.synthetic import spring

KS = EXAMPLE_MOUNT["Ks"]


def cubic_ls_slope(a, b):
    """LS slope of x^3 over a uniform continuum [a, b] (independent oracle): cov(x, x^3)/var(x)."""
    m = lambda n: (b ** (n + 1) - a ** (n + 1)) / ((n + 1) * (b - a))  # noqa: E731  E[x^n]
    return (m(4) - m(1) * m(3)) / (m(2) - m(1) ** 2)


def quad_ls_slope(a, b):
    """LS slope of u - u^2 over a uniform continuum u in [a, b]."""
    return 1.0 - (a + b)


@pytest.fixture(scope="module")
def clean():
    return spring.generate_fd(noise=0.0)


@pytest.mark.parametrize("seed", [spring.SEED, 0, 1, 2, 3])
def test_ks_recovered_from_noisy_loop(seed):
    s = spring.generate_fd(seed)
    r = static_stiffness(s.displacement, s.force)
    assert r.method == "line" and r.branch == "loading" and r.is_loop
    assert r.Ks == pytest.approx(KS, rel=0.01)
    assert abs(r.Ks - KS) < 3.5 * r.Ks_stderr
    assert r.n_points == 161
    assert r.r2 > 0.99


def test_line_diagnostics_closed_form(clean):
    t = clean.truth
    k1, k3, X = t["k1"], t["k3"], t["x_max"]
    r = static_stiffness(clean.displacement, clean.force)
    assert r.Ks == pytest.approx(KS, rel=1e-9)  # the definition of true Ks
    assert r.Ks == pytest.approx(k1 + k3 * cubic_ls_slope(0, X), rel=2e-3)  # continuum oracle
    assert r.secant == pytest.approx(k1 + k3 * X**2, rel=1e-9)  # (F(X) - F(0)) / X
    assert r.tangent == pytest.approx(k1 + 3 * k3 * (X / 2) ** 2, rel=1e-9)
    # nonlinearity: max deviation from the line / force range; continuum: LS line of u^3 on [0,1]
    # is 0.9 u - 0.2, largest residual 0.3 at u = 1
    assert r.nonlinearity == pytest.approx(0.3 * k3 * X**3 / (k1 * X + k3 * X**3), rel=0.02)
    assert r.window == pytest.approx((0.0, X))


@pytest.mark.parametrize("x0", [1e-3, 4e-3, 6.5e-3])
def test_tangent_of_cubic_matches_derivative(clean, x0):
    t = clean.truth
    r = static_stiffness(clean.displacement, clean.force, at=x0)
    assert r.method == "tangent"
    assert r.Ks == pytest.approx(spring.tangent_true(x0, t["k1"], t["k3"]), rel=1e-3)
    assert r.force_at == pytest.approx(spring.loading_curve(x0, t["k1"], t["k3"]), rel=1e-3)
    assert r.secant == pytest.approx(t["k1"] + t["k3"] * x0**2, rel=1e-9)


def test_tangent_noisy_within_its_stderr():
    s = spring.generate_fd()
    t = s.truth
    r = static_stiffness(s.displacement, s.force, at=4e-3)
    true = spring.tangent_true(4e-3, t["k1"], t["k3"])
    assert abs(r.Ks - true) < 3 * r.Ks_stderr
    assert r.Ks == pytest.approx(true, rel=0.03)


def test_tangent_of_issue_cubic_is_exact_and_warns_only_about_the_tangent():
    """F = 4 x^3 + 250 x (x in mm, 0-6 mm, 61 points) at 2 mm: dF/dx = 298 N/mm. A local quadratic
    was 1.25 % high (ten of its standard errors); a cubic has no truncation error on a cubic."""
    x = np.linspace(0, 6, 61)
    r = static_stiffness(x * 1e-3, 4 * x**3 + 250 * x, at=2e-3)
    assert r.Ks == pytest.approx(298e3, rel=1e-9)
    assert r.tangent_fit.truncation == pytest.approx(0.0, abs=1e-3)  # N/m
    assert r.warnings == ()  # the line's R^2 and nonlinearity do not concern a tangent


@pytest.mark.parametrize("b", [1.0, 2.0, 4.0])  # mm: stiffness growing 400x, 20x, 4.5x over 6 mm
@pytest.mark.parametrize("at", [0.3, 2.0, 5.7])  # near each end (one-sided windows) and inside
def test_tangent_unbiased_on_smooth_non_polynomial_curves(b, at):
    """F = 300 b (exp(x / b) - 1) N (x in mm), noise-free: tangent 300 exp(at / b) N/mm within
    0.1 %, and the error within twice the reported standard error (it carries the truncation)."""
    x = np.linspace(0, 6, 61)
    r = static_stiffness(x * 1e-3, 300 * b * (np.exp(x / b) - 1), at=at * 1e-3)
    true = 300e3 * np.exp(at / b)
    assert abs(r.Ks / true - 1) < 1e-3
    assert abs(r.Ks - true) <= 2 * r.Ks_stderr


@pytest.mark.parametrize("curve", ["cubic", "exponential"])
def test_tangent_standard_error_covers_the_error_on_noisy_data(curve):
    """300 seeded noisy records (noise 1 % of the force range on the cubic, 0.3 % on the
    exponential, whose window is then set by noise and curvature both): (Ks - true) / Ks_stderr
    has mean ~0 and spread ~1, and about 95 % (at least 87 %) fall within 2 standard errors."""
    x = np.linspace(0, 6, 61)
    clean, true, noise = ((4 * x**3 + 250 * x, 298e3, 0.01) if curve == "cubic"
                          else (600 * (np.exp(x / 2) - 1), 300e3 * np.e, 0.003))
    rng = np.random.default_rng(2006)
    z = []
    for _ in range(300):
        r = static_stiffness(x * 1e-3, clean + rng.normal(0, noise * np.ptp(clean), x.size), at=2e-3)
        z.append((r.Ks - true) / r.Ks_stderr)
    z = np.array(z)
    assert abs(z.mean()) < 0.4
    assert 0.8 < z.std() < 1.3
    assert np.mean(np.abs(z) < 2) > 0.87


def test_at_force_finds_operating_point(clean):
    t = clean.truth
    f0 = spring.loading_curve(5e-3, t["k1"], t["k3"])
    r = static_stiffness(clean.displacement, clean.force, at_force=f0)
    assert r.at == pytest.approx(5e-3, rel=1e-3)
    assert r.Ks == pytest.approx(spring.tangent_true(5e-3, t["k1"], t["k3"]), rel=0.01)


def test_window_changes_result_as_documented(clean):
    t = clean.truth
    full = static_stiffness(clean.displacement, clean.force)
    low = static_stiffness(clean.displacement, clean.force, window=(0.0, 2e-3))
    high = static_stiffness(clean.displacement, clean.force, window=(6e-3, 8e-3))
    assert low.Ks == pytest.approx(t["k1"] + t["k3"] * cubic_ls_slope(0, 2e-3), rel=0.005)
    assert high.Ks == pytest.approx(t["k1"] + t["k3"] * cubic_ls_slope(6e-3, 8e-3), rel=0.005)
    assert low.Ks < full.Ks < high.Ks  # progressive stiffening
    assert low.n_points == 41 and low.window == pytest.approx((0.0, 2e-3))
    assert low.nonlinearity < full.nonlinearity


def test_branch_option_changes_result_as_documented(clean):
    t = clean.truth
    X, H = t["x_max"], t["H"]
    w = (0.0, X / 2)
    load = static_stiffness(clean.displacement, clean.force, window=w)
    unload = static_stiffness(clean.displacement, clean.force, window=w, branch="unloading")
    mean = static_stiffness(clean.displacement, clean.force, window=w, branch="mean")
    # unloading = loading - 4H u(1-u), u = x/X: its LS slope over u in [0, 1/2] is 4H/X * 0.5
    assert load.Ks - unload.Ks == pytest.approx(4 * H / X * quad_ls_slope(0, 0.5), rel=0.01)
    assert load.Ks - mean.Ks == pytest.approx(2 * H / X * quad_ls_slope(0, 0.5), rel=0.01)
    assert unload.branch == "unloading" and mean.branch == "mean"


def test_split_branches_loop_and_single():
    s = spring.generate_fd()
    b = split_branches(s.displacement, s.force)
    assert b.is_loop and b.turn == 160
    assert b.loading[0] == 0 and b.loading[-1] == 160 and b.unloading[-1] == s.displacement.size - 1
    single = spring.generate_fd(loop=False)
    b1 = split_branches(single.displacement)
    assert not b1.is_loop and b1.unloading.size == 0 and b1.loading.size == 161
    r = static_stiffness(single.displacement, single.force)
    assert r.hysteresis is None and not r.is_loop
    assert r.Ks == pytest.approx(KS, rel=0.01)


def test_negative_direction_loop_gives_same_stiffness():
    s = spring.generate_fd()
    r = static_stiffness(s.displacement, s.force)
    rn = static_stiffness(-s.displacement, -s.force)
    assert rn.Ks == pytest.approx(r.Ks, rel=1e-12)
    assert rn.hysteresis.energy == pytest.approx(r.hysteresis.energy, rel=1e-12)


def test_hysteresis_closed_form(clean):
    t = clean.truth
    h = static_stiffness(clean.displacement, clean.force).hysteresis
    assert h.energy == pytest.approx(2 / 3 * t["H"] * t["x_max"], rel=1e-3)
    assert h.work_loading == pytest.approx(t["work_loading"], rel=1e-3)
    assert h.relative == pytest.approx(t["energy"] / t["work_loading"], rel=2e-3)
    assert h.max_force_gap == pytest.approx(t["H"], rel=1e-3)
    assert h.at_displacement == pytest.approx(t["x_max"] / 2, abs=0.05e-3)


def test_hysteresis_noisy():
    s = spring.generate_fd()
    h = hysteresis(s.displacement, s.force)
    assert h.energy == pytest.approx(s.truth["energy"], rel=0.1)
    assert h.max_force_gap == pytest.approx(s.truth["H"], rel=0.15)


def test_nonlinear_warning():
    x = np.linspace(0, 8e-3, 81)
    f = 2e5 * x + 1e12 * x**3  # strongly progressive
    r = static_stiffness(x, f)
    assert any("deviate from the line" in w for w in r.warnings)
    assert not static_stiffness(x, 2e5 * x).warnings


# ---- bad input -------------------------------------------------------------------------------

X = np.linspace(0, 8e-3, 161)
F = 2.9e5 * X


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(window=(1.0e-3, 1.04e-3)), "holds 1 points; need at least 3"),
        (dict(window=(10e-3, 12e-3)), "outside the data"),
        (dict(at=9e-3), "outside the data range"),
        (dict(at_force=1e5), "outside the force range"),
        (dict(at=1e-3, at_force=100.0), "not both"),
        (dict(branch="up"), "unknown branch"),
        (dict(branch="unloading"), "needs a loop"),
    ],
)
def test_bad_options(kwargs, match):
    with pytest.raises(InputError, match=match):
        static_stiffness(X, F, source="fd.csv", **kwargs)


def test_window_reaching_past_data_is_clipped_with_warning():
    r = static_stiffness(X, F, window=(-1e-3, 4e-3))
    assert r.window == pytest.approx((0.0, 4e-3))
    assert any("clipped" in w for w in r.warnings)


def test_bad_columns():
    with pytest.raises(InputError, match="displacement is constant"):
        static_stiffness(np.full(10, 1e-3), np.linspace(0, 100, 10))
    with pytest.raises(InputError, match="force is constant"):
        static_stiffness(X, np.full(X.size, 5.0))
    f = F.copy()
    f[7] = np.nan
    with pytest.raises(InputError, match="non-finite value .* row 8") as e:
        static_stiffness(X, f, source="fd.csv")
    assert e.value.where == "fd.csv"
    with pytest.raises(InputError, match="161 values but force has 160"):
        static_stiffness(X, F[:-1])
    with pytest.raises(InputError, match="need at least 3"):
        static_stiffness([0, 1e-3], [0, 300.0])


def test_two_cycles_are_not_one_loop():
    x = np.concatenate([X, X[::-1][1:], X[1:]])
    with pytest.raises(InputError, match="reverses direction 2 times"):
        static_stiffness(x, 2.9e5 * x)


def test_at_force_on_non_monotonic_force():
    x = np.linspace(0, 8e-3, 161)
    f = 1e3 * np.sin(np.pi * x / 8e-3)  # rises then falls
    with pytest.raises(InputError, match="not monotonic"):
        static_stiffness(x, f, at_force=500.0)


# ---- rubber dynamics --------------------------------------------------------------------------


def test_viscous_br_from_loss_angle():
    d = rubber_dynamics(KS, factor=1.4, loss_angle=math.radians(4.0), at_frequency=10.0, form="viscous")
    assert d.Kr == pytest.approx(1.4 * KS)
    w = 2 * math.pi * 10.0
    assert d.Br == pytest.approx(1.4 * KS * math.tan(math.radians(4.0)) / w, rel=1e-12)
    assert d.Br == pytest.approx(EXAMPLE_MOUNT["Br_viscous"], rel=1e-9)
    # the loss angle of Kr + j w Br at that frequency is the one given
    assert math.degrees(math.atan2(w * d.Br, d.Kr)) == pytest.approx(4.0, rel=1e-12)
    assert d.warnings == ()


@pytest.mark.parametrize("factor, warns", [(1.1, True), (1.2, False), (1.4, False), (1.6, False), (1.7, True)])
def test_factor_warning(factor, warns):
    d = rubber_dynamics(KS, factor=factor)
    assert d.Kr == pytest.approx(factor * KS)
    assert any("1.2..1.6" in w for w in d.warnings) == warns
    assert d.Br is None


def test_chain_is_the_default_form_of_a_loss_angle():
    """A loss angle gives the causal chain with |K*| = Kr at 10 Hz (the default reference) and its
    loss angle; --damping hysteretic the loss factor tan(phi), --damping viscous the paper's Br."""
    d = rubber_dynamics(KS, loss_angle=math.radians(4.0))
    assert d.form == "chain" and d.Br is None and d.loss_factor is None and d.at_frequency == 10.0
    c = d.chain.chain
    assert abs(c.K(2 * math.pi * 10.0)) == pytest.approx(d.Kr, rel=1e-12)
    assert math.degrees(c.loss_angle) == pytest.approx(4.0, abs=0.05)
    h = rubber_dynamics(KS, loss_angle=math.radians(4.0), form="hysteretic")
    assert h.form == "hysteretic" and h.Br is None and h.at_frequency is None and h.chain is None
    assert h.loss_factor == pytest.approx(math.tan(math.radians(4.0)), rel=1e-15)
    assert rubber_dynamics(KS, loss_angle=math.radians(4.0), at_frequency=10.0, form="hysteretic").loss_factor == h.loss_factor
    v = rubber_dynamics(KS, loss_angle=math.radians(4.0), at_frequency=10.0, form="viscous")
    assert v.form == "viscous" and v.loss_factor is None
    # the two agree at the stated frequency: w Br = eta Kr
    assert 2 * math.pi * 10.0 * v.Br == pytest.approx(h.loss_factor * h.Kr, rel=1e-12)
    assert rubber_dynamics(KS).form is None


def test_damping_and_loss_factor_given_directly():
    d = rubber_dynamics(KS, damping=500.0)
    assert d.Br == 500.0 and d.loss_factor is None and d.form == "viscous" and d.warnings == ()
    d = rubber_dynamics(KS, loss_factor=0.08)
    assert d.Br is None and d.loss_factor == 0.08 and d.form == "hysteretic" and d.warnings == ()
    assert any("3..6 deg" in w for w in rubber_dynamics(KS, loss_angle=math.radians(8.0)).warnings)
    assert any("0.052..0.105" in w for w in rubber_dynamics(KS, loss_factor=0.2).warnings)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(factor=0.0), "dynamic factor must be positive"),
        (dict(factor=-1.4), "dynamic factor must be positive"),
        (dict(loss_angle=0.0, at_frequency=10.0), r"loss angle must be in \(0, 90\)"),
        (dict(loss_angle=math.radians(90.0), at_frequency=10.0), r"loss angle must be in \(0, 90\)"),
        (dict(loss_angle=math.radians(4.0), form="viscous"), "needs at_frequency"),
        (dict(loss_angle=math.radians(4.0), form="elastic"), "damping form must be one of"),
        (dict(loss_angle=math.radians(4.0), at_frequency=10.0, damping=500.0), "not loss_angle and damping"),
        (dict(damping=500.0, loss_factor=0.07), "not damping and loss_factor"),
        (dict(loss_angle=math.radians(4.0), at_frequency=0.0), "at_frequency must be positive"),
        (dict(damping=-1.0), "damping must be non-negative"),
        (dict(loss_factor=-0.1), "loss factor must be non-negative"),
    ],
)
def test_rubber_dynamics_bad_input(kwargs, match):
    with pytest.raises(InputError, match=match):
        rubber_dynamics(KS, **kwargs)


def test_rubber_dynamics_bad_ks():
    with pytest.raises(InputError, match="Ks must be positive"):
        rubber_dynamics(-1.0)


# ---- examples and plot ------------------------------------------------------------------------


def test_write_examples_roundtrip(tmp_path):
    (path,) = spring.write_examples(tmp_path)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# SYNTHETIC") and "seed=" in lines[0] and "290.3 N/mm" in lines[0]
    assert lines[1] == "displacement [mm],force [N]"
    data = np.loadtxt(path, delimiter=",", skiprows=2)
    r = static_stiffness(data[:, 0] * 1e-3, data[:, 1])
    assert r.Ks == pytest.approx(KS, rel=0.01)


def test_plot_stiffness(tmp_path):
    from hem_cli.plots.stiffness import plot_stiffness

    s = spring.generate_fd()
    for kw in ({}, {"at": 4e-3}):
        r = static_stiffness(s.displacement, s.force, window=(1e-3, 6e-3), **kw)
        out = tmp_path / f"fd{len(kw)}.png"
        plot_stiffness(r, s.displacement, s.force, out)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
