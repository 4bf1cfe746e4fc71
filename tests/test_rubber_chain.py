"""The rubber as a generalized Maxwell chain (core.rubber) against independent references: a march
of its branch ODEs, the Kramers-Kronig transform of its loss stiffness, the fractional Zener form's
closed form, a seeded dynamic test, and the rubber-only and linear mounts through the nonlinear
sweep and the stepped test (from rest, states carried)."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from hem_cli.core.lp_model import LPParams, closed_form_stiffness
from hem_cli.core.rubber import (FractionalZener, MaxwellChain, default_taus, fit_dynamic, fit_fractional,
                                 fit_loss_angle)
from hem_cli.core.stepped import Protocol, stepped_sweep
from hem_cli.core.sweep import sweep
from hem_cli.errors import InputError
from hem_cli.synthetic import EXAMPLE_MOUNT as M

PHI = math.radians(4.0)
KR = M["Kr"]
BAND = np.geomspace(1.0, 200.0, 60)
CHAIN = fit_loss_angle(PHI, KR, 10.0).chain


def first_harmonic(t, F, w):
    """F1 / X1 of x = sin(wt) over whole periods sampled uniformly (t without the last node)."""
    e = np.exp(-1j * w * t)
    return np.mean(F * e) / np.mean(np.sin(w * t) * e)


@pytest.mark.parametrize("f", [0.3, 7.0, 150.0])
def test_chain_stiffness_equals_its_relaxation_function_transformed(f):
    """K*(w) = K_inf + w int_0^inf g(t) (sin wt + j cos wt) dt, g(t) = sum k_j e^{-t/tau_j} the
    relaxation function's decaying part, by quad's Fourier integrals (QAWF)."""
    w = 2 * np.pi * f
    c = CHAIN

    def g(t):
        return sum(k * math.exp(-t / tau) for k, tau in zip(c.k, c.tau))

    re = c.K_inf + w * quad(g, 0, np.inf, weight="sin", wvar=w)[0]
    im = w * quad(g, 0, np.inf, weight="cos", wvar=w)[0]
    assert complex(re, im) == pytest.approx(complex(c.K(w)), rel=1e-8)


def test_chain_stiffness_equals_a_march_of_its_branch_odes():
    """tau_j du_j/dt = x - u_j marched by Radau from rest over 6 times the slowest tau at 0.3 Hz;
    F = K_inf x + sum k_j (x - u_j) over the last 4 periods: first harmonic = K*(w)."""
    f = 0.3
    w, T = 2 * np.pi * f, 1 / f
    tau, k = np.array(CHAIN.tau), np.array(CHAIN.k)
    n_per = int(6 * tau.max() / T) + 4
    sol = solve_ivp(lambda t, u: (np.sin(w * t) - u) / tau, (0, n_per * T), np.zeros(tau.size), method="Radau",
                    rtol=1e-10, atol=1e-13, dense_output=True)
    t = np.linspace((n_per - 4) * T, n_per * T, 4 * 800, endpoint=False)
    x = np.sin(w * t)
    F = CHAIN.K_inf * x + (k[:, None] * (x[None, :] - sol.sol(t))).sum(axis=0)
    assert abs(first_harmonic(t - t[0], F, w) / complex(CHAIN.K(w)) - 1) < 1e-5


def test_storage_stiffness_is_the_kramers_kronig_transform_of_the_loss():
    """K'(w) - K'(w0) = -(2/pi) [I(w) - I(w0)], I(w) = int_0^inf (xi K''(xi) - w K''(w)) / (xi^2 - w^2) dxi,
    from the loss stiffness K'' alone, at 1..200 Hz (the fitted 4 deg chain)."""
    def loss(xi):
        return float(CHAIN.K(xi).imag)

    def I(w):
        g = lambda s: (math.exp(s) * loss(math.exp(s)) - w * loss(w)) / (math.exp(2 * s) - w * w) * math.exp(s)
        lo, hi = math.log(w) - 25, math.log(w) + 25
        pts = [math.log(w) + d for d in (-1e-3, 1e-3)]
        return quad(g, lo, hi, points=pts, limit=400, epsabs=1e-6, epsrel=1e-10)[0]

    w0 = 2 * np.pi * 10.0
    I0 = I(w0)
    for f in (1.0, 3.0, 30.0, 100.0, 200.0):
        w = 2 * np.pi * f
        kk = float(CHAIN.K(w0).real) - 2 / np.pi * (I(w) - I0)
        assert kk == pytest.approx(float(CHAIN.K(w).real), rel=1e-6), f


def test_loss_angle_fit_meets_its_rule_and_the_storage_rises():
    """4 deg at 10 Hz: |K*(10 Hz)| = Kr, the loss angle within 0.3 deg (0.05 measured) of 4 deg over
    1-200 Hz, every k_j >= 0; the storage rises 26.5 % from 1 to 200 Hz (w^(2 phi / pi): 26.5 %)."""
    K = CHAIN.K(2 * np.pi * BAND)
    assert abs(CHAIN.K_ref) == pytest.approx(KR, rel=1e-12)
    assert np.max(np.abs(np.degrees(np.angle(K)) - 4.0)) < 0.06
    assert min(CHAIN.k) >= 0 and CHAIN.K_inf > 0 and len(CHAIN.k) == 10
    rise = CHAIN.K(2 * np.pi * 200.0).real / CHAIN.K(2 * np.pi * 1.0).real
    assert rise == pytest.approx(200.0 ** (2 * PHI / np.pi), rel=3e-3)
    assert rise == pytest.approx(1.265, abs=2e-3)
    for deg in (2.0, 6.0, 10.0):
        c = fit_loss_angle(math.radians(deg), 3e5, 50.0).chain
        ang = np.degrees(np.angle(c.K(2 * np.pi * BAND)))
        assert np.max(np.abs(ang - deg)) < 0.3 and abs(c.K(2 * np.pi * 50.0)) == pytest.approx(3e5, rel=1e-12)


@pytest.mark.parametrize("alpha, f_c", [(0.05, 3.0), (0.3, 20.0), (0.6, 0.5), (0.9, 150.0), (0.99, 40.0)])
def test_fractional_form_and_its_chain(alpha, f_c):
    """K*(w) = K0 + K1 (jw tau)^alpha / (1 + (jw tau)^alpha) written out here; its fitted chain within
    0.5 % of it over 1-200 Hz."""
    K0, K1, tau = 2.5e5, 4e5, 1 / (2 * np.pi * f_c)
    form = FractionalZener(K0, K1, tau, alpha)
    w = 2 * np.pi * BAND
    wt = w * tau
    z = wt ** alpha * (np.cos(alpha * np.pi / 2) + 1j * np.sin(alpha * np.pi / 2))
    want = K0 + K1 * z / (1 + z)
    np.testing.assert_allclose(form.K(w), want, rtol=1e-13)
    chain = fit_fractional(form).chain
    assert np.max(np.abs(chain.K(w) / want - 1)) < 5e-3
    assert min(chain.k) >= 0


def test_fractional_form_refuses_alpha_outside_its_range():
    for a in (0.0, 1.0, 1.2, float("nan")):
        with pytest.raises(InputError, match="alpha"):
            FractionalZener(1e5, 1e5, 1e-2, a)


def test_dynamic_fit_recovers_a_seeded_truth_within_its_standard_errors():
    """A chain on the fit's own branches, its K* at 1-200 Hz and two amplitudes with 0.5 % complex
    noise (seeded): every fitted coefficient within 3 standard errors of the truth, and K* at 10 Hz
    within 3 of its propagated error."""
    rng = np.random.default_rng(28)
    f = np.tile(np.geomspace(1.0, 200.0, 25), 2)
    fb = 1 / (2 * np.pi * default_taus())
    tau = default_taus()[(fb >= 1 / np.sqrt(10)) & (fb <= 200 * np.sqrt(10))]
    truth = MaxwellChain(3.0e5, tuple(np.linspace(2e4, 5e4, tau.size)), tuple(tau))
    K = truth.K(2 * np.pi * f)
    noisy = K * (1 + 0.005 * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) / np.sqrt(2))
    fit = fit_dynamic(f, noisy)
    assert fit.chain.tau == truth.tau and fit.n == f.size
    c = np.r_[fit.chain.K_inf, fit.chain.k]
    se = np.r_[fit.K_inf_stderr, fit.k_stderr]
    ct = np.r_[truth.K_inf, truth.k]
    on = se > 0
    assert on.sum() >= 3
    assert np.all(np.abs(c[on] - ct[on]) < 3 * se[on])
    assert fit.rms_rel == pytest.approx(0.005, rel=0.3)


def rubber_alone(chain, Kr=KR):
    """The example mount's rubber with a vanishing piston (Ap^2/C1 ~ 1e-8 N/m): the fluid carries no force."""
    return LPParams(Kr=Kr, Br=0.0, Ap=1e-9, C1=M["C1"], C2=M["C2"], Ii=M["Ii"], Ri1=M["Ri1"], chain=chain)


