"""`hem export fmu`: the generated C equals the model's equations to rounding, and the FMU, run
by fmpy as an importer, validates, reproduces `hem sweep` at 1, 10 and 100 Hz at 1 mm and 0.1 mm
for each contact law, and runs a band-limited random displacement stably and as a Radau
integration of `lp_model.rhs` does."""

import ctypes
import dataclasses
import json
import subprocess
import zipfile

import numpy as np
import pytest

from conftest import digest
from export_mounts import CHAIN, EXAMPLE, LAWS, write_set
from hem_cli.core.lp_model import force, rhs
from hem_cli.core.stepped import Protocol, stepped_sweep
from hem_cli.core.sweep import sweep
from hem_cli.export.equations import c_source, parameters
from hem_cli.export.fmu import build_fmu
from helpers import run_sine

pytestmark = pytest.mark.slow  # each test compiles an FMU and runs it through fmpy

pytest.importorskip("fmpy")
NO_DECOUPLER = dataclasses.replace(EXAMPLE, decoupler=None)
CASES = {**LAWS, "none": NO_DECOUPLER}


def compiled(p, folder):
    """The generated model functions of `p`, compiled on their own and loaded by ctypes."""
    contact = None if p.decoupler is None else p.decoupler.contact
    src = folder / "model.c"
    src.write_text("#include <math.h>\n" + c_source(contact) + """
void rhs(const double *p, double x, const double *z, double *dz) { hem_rhs(p, x, z, dz); }
void jac(const double *p, double x, const double *z, double *J) { hem_jacobian(p, x, z, J); }
void out(const double *p, double x, double xdot, const double *z, double *y) { hem_outputs(p, x, xdot, z, y); }
""")
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", str(src), "-o", str(folder / "model.so"), "-lm"], check=True)
    lib = ctypes.CDLL(str(folder / "model.so"))
    ptr = ctypes.POINTER(ctypes.c_double)
    par = np.array([q.value for q in parameters(p)])
    n = 2 if p.decoupler is None else 4

    def call(name, x, z, xdot=None, size=None):
        z = np.ascontiguousarray(z, float)
        outv = np.zeros(size or n)
        args = [par.ctypes.data_as(ptr), ctypes.c_double(x)] + ([ctypes.c_double(xdot)] if xdot is not None else [])
        getattr(lib, name)(*args, z.ctypes.data_as(ptr), outv.ctypes.data_as(ptr))
        return outv

    return call


@pytest.mark.parametrize("case", CASES)
def test_generated_c_equals_the_model_to_rounding(case, tmp_path):
    """At 2000 seeded states (the plate free, at and beyond its cage): dz/dt against lp_model.rhs
    (dV/dt = C2 dP2/dt, V = Ap x - C1 P1), F against lp_model.force, and the analytic Jacobian
    against central differences of the compiled right-hand side."""
    p = CASES[case]
    call = compiled(p, tmp_path)
    d = p.decoupler
    rng = np.random.default_rng(2020)
    got, want, F_got, F_want, scale_F = [], [], [], [], []
    jac_err = 0.0
    for k in range(2000):
        x, xdot = rng.normal() * 1e-3, rng.normal() * 0.1
        P1, Qi, Qd = rng.normal() * 2e4, rng.normal() * 1e-4, rng.normal() * 1e-4
        xd = 0.0 if d is None else d.gap * rng.uniform(-1.1, 1.1)
        if d is None:
            Qd = 0.0
        V = p.Ap * x - p.C1 * P1
        P2 = V / p.C2
        z = [V, Qi] if d is None else [V, Qi, Qd, xd]
        ref = rhs(p, 0.0, [P1, P2, Qi] + ([] if d is None else [Qd, xd]), xdot, 1.0)  # xdot = X w cos(0)
        want.append(np.r_[p.C2 * ref[1], ref[2:]])
        got.append(call("rhs", x, z))
        y = call("out", x, z, xdot=xdot, size=6)
        F_got.append(y[0])
        F_want.append(force(p, 0.0, x, xdot, P1, P2, Qd, xd))
        scale_F.append(abs(p.Kr * x) + abs(p.Br * xdot) + p.Ap * (abs(P1) + abs(P2)))
        assert y[1] == pytest.approx(P1, rel=1e-9, abs=1e-9 * abs(p.Ap * x / p.C1)) and y[2] == pytest.approx(P2, rel=1e-12)
        if k % 10 == 0:  # the Jacobian, away from the kinks of |.| and of the stop's smoothing
            J = call("jac", x, z, size=len(z) ** 2).reshape(len(z), len(z))
            for j in range(len(z)):
                step = 1e-6 * max(abs(z[j]), [p.Ap * 1e-3, 1e-4, 1e-4, 1e-3 if d is None else d.gap][j])
                zp, zm = np.array(z, float), np.array(z, float)
                zp[j] += step
                zm[j] -= step
                fd = (call("rhs", x, zp) - call("rhs", x, zm)) / (2 * step)
                colscale = np.abs(fd) + np.abs(J[:, j]) + 1e-300
                if d is None or abs(abs(xd) - d.gap) > 2e-3 * d.gap:
                    jac_err = max(jac_err, np.max(np.abs(fd - J[:, j]) / (colscale + 1e-6 * np.abs(call("rhs", x, z)) / step)))
    got, want = np.array(got), np.array(want)
    assert np.all(np.abs(got - want) <= 1e-11 * np.abs(want) + 1e-12 * np.abs(want).max(axis=0))
    np.testing.assert_allclose(F_got, F_want, rtol=0, atol=1e-13 * np.max(scale_F))
    assert jac_err < 1e-4





