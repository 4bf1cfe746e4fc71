"""The chamber wall's Maxwell chain (chamber.C1_chain, core.wall): its complex stiffness, the linear
mount's closed form with the complex C1 against a Radau march of lp_model.rhs with the wall's branch
states, the fit from pressure-volume data at several frequencies. (The nonlinear model with the
wall's branch states: tests/test_wall_chain.py.)"""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hem_cli.core import lp_model as lm
from hem_cli.core.wall import WallChain, chain_stiffness, default_taus, fit_wall_chain, scaled_chain
from hem_cli.errors import InputError
from hem_cli.synthetic.measured import hysteretic_params

EXAMPLE = hysteretic_params()  # the example mount with its rubber hysteretic
C1 = EXAMPLE.C1
# a wall that stiffens by 30 % between 1 and 100 Hz: branches at 10 ms and 1 ms of 15 % of 1/C1 each
WALL = WallChain(k=(0.15 / C1, 0.15 / C1), tau=(1e-2, 1e-3))
LINEAR = replace(EXAMPLE, Ri2=0.0, loss_factor=None, Br=300.0, decoupler=None, wall=WALL)
LINEAR_FREE_PLATE = replace(LINEAR, decoupler=replace(EXAMPLE.decoupler, Rd2=0.0, E=0.0, contact="resistance",
                                                          gap=1.0))  # free throughout


def test_chain_stiffness_limits_and_loss():
    """K_w* = 1/C1 at rest, 1/C1 + sum k_j far above the branches; each branch's loss peaks at
    w tau = 1 with k/2 (a Debye peak)."""
    K = chain_stiffness(C1, WALL, np.array([1e-6, 1e9]))
    assert K.real == pytest.approx([1 / C1, 1.3 / C1], rel=1e-6)
    one = WallChain(k=(2.0e9,), tau=(1e-3,))
    assert chain_stiffness(C1, one, 1e3).imag == pytest.approx(1.0e9, rel=1e-12)
    assert chain_stiffness(C1, None, 10.0) == pytest.approx(1 / C1)


def _steady_start(p, w, X):
    """The linear steady state at t = 0 (phasors, x = X sin wt): P1, P2, Qi[, Qd, xd], sigma_j."""
    ph = lm.linear_phasors(p, w)
    P1, Qi = ph[0] * X, ph[1] * X
    Kw = chain_stiffness(p.C1, p.wall, w)
    Vw = P1 / Kw
    sig = [k * 1j * w * t / (1 + 1j * w * t) * Vw for k, t in zip(p.wall.k, p.wall.tau)]
    P2 = (p.Ap * X - Vw) / p.C2
    z = [P1, P2, Qi] + ([ph[2] * X, ph[3] * X] if p.decoupler is not None else []) + sig
    return np.array([v.imag for v in z]), np.array([abs(v) for v in z])


@pytest.mark.parametrize("p,f", [(LINEAR, 3.0), (LINEAR, 12.0), (LINEAR, 80.0), (LINEAR_FREE_PLATE, 40.0)],
                         ids=["track-3Hz", "track-12Hz", "track-80Hz", "free-plate-40Hz"])
def test_closed_form_with_complex_C1_against_a_march_of_the_wall_states(p, f):
    """From its linear steady state, Radau on lp_model.rhs (with the wall's branch states) returns
    after a period, and K* over that period is the closed form's with C1 = 1/K_w*(w) (1e-6)."""
    w, X = 2 * np.pi * f, 1e-4
    y0, scale = _steady_start(p, w, X)
    sol = solve_ivp(lambda t, y: lm.rhs(p, t, y, X, w), (0, 1 / f), y0, method="Radau", rtol=1e-10,
                    atol=1e-12 * scale, dense_output=True)
    assert np.max(np.abs(sol.y[:, -1] - y0) / scale) < 1e-6
    t = np.linspace(0, 1 / f, 4001)[:-1]
    Y = sol.sol(t)
    x, xdot = X * np.sin(w * t), X * w * np.cos(w * t)
    F = lm.force(p, t, x, xdot, Y[0], Y[1], *((Y[3], Y[4]) if p.decoupler is not None else ()))
    K = np.mean(F * np.exp(-1j * w * t)) / np.mean(x * np.exp(-1j * w * t))
    Kc = lm.closed_form_stiffness(p, [f])[0]
    assert K == pytest.approx(Kc, rel=1e-6)
    K_static = lm.closed_form_stiffness(replace(p, wall=None), [f])[0]
    assert abs(Kc / K_static - 1) > 1e-4  # the wall shows