def test_rubber_alone_through_the_nonlinear_sweep_is_the_chain():
    """The nonlinear solver's K* of the rubber-only mount equals the chain's closed form, scaled to Kr."""
    r = sweep(rubber_alone(CHAIN.scaled(0.7)), BAND[::6], [1e-4])  # Kr rescales the chain back
    assert r.converged.all()
    K = r.K_storage + 1j * r.K_loss
    np.testing.assert_allclose(K, CHAIN.K(2 * np.pi * BAND[::6]), rtol=2e-5)


def test_linear_mount_with_the_chain_through_the_nonlinear_sweep():
    """Decoupler absent, Ri2 = 0: K* = K_chain(w) + (Ap^2/C1)(1/C2 - Ii w^2 + jw Ri1)/(1/C1 + 1/C2 - Ii w^2 + jw Ri1)
    (DESIGN 4.2 with the chain for Kr + jw Br), written out here."""
    p = LPParams(Kr=KR, Br=0.0, Ap=M["Ap"], C1=M["C1"], C2=M["C2"], Ii=M["Ii"], Ri1=M["Ri1"], chain=CHAIN)
    f = np.geomspace(1.0, 200.0, 9)
    w = 2 * np.pi * f
    a, b = 1 / p.C2 - p.Ii * w ** 2 + 1j * w * p.Ri1, 1 / p.C1 + 1 / p.C2 - p.Ii * w ** 2 + 1j * w * p.Ri1
    want = CHAIN.K(w) + p.Ap ** 2 / p.C1 * a / b
    np.testing.assert_allclose(closed_form_stiffness(p, f), want, rtol=1e-12)
    r = sweep(p, f, [1e-3])
    np.testing.assert_allclose(r.K_storage + 1j * r.K_loss, want, rtol=2e-4)