CYCLES = {1.0: 4, 10.0: 10, 100.0: 40}  # the transients from rest have decayed (time constants ~20 ms)


@pytest.mark.parametrize("law", LAWS)
def test_fmu_validates_and_reproduces_hem_sweep(law, tmp_path):
    """fmpy's validation finds nothing; at 1, 10, 100 Hz and 1, 0.1 mm the FMU's K* (200
    communication steps per period) equals the stepped test of the same run (hem sweep
    --protocol stepped, dwell = the FMU's cycles, measure 2) within 0.1 % and 0.05 deg, and the
    settled state of `hem sweep` within 0.5 % and 0.2 deg wherever that state is the centred one a
    run from rest reaches (the resistance law's plate at 1 Hz, 1 mm creeps off centre over a
    1000-cycle test instead)."""
    from fmpy.validation import validate_fmu

    p = LAWS[law]
    path = tmp_path / f"{law}.fmu"
    build_fmu(p, path)
    assert validate_fmu(str(path)) == []
    compared = 0
    for f, cycles in CYCLES.items():
        settled = sweep(p, [f], [1e-3, 1e-4])
        for i, X in enumerate((1e-3, 1e-4)):
            K = run_sine(str(path), f, X, cycles, 200)
            rig = stepped_sweep(p, [f], [X], Protocol(dwell=cycles, measure=2))
            K_rig = rig.K_storage[0] + 1j * rig.K_loss[0]
            assert abs(abs(K) / abs(K_rig) - 1) < 1e-3 and abs(np.degrees(np.angle(K / K_rig))) < 0.05, (f, X)
            if settled.state[i] == "centred":
                K_set = settled.K_storage[i] + 1j * settled.K_loss[i]
                assert abs(abs(K) / abs(K_set) - 1) < 5e-3 and abs(np.degrees(np.angle(K / K_set))) < 0.2, (f, X)
                compared += 1
    assert compared >= 5


def band_limited(seed=7, rms=1e-3):
    """x(t), dx/dt: 30 sines at log-spaced 1..200 Hz, amplitudes ~ f^-1/2, seeded phases, rms 1 mm."""
    rng = np.random.default_rng(seed)
    fr = np.geomspace(1, 200, 30)
    ph = rng.uniform(0, 2 * np.pi, fr.size)
    a = rng.normal(size=fr.size) / np.sqrt(fr)
    a *= rms / np.sqrt(0.5 * np.sum(a ** 2))

    def x(t):
        return np.sum(a[:, None] * np.sin(2 * np.pi * fr[:, None] * np.atleast_1d(t)[None, :] + ph[:, None]), axis=0)

    def v(t):
        arg = 2 * np.pi * fr[:, None] * np.atleast_1d(t)[None, :] + ph[:, None]
        return np.sum((a * 2 * np.pi * fr)[:, None] * np.cos(arg), axis=0)

    return x, v