def test_sweep_linear_takes_the_chain():
    from hem_cli.core.sweep import sweep

    f = np.array([2.0, 10.0, 50.0])
    r = sweep(replace(EXAMPLE, wall=WALL), f, [1e-3], linear=True)
    K = lm.closed_form_stiffness(replace(EXAMPLE, wall=WALL), f, force_linear=True)
    assert r.K_dyn == pytest.approx(np.abs(K), rel=1e-12)


def test_bad_chains_are_refused():
    for chain, match in ((WallChain(k=(1.0,), tau=(1.0, 2.0)), "as many"), (WallChain(k=(-1.0,), tau=(1.0,)), ">= 0"),
                         (WallChain(k=(1.0,), tau=(0.0,)), "> 0")):
        with pytest.raises(InputError, match=match):
            lm.validate_params(replace(EXAMPLE, wall=chain))


def _seeded_data(seed=28, noise=0.01, f=np.geomspace(0.5, 300, 16)):
    tau = default_taus(f.min(), f.max())
    rng = np.random.default_rng(seed)
    k = np.where(rng.random(tau.size) < 0.6, rng.uniform(0.02, 0.2, tau.size) / C1, 0.0)
    truth = WallChain(tuple(k), tuple(tau))
    K = chain_stiffness(C1, truth, 2 * np.pi * f)
    return f, K * (1 + noise * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) / np.sqrt(2)), truth


@pytest.mark.parametrize("seed", [28, 29, 30])
def test_fit_recovers_a_seeded_wall(seed):
    """Noisy (1 %) complex P/V at 16 frequencies of a seeded chain on the fit's own tau grid: the
    fitted K_w* is within 1.5 % of the truth over the band, and each k_j within 3 of its standard
    errors (plus 1 % of 1/C1, the noise's own reach) of the truth with C1 given; with C1 fitted too,
    K_w* within 1.5 % (K_inf and the slowest branches trade: the data do not reach rest)."""
    f, K, truth = _seeded_data(seed)
    for given in (C1, None):
        fit = fit_wall_chain(f, K, C1=given)
        w = 2 * np.pi * np.geomspace(f.min(), f.max(), 50)
        assert np.max(np.abs(chain_stiffness(fit.C1, fit.chain, w) / chain_stiffness(C1, truth, w) - 1)) < 0.015
        assert fit.rms_rel < 0.02 and not fit.warnings
        if given is None:  # K_inf trades with the branches slower than the data: only K_w* in the band
            continue
        err = np.abs(np.array(fit.chain.k) - np.array(truth.k))
        assert np.all(err <= 3 * np.array(fit.k_stderr) + 0.01 / C1)


def test_fit_refuses_a_swelling_wall_of_the_wrong_sign():
    f, K, _ = _seeded_data()
    with pytest.raises(InputError, match="storage"):
        fit_wall_chain(f, -K)


def test_wall_from_the_rubber_chain_has_the_rubber_loss_angle():
    """A wall scaled from a rubber chain (K_inf, k_j, tau_j): its loss angle at every frequency is
    the rubber's, and its stiffness at rest 1/C1."""
    K_inf, k, tau = 3.9e5, np.array([2e4, 3e4, 1e4]), np.array([1e-1, 1e-2, 1e-3])
    wall = scaled_chain(C1, K_inf, k, tau)
    w = 2 * np.pi * np.geomspace(0.1, 1000, 20)
    rubber = K_inf + np.sum(k[None, :] * 1j * w[:, None] * tau / (1 + 1j * w[:, None] * tau), axis=1)
    assert np.angle(chain_stiffness(C1, wall, w)) == pytest.approx(np.angle(rubber), abs=1e-12)
    assert chain_stiffness(C1, wall, 1e-9).real == pytest.approx(1 / C1)