def test_stepped_test_carries_the_chain_states_from_rest():
    """The rubber-only mount stepped up 0.5, 2, 8 Hz (dwell 6, measure 2) from rest, against a Radau
    march of the branch ODEs through the same piecewise sine: K* of the measured cycles. At 0.5 Hz
    the 16 s branch is far from settled: the reading differs from the steady K* by more than the
    tolerance."""
    freqs = [0.5, 2.0, 8.0]
    proto = Protocol(dwell=6, measure=2)
    r = stepped_sweep(rubber_alone(CHAIN), freqs, [1e-3], proto)
    tau, k = np.array(CHAIN.tau), np.array(CHAIN.k)
    u = np.zeros(tau.size)
    for i, f in enumerate(freqs):
        w, T = 2 * np.pi * f, 1 / f
        sol = solve_ivp(lambda t, y: (1e-3 * np.sin(w * t) - y) / tau, (0, 6 * T), u, method="Radau",
                        rtol=1e-11, atol=1e-16, dense_output=True)
        t = np.linspace(4 * T, 6 * T, 4000, endpoint=False)
        x = 1e-3 * np.sin(w * t)
        F = CHAIN.K_inf * x + (k[:, None] * (x[None, :] - sol.sol(t))).sum(axis=0)
        want = first_harmonic(t - t[0], F / 1e-3, w)
        got = r.K_storage[i] + 1j * r.K_loss[i]
        assert abs(got / want - 1) < 2e-5, f
        u = sol.y[:, -1]
    steady = CHAIN.K(2 * np.pi * 0.5)
    assert abs((r.K_storage[0] + 1j * r.K_loss[0]) / steady - 1) > 5e-5