@pytest.mark.parametrize("law", LAWS)
def test_random_displacement_runs_stably(law, tmp_path):
    """fmpy's simulate_fmu (its own input interpolation) over 0.3 s (the resistance law 0.15 s) of
    a band-limited 1 mm rms displacement: finite, the plate within its cage's reach, and (the
    resistance law, the cheapest for Radau) the force of a Radau integration of lp_model.rhs
    within 0.2 % rms."""
    from fmpy import simulate_fmu
    from scipy.integrate import solve_ivp

    p = LAWS[law]
    path = tmp_path / f"{law}.fmu"
    build_fmu(p, path)
    x, v = band_limited()
    T, h = 0.3 if law != "resistance" else 0.15, 5e-5
    t = np.arange(0, T + h / 2, h)
    signal = np.zeros(t.size, dtype=[("time", float), ("x", float), ("xdot", float)])
    signal["time"], signal["x"], signal["xdot"] = t, x(t), v(t)
    r = simulate_fmu(str(path), stop_time=T, output_interval=h, input=signal, output=["F", "P1", "P2", "Qd", "xd"])
    assert np.all(np.isfinite(r["F"])) and r["time"][-1] == pytest.approx(T)
    reach = {"stop": 1.02, "spring": 1.0, "resistance": 1.5}[law]  # the stop: at most 2 % penetration
    assert np.max(np.abs(r["xd"])) < reach * p.decoupler.gap
    if law == "resistance":
        x0 = x(0.0)[0]
        V0 = p.Ap * x0 * p.C2 / (p.C1 + p.C2)  # the FMU's initial state: at rest, P1 = P2
        y0 = [(p.Ap * x0 - V0) / p.C1, V0 / p.C2, 0.0, 0.0, 0.0]
        sol = solve_ivp(lambda tt, y: rhs(p, 0.0, y, v(tt)[0], 1.0), (0, T), y0, method="Radau", rtol=1e-9,
                        atol=[1e-3, 1e-3, 1e-12, 1e-12, 1e-10], dense_output=True)
        Y = sol.sol(r["time"])
        F_ref = force(p, 0.0, x(r["time"]), v(r["time"]), Y[0], Y[1], Y[3], Y[4])
        assert np.sqrt(np.mean((r["F"] - F_ref) ** 2) / np.mean(F_ref ** 2)) < 2e-3


def test_cli_writes_a_complete_fmu_whose_sources_build(run, tmp_path):
    params = write_set(tmp_path / "mount.yaml", LAWS["spring"])
    out = tmp_path / "mount.fmu"
    res = run(["export", "fmu", params, "-o", out])
    assert res.exit_code == 0, res.stderr
    with zipfile.ZipFile(out) as z:
        names = set(z.namelist())
        assert {"modelDescription.xml", "sources/model.c", "sources/fmi2Functions.h",
                "binaries/linux64/hem_mount.so", "resources/provenance.json"} <= names
        record = json.loads(z.read("resources/provenance.json"))
        z.extractall(tmp_path / "unzipped")
    assert record["inputs"][0]["sha256"] == digest(params) and record["command"].startswith("hem export fmu")
    from fmpy import read_model_description

    md = read_model_description(str(out))
    start = {v.name: (float(v.start), v.unit) for v in md.modelVariables if v.causality == "parameter"}
    for q in parameters(LAWS["spring"]):
        assert start[q.name][0] == q.value and start[q.name][1] == (None if q.unit == "1" else q.unit)
    assert md.coSimulation is not None and md.modelExchange is None
    # the shipped sources build on their own (what another platform's tool does) into the same model
    src = tmp_path / "unzipped" / "sources"
    binary = tmp_path / "unzipped" / "binaries" / "linux64" / "hem_mount.so"
    binary.unlink()
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", "-I", str(src), str(src / "model.c"), "-o", str(binary), "-lm"],
                   check=True)
    from fmpy import simulate_fmu

    x, v = band_limited(rms=5e-4)
    t = np.arange(0, 0.05 + 1e-9, 1e-4)
    signal = np.zeros(t.size, dtype=[("time", float), ("x", float), ("xdot", float)])
    signal["time"], signal["x"], signal["xdot"] = t, x(t), v(t)
    a = simulate_fmu(str(tmp_path / "unzipped"), stop_time=0.05, output_interval=1e-4, input=signal, output=["F"])
    b = simulate_fmu(str(out), stop_time=0.05, output_interval=1e-4, input=signal, output=["F"])
    np.testing.assert_allclose(a["F"], b["F"], rtol=1e-12, atol=1e-9)