def _dynamic_csv(path, f, K, header="frequency [Hz],pressure [kPa],volume [mm^3],phase [deg]"):
    P = np.full(f.size, 20e3)
    rows = [f"{a:.10g},{b / 1e3:.10g},{c * 1e9:.12g},{d:.10g}" for a, b, c, d in
            zip(f, P, P / np.abs(K), np.degrees(np.angle(K)))]
    path.write_text("# a chamber rig: sine pressure amplitudes and the volume's lag\n" + header + "\n"
                    + "\n".join(rows) + "\n")
    return path


def test_cli_chamber_fits_the_wall_chain(run, tmp_path):
    """`hem chamber --pv-dynamic` writes the library's fit (C1 of the set kept), and the written
    set's linear sweep is the closed form with that chain."""
    from hem_cli.params import load_params, lp_params

    src = tmp_path / "base.yaml"
    src.write_text("schema: hem.params/1\nmount: {name: wall}\nchamber:\n  C1: {value: 1.6e-10, unit: m^5/N}\n")
    f, K, truth = _seeded_data(31)
    data = _dynamic_csv(tmp_path / "pvf.csv", f, K)
    out = tmp_path / "out.yaml"
    r = run(["chamber", "--params", src, "--pv-dynamic", data, "-o", out])
    assert r.exit_code == 0, r.stderr
    pset = load_params(out)
    fit = fit_wall_chain(f, K, C1=C1)
    assert pset.value("chamber.C1_chain.k") == pytest.approx(fit.chain.k, rel=1e-6, abs=1e-6 / C1)
    assert pset.value("chamber.C1_chain.tau") == pytest.approx(fit.chain.tau, rel=1e-12)
    assert pset.value("chamber.C1") == C1
    assert "chamber.C1_chain.k" in pset.entries and pset.entries["chamber.C1_chain.k"].stderr is not None


@pytest.mark.parametrize("header,rows,match", [
    ("frequency [Hz],pressure [kPa],volume [mm^3]", None, "no phase"),
    ("frequency [Hz],pressure [kPa],volume [mm^3],phase [deg]", ["10,20,3000,95"], "90 deg"),
    ("frequency [Hz],pressure [kPa],volume [mm^3],phase [deg]", ["10,20,-3000,5", "20,20,3000,5"], "positive"),
    ("frequency [Hz],pressure,volume [mm^3],phase [deg]", ["10,20,3000,5", "20,20,3000,5"], "unit"),
])
def test_cli_chamber_bad_dynamic_data(run, tmp_path, header, rows, match):
    data = tmp_path / "pvf.csv"
    data.write_text(header + "\n" + "\n".join(rows or ["10,20,3000", "20,20,3000"]) + "\n")
    out = tmp_path / "out.yaml"
    out.write_text("schema: hem.params/1\nmount: {name: keep-me}\n")
    before = out.read_bytes()
    r = run(["chamber", "--pv-dynamic", data, "-o", out])
    assert r.exit_code == 3, r.stderr
    assert r.stderr.startswith("hem: error:") and match in r.stderr
    assert out.read_bytes() == before


def test_bundled_dynamic_data_recover_the_synthetic_wall(tmp_path):
    """data/chamber_pv_dynamic.csv is what synthetic.wall writes, and its fit (C1 given) is within
    1 % of the true K_w* over 1-200 Hz."""
    from conftest import ROOT
    from hem_cli.steps.compliance import read_pv_dynamic
    from hem_cli.synthetic import wall

    path = ROOT / "data" / "chamber_pv_dynamic.csv"
    assert wall.write_examples(tmp_path)[0].read_text() == path.read_text()
    f, K = read_pv_dynamic(str(path), {})
    fit = fit_wall_chain(f, K, C1=wall.C1)
    w = 2 * np.pi * np.geomspace(1, 200, 100)
    assert np.max(np.abs(chain_stiffness(wall.C1, fit.chain, w) / chain_stiffness(wall.C1, wall.TRUTH, w) - 1)) < 0.01