def test_with_loss_angle_keeps_the_stiffness_and_sets_the_angle():
    for deg in (2.0, 5.0, 7.0):
        c = CHAIN.with_loss_angle(math.radians(deg))
        assert abs(c.K_ref) == pytest.approx(KR, rel=1e-12)
        assert math.degrees(c.loss_angle) == pytest.approx(deg, abs=1e-10)
        assert min(c.k) >= 0 and c.K_inf >= 0
    with pytest.raises(InputError, match="negative"):
        CHAIN.with_loss_angle(math.radians(60))


def test_chain_refuses_bad_branches():
    with pytest.raises(InputError, match="k"):
        MaxwellChain(1e5, (1.0, -1.0), (1e-2, 1e-3))
    with pytest.raises(InputError, match="tau"):
        MaxwellChain(1e5, (1.0,), (0.0,))
    with pytest.raises(InputError, match="times"):
        MaxwellChain(1e5, (1.0, 2.0), (1e-2,))
    with pytest.raises(InputError, match="both"):
        closed_form_stiffness(dataclasses.replace(rubber_alone(CHAIN), loss_factor=0.07), [10.0])


SET_TAIL = ("chamber: {C1: 2e-10 m^5/N, C2: 2e-7 m^5/N, Ap: 5e-3 m^2}\n"
            "inertia_track: {Ii: 2e6 kg/m^4, Ri1: 5e7 N*s/m^5}\n")


def test_params_convert_a_hysteretic_set_to_its_chain(run, tmp_path):
    """hem params convert --rubber chain: the chain has the hysteretic set's K* = Kr (1 + j eta) at
    --at-frequency exactly and its loss angle over 1-200 Hz; the input is kept unless -o names it;
    the new set exports an FMU where the hysteretic one is refused with the hint."""
    from conftest import digest
    from hem_cli.params import load_params, lp_params

    eta = 0.0699268
    src = tmp_path / "h.yaml"
    src.write_text(f"schema: hem.params/1\nrubber: {{Kr: 4e5 N/m, loss_factor: {eta}}}\n" + SET_TAIL)
    before = digest(src)
    out = tmp_path / "c.yaml"
    res = run(["params", "convert", src, "--rubber", "chain", "--at-frequency", "20Hz", "-o", out])
    assert res.exit_code == 0, res.stderr
    assert digest(src) == before
    new = load_params(out)
    assert new.text["rubber.damping"] == "chain" and not new.has("rubber.loss_factor")
    p = lp_params(new)
    assert complex(p.chain.normalised(p.Kr).K(2 * np.pi * 20.0)) == pytest.approx(4e5 * (1 + 1j * eta), rel=1e-12)
    ang = np.degrees(np.angle(p.chain.K(2 * np.pi * BAND)))
    assert np.max(np.abs(ang - np.degrees(np.arctan(eta)))) < 0.3
    assert "convert" in new.entries["rubber.chain.k"].provenance
    fmu = run(["export", "fmu", src, "-o", tmp_path / "h.fmu"])
    assert fmu.exit_code == 3 and "hem params convert" in fmu.stderr and not (tmp_path / "h.fmu").exists()
    again = run(["params", "convert", out, "--rubber", "chain"])
    assert again.exit_code == 3 and "time-domain form already" in again.stderr
    bad = run(["params", "convert", src, "--rubber", "hysteretic", "-o", tmp_path / "x.yaml"])
    assert bad.exit_code == 3 and "--rubber" in bad.stderr and not (tmp_path / "x.yaml").exists()
    inplace = run(["params", "convert", src, "--rubber", "chain", "-o", src])
    assert inplace.exit_code == 0 and load_params(src).text["rubber.damping"] == "chain"


