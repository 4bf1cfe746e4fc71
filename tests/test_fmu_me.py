"""`hem export fmu --kind me|both`: the model-exchange FMU, integrated by fmpy's own solvers (CVode,
a BDF method with its own step control, and forward Euler), gives the K* of `hem sweep --protocol
stepped` of the same run, as the co-simulation FMU does; its derivatives are `lp_model.rhs`'s; a
set the time domain cannot take is refused with the hint to convert it.

One FMU is built (by the CLI, `--kind both`) for the example mount with its 4 deg Maxwell chain
and the stop contact (states V, Qi, Qd, xd and ten branch states u_j) and shared by the tests."""

import ctypes
import zipfile

import numpy as np
import pytest

from conftest import digest
from export_mounts import CHAIN, EXAMPLE, write_set
from helpers import run_sine
from hem_cli.core.lp_model import rhs
from hem_cli.core.stepped import Protocol, stepped_sweep
from hem_cli.export.fmu import DEFAULT_RTOL, model_c, model_states

pytestmark = pytest.mark.slow  # the shared FMU is compiled once (sympy and cc: a few seconds)

pytest.importorskip("fmpy")


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    from typer.testing import CliRunner

    from hem_cli.cli import app

    folder = tmp_path_factory.mktemp("me")
    params = write_set(folder / "chain.yaml", CHAIN)
    path = folder / "mount.fmu"
    res = CliRunner().invoke(app, ["export", "fmu", str(params), "--kind", "both", "-o", str(path)])
    assert res.exit_code == 0, res.stderr
    assert "co-simulation and model exchange" in res.stderr
    return path


def stepped(f, X, cycles):
    rig = stepped_sweep(CHAIN, [f], [X], Protocol(dwell=cycles, measure=2))
    return rig.K_storage[0] + 1j * rig.K_loss[0]


def test_the_model_description_declares_both_interfaces_and_the_states(both):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(both)) == []
    md = read_model_description(str(both))
    assert md.modelExchange is not None and md.coSimulation is not None and md.numberOfEventIndicators == 0
    states = [d.variable.derivative.name for d in md.derivatives]
    assert states == list(model_states(CHAIN)) == ["V", "Qi", "Qd", "xd"] + [f"u{j}" for j in range(1, 11)]
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["V"] == "m3" and units["der(V)"] == "m3/s" and units["der(Qi)"] == "m3/s2" and units["u1"] == "m"
    with zipfile.ZipFile(both) as z:  # the CLI's source is the library's for the same set
        assert z.read("sources/model.c").decode() == model_c(CHAIN, md.guid, DEFAULT_RTOL, "both")
    assert "#define HEM_ME 1\n" in model_c(CHAIN, md.guid, DEFAULT_RTOL, "both")


@pytest.mark.parametrize("f,X,cycles", [(10.0, 1e-3, 4), (100.0, 1e-3, 6), (100.0, 1e-4, 6)])
def test_cvode_reproduces_the_stepped_sweep(both, f, X, cycles):
    """fmpy's CVode (rtol 1e-7), outputs 100 a period: within 0.1 % in Kd and 0.05 deg of the
    stepped test of the same run (dwell = the run's cycles, measure 2, the chain from rest in both;
    measured: 4.4e-4 and 0.03 deg at worst, 100 Hz, 0.1 mm). The plate reaches its cage in each."""
    K = run_sine(both, f, X, cycles, 100, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-7)
    K_rig = stepped(f, X, cycles)
    assert abs(abs(K) / abs(K_rig) - 1) < 1e-3 and abs(np.degrees(np.angle(K / K_rig))) < 0.05


def test_forward_euler_reproduces_the_stepped_sweep(both):
    """fmpy's forward Euler, one step an output, 2000 a period at 20 Hz and 0.1 mm (the fastest
    chain branch resolved): within 0.1 % and 0.05 deg of the stepped test; the
    co-simulation interface of the same file, 100 steps a period, too."""
    K_rig = stepped(20.0, 1e-4, 3)
    h = 1.0 / (20.0 * 2000)
    K = run_sine(both, 20.0, 1e-4, 3, 2000, fmi_type="ModelExchange", solver="Euler", step_size=h)
    assert abs(abs(K) / abs(K_rig) - 1) < 1e-3 and abs(np.degrees(np.angle(K / K_rig))) < 0.05
    K_cs = run_sine(both, 20.0, 1e-4, 3, 100, fmi_type="CoSimulation")
    assert abs(abs(K_cs) / abs(K_rig) - 1) < 1e-3 and abs(np.degrees(np.angle(K_cs / K_rig))) < 0.05


def test_get_derivatives_is_the_model(both, tmp_path):
    """Through the FMI calls (setTime, setReal of x and xdot, setContinuousStates, getDerivatives)
    at 30 seeded states: the fluid's derivatives are lp_model.rhs's (dV/dt = C2 dP2/dt), each
    branch's (x - u_j)/tau_j, to rounding; getReal of der(z) returns the same."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    md = read_model_description(str(both))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(both), unzipdir=str(tmp_path / "u")),
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    names = model_states(CHAIN)
    n = len(names)
    ptr = ctypes.POINTER(ctypes.c_double)
    nominal = np.zeros(n)
    fmu.getNominalsOfContinuousStates(nominal.ctypes.data_as(ptr), n)
    assert np.all(nominal > 0)
    rng = np.random.default_rng(32)
    p, d, chain = CHAIN, CHAIN.decoupler, CHAIN.chain
    for k in range(30):
        t = 0.01 * k
        x, xdot = rng.normal() * 1e-3, rng.normal() * 0.1
        P1, Qi, Qd, xd = rng.normal() * 2e4, rng.normal() * 1e-4, rng.normal() * 1e-4, d.gap * rng.uniform(-1.05, 1.05)
        u = x + rng.normal(size=len(chain.tau)) * 1e-4
        V = p.Ap * x - p.C1 * P1
        z = np.r_[V, Qi, Qd, xd, u]
        fmu.setTime(t)
        fmu.setReal([vr["x"], vr["xdot"]], [x, xdot])
        fmu.setContinuousStates(z.ctypes.data_as(ptr), n)
        got = np.zeros(n)
        fmu.getDerivatives(got.ctypes.data_as(ptr), n)
        ref = rhs(p, 0.0, [P1, V / p.C2, Qi, Qd, xd], xdot, 1.0)  # xdot = X w cos(0)
        want = np.r_[p.C2 * ref[1], ref[2:], (x - u) / np.asarray(chain.tau)]
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12 * np.max(np.abs(want)))
        np.testing.assert_array_equal(fmu.getReal([vr[f"der({s})"] for s in names]), got)
    fmu.terminate()
    fmu.freeInstance()


def test_a_hysteretic_rubber_is_refused_with_the_hint_to_convert(run, tmp_path):
    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    hysteretic = tmp_path / "eta.yaml"
    hysteretic.write_text(params.read_text().replace(f"Br: {EXAMPLE.Br!r} N*s/m", "loss_factor: 0.07"))
    before = digest(hysteretic)
    res = run(["export", "fmu", hysteretic, "--kind", "me", "-o", tmp_path / "eta.fmu"])
    assert res.exit_code == 3 and "loss_factor has no time-domain form" in res.stderr
    assert "hem params convert" in res.stderr and digest(hysteretic) == before
    res = run(["export", "fmu", params, "--kind", "modelexchange", "-o", tmp_path / "m.fmu"])
    assert res.exit_code == 2 and "--kind" in res.stderr
    assert not list(tmp_path.glob("*.fmu"))
