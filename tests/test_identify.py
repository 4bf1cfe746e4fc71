"""Identification of inertia and resistances: recovery from SYNTHETIC noisy data, honest
uncertainty, derivative bias, identifiability warnings, bad input, cross-check formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hem_cli.core.identify import (Record, decoupler_mass_estimate, flow_from_displacement, identify,
                                   resample_uniform, track_geometry_estimate)
from hem_cli.errors import InputError
from hem_cli.synthetic import EXAMPLE_MOUNT
from hem_cli.synthetic import identify as syn

KINDS = ("inertia-track", "decoupler")


@pytest.fixture(scope="module")
def clean():
    return {k: syn.clean_records(k) for k in KINDS}


def noisy(clean_recs, seed):
    rng = np.random.default_rng(seed)
    out = []
    for c in clean_recs:
        n = syn.add_noise(c, rng)
        out.append(Record(c.t, n["dp"], n["q"], f"level{len(out) + 1}"))
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_recovers_truth_three_levels(clean, kind):
    res = identify(noisy(clean[kind], 1), kind)
    truth = syn.truth(kind)
    tol = dict(zip(truth, (0.02, 0.05, 0.10)))
    assert [e.name for e in res.estimates] == list(truth)
    for e in res.estimates:
        assert abs(e.value / truth[e.name] - 1) < tol[e.name], e
        assert abs(e.value - truth[e.name]) < 3 * e.stderr, e
        assert e.identifiable and not e.fixed
    assert res.warnings == ()
    assert res.r2 > 0.999 and res.nrmse < 0.03
    assert res.n_records == 3 and res.n_samples == 3 * 20000
    assert res.correlation.shape == (3, 3) and abs(res.correlation[1, 2]) > 0.5  # R1, R2 correlated
    assert len(res.predicted) == 3 and res.predicted[0].shape == res.measured[0].shape


@pytest.mark.parametrize("kind", KINDS)
def test_interval_coverage_50_draws(clean, kind):
    """95 % intervals must cover the truth 90-99 % of the time (OLS errors would cover far less)."""
    truth = np.array(list(syn.truth(kind).values()))
    hits = []
    z = []
    for k in range(50):
        res = identify(noisy(clean[kind], 1000 + k), kind)
        lo = np.array([e.ci95[0] for e in res.estimates])
        hi = np.array([e.ci95[1] for e in res.estimates])
        hits.append((lo <= truth) & (truth <= hi))
        z.append((np.array([e.value for e in res.estimates]) - truth) / [e.stderr for e in res.estimates])
    cover = np.mean(hits, axis=0)
    assert 0.90 <= np.mean(hits) <= 0.99, cover
    assert np.all(cover >= 0.86), cover
    # the reported standard error matches the scatter of the estimates (within sampling error)
    rms_z = np.sqrt(np.mean(np.square(z), axis=0))
    assert np.all((rms_z > 0.7) & (rms_z < 1.35)), rms_z


def test_ols_would_be_overconfident(clean):
    """The residual autocorrelation is real: iid OLS errors of the same regression are several
    times smaller than the block errors that pass the coverage test above."""
    from hem_cli.core.identify import _design

    r = noisy(clean["inertia-track"], 3)[2]
    res = identify([r], "inertia-track", fit_offset=False, window=0.01)
    a, _ = _design(r.t, r.dp, r.q, r.t[1] - r.t[0], "integral", 50)
    x, y = a[:3].T, a[3]
    beta, *_ = np.linalg.lstsq(x, y, rcond=None)
    e = y - x @ beta
    ols_se = np.sqrt(np.diag(np.linalg.inv(x.T @ x)) * (e @ e) / (y.size - 3))
    assert np.all(np.array([q.stderr for q in res.estimates]) > 3 * ols_se)


def test_bootstrap_agrees_with_sandwich(clean):
    recs = noisy(clean["inertia-track"], 5)
    a = identify(recs, "inertia-track")
    b = identify(recs, "inertia-track", stderr="bootstrap", seed=1)
    c = identify(recs, "inertia-track", stderr="bootstrap", seed=1)
    assert [e.stderr for e in b.estimates] == [e.stderr for e in c.estimates]  # seeded
    for ea, eb in zip(a.estimates, b.estimates):
        assert ea.value == eb.value
        assert 0.6 < eb.stderr / ea.stderr < 1.6
    assert "bootstrap" in b.stderr_method


@pytest.mark.parametrize("kind", KINDS)
def test_derivative_method_is_biased(clean, kind):
    recs = noisy(clean[kind], 2)
    name = syn.truth(kind)
    inertia = list(name)[0]
    truth = name[inertia]
    err_int = abs(identify(recs, kind)[inertia].value / truth - 1)
    err_sg = abs(identify(recs, kind, "derivative")[inertia].value / truth - 1)
    err_cd = abs(identify(recs, kind, "derivative", sg_window=3)[inertia].value / truth - 1)
    assert err_int < 0.002
    assert err_sg > 0.02 and err_sg > 20 * err_int
    assert err_cd > 0.02 and err_cd > 20 * err_int


def test_central_difference_underestimates_inertia(clean):
    res = identify(noisy(clean["inertia-track"], 2), "inertia-track", "derivative", sg_window=3)
    assert res["Ii"].value < 0.95 * EXAMPLE_MOUNT["Ii"]


def test_single_sine_is_not_identifiable():
    c = syn.simulate_sine("inertia-track", 50e3, 10.0)
    n = syn.add_noise(c, np.random.default_rng(0))
    res = identify([Record(c.t, n["dp"], n["q"])], "inertia-track")
    assert res["Ii"].identifiable
    assert not res["Ri1"].identifiable and not res["Ri2"].identifiable
    assert any("Ri1 is not identifiable" in w for w in res.warnings)
    assert any("amplitude diversity" in w for w in res.warnings)
    assert res.amplitude_diversity < 0.05
    # fixing Ri2 makes the rest identifiable again, and Ri1 absorbs the quadratic loss as the
    # describing function says: R_eq = Ri1 + 8/(3 pi) Ri2 A for a flow amplitude A
    fx = identify([Record(c.t, n["dp"], n["q"])], "inertia-track", fixed={"Ri2": 0.0})
    assert fx["Ri2"].fixed and fx["Ri2"].value == 0.0 and fx["Ri2"].stderr == 0.0
    amp = np.max(np.abs(c.q[c.q.size // 2:]))
    r_eq = EXAMPLE_MOUNT["Ri1"] + 8 / (3 * np.pi) * EXAMPLE_MOUNT["Ri2"] * amp
    assert fx["Ri1"].identifiable and fx["Ri1"].value == pytest.approx(r_eq, rel=0.03)
    assert math.isnan(fx.correlation[2, 1])


def test_fixed_true_value_fits_the_rest(clean):
    res = identify(noisy(clean["decoupler"], 4), "decoupler", fixed={"Rd2": EXAMPLE_MOUNT["Rd2"]})
    assert abs(res["Rd1"].value / EXAMPLE_MOUNT["Rd1"] - 1) < 0.01
    assert abs(res["Id"].value / EXAMPLE_MOUNT["Id"] - 1) < 0.01


def test_pressure_offset_is_absorbed(clean):
    recs = [Record(r.t, r.dp + 3000.0 * (i + 1), r.q) for i, r in enumerate(noisy(clean["inertia-track"], 6))]
    res = identify(recs, "inertia-track")
    assert np.allclose(res.offsets, [3000.0, 6000.0, 9000.0], atol=50.0)
    assert abs(res["Ii"].value / EXAMPLE_MOUNT["Ii"] - 1) < 0.02


def test_gram_solution_equals_svd_lstsq(clean):
    recs = noisy(clean["inertia-track"], 7)[:1]
    res = identify(recs, "inertia-track", fit_offset=False, window=0.01)
    # independent oracle: plain box-of-box design at full size, scaled SVD lstsq
    from hem_cli.core.identify import _design
    r = recs[0]
    a, _ = _design(r.t, r.dp, r.q, r.t[1] - r.t[0], "integral", 50)
    x = a[:3].T
    d = np.linalg.norm(x, axis=0)
    beta = np.linalg.lstsq(x / d, a[3], rcond=None)[0] / d
    assert np.allclose([e.value for e in res.estimates], beta, rtol=1e-9)


def test_inputs_from_pressures_and_resampling(clean):
    c = clean["inertia-track"][0]
    r = Record.from_pressures(c.t, c.p1, c.p2, c.q)
    assert np.allclose(r.dp, c.p1 - c.p2)
    t = np.sort(np.concatenate([c.t[::2], c.t[1::2] + 1e-5]))
    tu, q = resample_uniform(t, np.interp(t, c.t, c.q))
    assert np.allclose(np.diff(tu), np.diff(tu)[0]) and q.shape == tu.shape


def test_flow_from_displacement():
    t = np.arange(5000) / 5000.0
    w = 2 * np.pi * 10
    ap, c1 = EXAMPLE_MOUNT["Ap"], EXAMPLE_MOUNT["C1"]
    x = 1e-3 * np.sin(w * t)
    p1 = 2e4 * np.cos(w * t)
    q = flow_from_displacement(t, x, p1, ap, c1)
    exact = ap * 1e-3 * w * np.cos(w * t) + c1 * 2e4 * w * np.sin(w * t)
    assert np.allclose(q[1:-1], exact[1:-1], rtol=0, atol=2e-3 * np.abs(exact).max())
    qs = flow_from_displacement(t, x, p1, ap, c1, sg_window=11)
    assert np.allclose(qs[10:-10], exact[10:-10], atol=1e-4 * np.abs(exact).max())


def test_geometry_cross_checks():
    g = track_geometry_estimate(0.2, 1e-4, 1070.0, 0.005)
    assert g.Ii == pytest.approx(1070 * 0.2 / 1e-4)
    r = math.sqrt(1e-4 / math.pi)
    assert g.Ri1 == pytest.approx(8 * 0.005 * 0.2 / (math.pi * r**4))
    assert decoupler_mass_estimate(0.013, 1e-3).Id == pytest.approx(1.3e4)
    with pytest.raises(InputError, match="length must be a positive"):
        track_geometry_estimate(-1, 1e-4, 1070, 0.005)


# ---------------------------------------------------------------- bad input
@pytest.fixture(scope="module")
def good(clean):
    return noisy(clean["inertia-track"], 9)[2]


def test_decreasing_time(good):
    t = good.t.copy()
    t[100], t[101] = t[101], t[100]
    with pytest.raises(InputError, match="time decreases at sample 101") as e:
        identify([Record(t, good.dp, good.q, "rig.csv")])
    assert e.value.where == "rig.csv"


def test_duplicated_time(good):
    t = good.t.copy()
    t[51] = t[50]
    with pytest.raises(InputError, match="time is duplicated at sample 51"):
        identify([Record(t, good.dp, good.q)])


def test_non_uniform_time(good):
    t = good.t * (1 + 0.2 * good.t)  # slowly stretching step
    with pytest.raises(InputError, match="sampling is not uniform") as e:
        identify([Record(t, good.dp, good.q)])
    assert "resample" in e.value.hint


def test_too_short(good):
    n = 5000  # 1 s at 5 kHz < 3 periods of 1 Hz
    with pytest.raises(InputError, match=r"record is 0.9998 s long, shorter than 3 periods .* 1 Hz"):
        identify([Record(good.t[:n], good.dp[:n], good.q[:n])])
    # ... but fine when the band starts at 20 Hz
    identify([Record(good.t[:n], good.dp[:n], good.q[:n])], min_frequency=20.0)


def test_zero_flow(good):
    with pytest.raises(InputError, match="flow q is zero throughout"):
        identify([Record(good.t, good.dp, np.zeros_like(good.q))])


def test_unknown_fixed_name(good):
    with pytest.raises(InputError, match="fixed names unknown parameter 'Rd2'; inertia-track has Ii, Ri1, Ri2") as e:
        identify([good], fixed={"Rd2": 0.0})
    with pytest.raises(InputError) as e:
        identify([good], fixed={"ri2": 0.0})
    assert "did you mean 'Ri2'" in e.value.hint


def test_other_bad_inputs(good):
    with pytest.raises(InputError, match="unknown kind"):
        identify([good], kind="track")
    with pytest.raises(InputError, match="unknown method"):
        identify([good], method="spline")
    with pytest.raises(InputError, match="all three parameters are fixed"):
        identify([good], fixed={"Ii": 1.0, "Ri1": 1.0, "Ri2": 1.0})
    with pytest.raises(InputError, match="no records"):
        identify([])
    with pytest.raises(InputError, match="equal length"):
        identify([Record(good.t, good.dp[:-1], good.q)])
    bad = good.dp.copy()
    bad[7] = np.nan
    with pytest.raises(InputError, match="dp is not finite at sample 7"):
        identify([Record(good.t, bad, good.q)])


@pytest.mark.slow
def test_write_examples(tmp_path):
    import pandas as pd

    paths = syn.write_examples(tmp_path)
    assert sorted(p.name for p in paths) == sorted(
        [f"track_level{i}.csv" for i in (1, 2, 3)] + [f"decoupler_level{i}.csv" for i in (1, 2, 3)])
    for p in paths:
        assert p.stat().st_size < 1_000_000
        assert p.read_text().startswith("# SYNTHETIC")
    recs = []
    for i in (1, 2, 3):
        df = pd.read_csv(tmp_path / f"track_level{i}.csv", comment="#")
        assert list(df.columns) == ["time [s]", "p1 [kPa]", "p2 [kPa]", "q [cm^3/s]"]
        recs.append(Record.from_pressures(df["time [s]"].to_numpy(), df["p1 [kPa]"].to_numpy() * 1e3,
                                          df["p2 [kPa]"].to_numpy() * 1e3, df["q [cm^3/s]"].to_numpy() * 1e-6))
    res = identify(recs)
    for e in res.estimates:
        assert abs(e.value - EXAMPLE_MOUNT[e.name]) < 3 * e.stderr


@pytest.mark.slow
def test_synthetic_levels_make_quadratic_terms_matter():
    for kind, lo in (("inertia-track", 0.3), ("decoupler", 0.15)):
        rows = syn.level_summary(kind)
        assert rows[-1]["r2q_over_r1"] > lo  # R2 |Q| is tens of percent of R1 at RMS flow
    assert max(r["max_xd_over_gap"] for r in syn.level_summary("decoupler")) < 1.0  # plate in its gap


def test_plot(clean, tmp_path):
    from hem_cli.plots.identify import plot_identification

    recs = noisy(clean["decoupler"], 1)
    res = identify(recs, "decoupler")
    out = tmp_path / "id.png"
    plot_identification(res, recs, out)
    assert out.stat().st_size > 10_000