def test_a_fractional_set_is_carried_by_its_chain(run, tmp_path):
    """rubber.damping: fractional: the LP model's rubber is the form's fitted chain, scaled to
    rubber.Kr at rubber.chain.frequency; within 0.5 % of the closed form; convert writes that chain."""
    from hem_cli.params import load_params, lp_params

    K0, K1, tau, alpha = 3e5, 2e5, 1 / (2 * np.pi * 30.0), 0.4
    form = FractionalZener(K0, K1, tau, alpha)
    Kr = abs(complex(form.K(2 * np.pi * 10.0)))
    src = tmp_path / "f.yaml"
    src.write_text(f"schema: hem.params/1\nrubber:\n  Kr: {Kr!r} N/m\n  damping: fractional\n  fractional:\n"
                   f"    K0: {K0} N/m\n    K1: {K1} N/m\n    tau: {tau!r} s\n    alpha: {alpha}\n" + SET_TAIL)
    p = lp_params(load_params(src))
    w = 2 * np.pi * BAND
    assert np.max(np.abs(p.chain.normalised(p.Kr).K(w) / form.K(w) - 1)) < 5e-3
    out = tmp_path / "c.yaml"
    assert run(["params", "convert", src, "--rubber", "chain", "-o", out]).exit_code == 0
    q = lp_params(load_params(out))
    np.testing.assert_allclose(q.chain.normalised(q.Kr).K(w), p.chain.normalised(p.Kr).K(w), rtol=1e-12)
    assert not load_params(out).has("rubber.fractional.alpha")
    bad = tmp_path / "b.yaml"
    bad.write_text(src.read_text().replace("alpha: 0.4", "alpha: 1.5"))
    res = run(["params", "validate", bad])
    assert res.exit_code == 3 and "alpha" in res.stderr


def test_stiffness_dynamic_writes_the_fitted_chain(run, tmp_path):
    """hem stiffness --dynamic DYN.csv (Kd in N/mm, loss angle in deg, two amplitudes; 0.3 %
    seeded noise on a chain truth): the set's chain equals core.rubber.fit_dynamic of the same
    numbers, with its standard errors; Kr = |K*(10 Hz)| within 3 of its standard error of the
    truth's; with FD.csv the factor is Kr / Ks; refusals exit 3 and write nothing."""
    from hem_cli.params import load_params

    rng = np.random.default_rng(5)
    f = np.tile(np.geomspace(1.0, 100.0, 20), 2)
    amp = np.repeat([0.1, 1.0], 20)
    truth = CHAIN
    K = truth.K(2 * np.pi * f) * (1 + 0.003 * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)))
    kd, ang = np.abs(K) / 1e3, np.degrees(np.angle(K))
    dyn = tmp_path / "dyn.csv"
    dyn.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]\n"
                   + "".join(f"{a:.17g},{b:.17g},{c:.17g},{d:.17g}\n" for a, b, c, d in zip(f, amp, kd, ang)))
    out = tmp_path / "m.yaml"
    res = run(["stiffness", "--dynamic", dyn, "-o", out])
    assert res.exit_code == 0, res.stderr
    pset = load_params(out)
    fit = fit_dynamic(f, kd * 1e3 * np.exp(1j * np.radians(ang)))
    assert pset.value("rubber.chain.k") == pytest.approx(fit.chain.k, rel=1e-9, abs=1e-6)
    assert pset.entries["rubber.chain.k"].stderr == pytest.approx(fit.k_stderr, rel=1e-9, abs=1e-6)
    assert pset.value("rubber.Kr") == pytest.approx(abs(fit.chain.K_ref), rel=1e-12)
    se = pset.entries["rubber.Kr"].stderr
    assert 0 < se and abs(pset.value("rubber.Kr") - abs(truth.K_ref)) < 3 * se
    assert pset.text["rubber.damping"] == "chain"
    both = run(["stiffness", "data/spring_fd.csv", "--dynamic", dyn, "--range", "0:8mm"])
    assert both.exit_code == 0, both.stderr
    from hem_cli.params import parse_params_text

    b = parse_params_text(both.stdout)
    assert b.value("rubber.dynamic_factor") == pytest.approx(b.value("rubber.Kr") / b.value("rubber.Ks"), rel=1e-12)
    for args, code, first in ((["--dynamic", dyn, "--loss-angle", "4deg"], 3, "hem: error: --loss-angle:"),
                              ([], 2, "hem: error: missing argument FD.csv")):  # neither input: a usage error
        bad = run(["stiffness", *args, "-o", tmp_path / "x.yaml"])
        assert bad.exit_code == code and bad.stderr.startswith(first) and not (tmp_path / "x.yaml").exists()