def test_cli_refusals_exit_3_and_write_nothing(run, tmp_path, monkeypatch):
    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    before = digest(params)
    res = run(["export", "fmu", params, "-o", params])
    assert res.exit_code == 3 and "an input is never overwritten" in res.stderr and digest(params) == before
    res = run(["export", "fmu", params, "-o", tmp_path / "mount.zip"])
    assert res.exit_code == 3 and "ends in .fmu" in res.stderr
    hysteretic = tmp_path / "eta.yaml"
    hysteretic.write_text(params.read_text().replace("rubber: {", "rubber: {loss_factor: 0.07, "))
    res = run(["export", "fmu", hysteretic, "-o", tmp_path / "eta.fmu"])
    assert res.exit_code == 3 and "loss_factor has no time-domain form" in res.stderr
    res = run(["export", "fmu", params, "--damping-frequency", "10Hz", "-o", tmp_path / "v.fmu"])
    assert res.exit_code == 3 and "--damping-frequency" in res.stderr
    monkeypatch.setenv("CC", "no-such-compiler-hem")
    res = run(["export", "fmu", params, "-o", tmp_path / "m.fmu"])
    assert res.exit_code == 3 and "no C compiler" in res.stderr and res.stderr.count("\n") == 2
    assert not list(tmp_path.glob("*.fmu"))


def test_a_hysteretic_rubber_exports_its_viscous_equivalent(run, tmp_path):
    """--damping-frequency f: Br = eta Kr / (2 pi f) as the FMU's start value, whose sine response
    at f has the hysteretic set's K* (the rubber's part of it is exact at f)."""
    from fmpy import read_model_description

    from hem_cli.core.lp_model import viscous_equivalent

    eta = 0.07
    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    hysteretic = tmp_path / "eta.yaml"
    hysteretic.write_text(params.read_text().replace(f"Br: {EXAMPLE.Br!r} N*s/m", f"loss_factor: {eta}"))
    res = run(["export", "fmu", hysteretic, "--damping-frequency", "20", "-o", tmp_path / "eta.fmu"])
    assert res.exit_code == 0, res.stderr
    assert "viscous" in res.stderr
    md = read_model_description(str(tmp_path / "eta.fmu"))
    start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    assert start["Br"] == pytest.approx(eta * EXAMPLE.Kr / (2 * np.pi * 20.0), rel=1e-12)
    hyst = dataclasses.replace(EXAMPLE, Br=0.0, loss_factor=eta)
    a = sweep(hyst, [20.0], [1e-4])
    b = sweep(viscous_equivalent(hyst, 20.0), [20.0], [1e-4])
    assert b.K_dyn[0] == pytest.approx(a.K_dyn[0], rel=1e-6) and b.loss_angle[0] == pytest.approx(a.loss_angle[0], abs=1e-5)



def test_chain_fmu_reproduces_the_stepped_test_from_rest(run, tmp_path):
    """The example mount with the 4 deg Maxwell chain: `hem export fmu SET -o mount.fmu` with no
    option; fmpy from rest (200 communication steps a period) gives the K* of `hem sweep --protocol
    stepped` of the same run (dwell = the FMU's cycles, measure 2; the chain's states from rest in
    both) within 0.5 % in Kd and 0.2 deg, at 1, 10, 100, 200 Hz and 0.1, 1 mm (measured: 2e-4, 0.02 deg)."""
    params = write_set(tmp_path / "chain.yaml", CHAIN)
    path = tmp_path / "mount.fmu"
    res = run(["export", "fmu", params, "-o", path])
    assert res.exit_code == 0, res.stderr
    from fmpy import read_model_description

    names = {v.name for v in read_model_description(str(path)).modelVariables}
    assert {"k1", "tau10", "Kr"} <= names
    for f, cycles in {1.0: 4, 10.0: 10, 100.0: 40, 200.0: 60}.items():
        for X in (1e-3, 1e-4):
            K = run_sine(str(path), f, X, cycles, 200)
            rig = stepped_sweep(CHAIN, [f], [X], Protocol(dwell=cycles, measure=2))
            K_rig = rig.K_storage[0] + 1j * rig.K_loss[0]
            assert abs(abs(K) / abs(K_rig) - 1) < 5e-3 and abs(np.degrees(np.angle(K / K_rig))) < 0.2, (f, X)