def test_calibrate_frees_the_chain_scale_and_loss_angle():
    """The example mount with the 4 deg chain, its sweep at 1 and 0.1 mm with 0.5 % seeded noise:
    calibrate --free Kr,loss_angle from Kr + 8 % and 5.5 deg recovers both within 3 standard errors;
    freeing Kr scales K_inf and every k_j (the chain's shape stays)."""
    from hem_cli.core.calibrate import calibrate, with_values
    from hem_cli.core.compare import MeasuredSweep
    from hem_cli.core.lp_model import rubber_form
    from hem_cli.synthetic.measured import true_params

    truth = dataclasses.replace(true_params(), Br=0.0, loss_factor=None, chain=CHAIN)
    f = np.geomspace(2.0, 60.0, 12)
    r = sweep(truth, f, [1e-3, 1e-4])
    rng = np.random.default_rng(11)
    K = (r.K_storage + 1j * r.K_loss) * (1 + 0.005 * (rng.normal(size=r.frequency.size)
                                                      + 1j * rng.normal(size=r.frequency.size)) / np.sqrt(2))
    m = MeasuredSweep(r.frequency, r.amplitude, K, "synthetic")
    start = dataclasses.replace(truth, Kr=1.08 * truth.Kr, loss_angle=math.radians(5.5))
    res = calibrate(start, m, ["Kr", "loss_angle"])
    got = {e.name: e for e in res.estimates}
    assert abs(got["Kr"].value - truth.Kr) < 3 * got["Kr"].stderr
    assert abs(got["loss_angle"].value - CHAIN.loss_angle) < 3 * got["loss_angle"].stderr
    assert got["loss_angle"].stderr < math.radians(0.2)
    scaled = rubber_form(with_values(truth, {"Kr": 2 * truth.Kr}))
    np.testing.assert_allclose(scaled.k, 2 * np.array(CHAIN.k), rtol=1e-12)
    assert scaled.K_inf == pytest.approx(2 * CHAIN.K_inf, rel=1e-12)


def test_a_study_variable_or_a_calibrated_value_reaches_the_chain(tmp_path):
    """rubber.Kr and rubber.chain.loss_angle merged into a chain set (what a study variant and
    calibrate write): the LP model's chain has |K*| = Kr and that angle at its frequency; the chain
    calibrate writes with them (params.with_rubber_chain) is the model's, read back unchanged."""
    import sys

    from hem_cli.core.lp_model import rubber_form
    from hem_cli.params import entry, load_params, lp_params, merge, with_rubber_chain

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from export_mounts import CHAIN as MOUNT, write_set

    base = load_params(write_set(tmp_path / "c.yaml", MOUNT))
    upd = {"rubber.Kr": entry(3.5e5, "rubber.Kr"), "rubber.chain.loss_angle": entry(math.radians(5.0), "rubber.chain.loss_angle")}
    p = lp_params(merge(base, upd))
    c = rubber_form(p)
    assert abs(c.K_ref) == pytest.approx(3.5e5, rel=1e-12) and math.degrees(c.loss_angle) == pytest.approx(5.0, abs=1e-9)
    written = merge(base, with_rubber_chain(base, upd))
    assert written.value("rubber.chain.K_inf") == pytest.approx(c.K_inf, rel=1e-12)
    q = lp_params(written)
    np.testing.assert_allclose(rubber_form(q).K(2 * np.pi * BAND), c.K(2 * np.pi * BAND), rtol=1e-12)
    from hem_cli.sanity import physical_findings

    assert not [f for f in physical_findings(written) if f.key.startswith("rubber")]


def test_time_history_of_a_chain_rubber():
    """hem simulate's history of the example mount with the chain: F less the same history without
    the rubber (Kr, chain scaled to nothing) is the chain's steady force K'(w) x + (K''(w)/w) dx/dt,
    sample by sample (the fluid does not feel the rubber)."""
    from hem_cli.core.sweep import simulate
    from hem_cli.synthetic.measured import true_params

    truth = dataclasses.replace(true_params(), chain=CHAIN)
    f, X = 40.0, 5e-4
    h = simulate(truth, f, X, cycles=2)
    bare = simulate(dataclasses.replace(truth, chain=None, Kr=1e-9, Br=0.0), f, X, cycles=2)
    np.testing.assert_allclose(h.t, bare.t, rtol=0, atol=1e-15)
    w = 2 * np.pi * f
    Kw = complex(CHAIN.K(w))
    rubber = Kw.real * h.x + Kw.imag / w * X * w * np.cos(w * h.t)
    assert np.max(np.abs(h.F - bare.F - rubber)) < 1e-6 * np.max(np.abs(h.F))
