"""hem calibrate: recovery of known parameters from noisy synthetic sweeps, the identifiability
report, standard errors against the scatter over noise seeds, CLI == core, and every bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hem_cli.core.calibrate import FREE_KEYS, calibrate, get_value, with_values
from hem_cli.core.compare import MeasuredSweep
from hem_cli.core.lp_model import closed_form_stiffness
from hem_cli.errors import InputError
from hem_cli.params import parse_params_text
from hem_cli.synthetic import EXAMPLE_MOUNT as M

from conftest import digest
from helpers import AMP, FREE4, FREQ, TRUE, linear_measured, noisy, off, set_text

# ------------------------------------------------------------------ recovery (linear model)


def test_four_parameters_recovered_from_30_percent_off():
    result = calibrate(off(TRUE, FREE4), linear_measured(), FREE4, linear=True)
    assert result.converged
    for e in result.estimates:
        truth = get_value(TRUE, e.name)
        assert e.determined, e.reason
        assert abs(e.value / truth - 1) < 0.02, e.name
        assert abs(e.value - truth) < 3 * e.stderr, (e.name, e.value, truth, e.stderr)
        assert 0 < e.rel_stderr < 0.02
    assert result.rms_rel < 0.02 < result.rms_rel_start
    # 1 % on Kd and 0.01 rad on the phase: s per real residual component is about 1 %
    assert 0.008 < result.noise < 0.012
    for before, after in zip(result.errors_before, result.errors_after):
        assert after.kd_rel_mean < 0.01 < before.kd_rel_mean
        assert after.phase_abs_mean < 1.0 < before.phase_abs_mean


def test_standard_errors_match_the_scatter_over_noise_seeds():
    start = off(TRUE, FREE4)
    values, stderrs = [], []
    for seed in range(24):
        r = calibrate(start, linear_measured(seed=100 + seed), FREE4, linear=True)
        values.append([math.log(e.value) for e in r.estimates])
        stderrs.append([e.rel_stderr for e in r.estimates])
    scatter = np.std(values, axis=0, ddof=1)  # std of ln p = relative std
    reported = np.mean(stderrs, axis=0)
    assert np.all(np.abs(scatter / reported - 1) < 0.4), (scatter, reported)


def test_c2_much_larger_than_c1_is_reported_undetermined():
    free = FREE4 + ["C2"]
    result = calibrate(off(TRUE, free), linear_measured(), free, linear=True)
    c2 = next(e for e in result.estimates if e.name == "C2")
    assert not c2.determined and c2.reason
    assert c2.value == c2.start and math.isnan(c2.stderr)  # not returned with an error bar
    assert any("C2 cannot be determined" in w for w in result.warnings)
    assert "C2" not in result.correlation_names
    for e in result.estimates:
        if e.name != "C2":
            assert e.determined and abs(e.value / get_value(TRUE, e.name) - 1) < 0.02


def test_scale_degeneracy_names_the_combination():
    # with 1/C2 ~ 0 the closed form depends on Ap^2 Ii, Ap^2 Ri1, C1 Ii, C1 Ri1 only: Ap, C1, Ii, Ri1
    # can be scaled together (Ii, Ri1 x s; Ap^2, C1 / s) without changing K*
    free = ["Ap", "C1", "Ii", "Ri1"]
    result = calibrate(off(TRUE, free), linear_measured(), free, linear=True)
    held = result.undetermined
    assert len(held) == 1
    assert "combination" in held[0].reason or "correlation" in held[0].reason
    assert result.rms_rel < 0.02  # the rest still fits


def test_zero_sensitivity_column_is_detected():
    # Id with a decoupler whose Rd1 is huge: no flow through it, so K* does not depend on Id
    dec = dataclasses.replace(TRUE, decoupler=__import__("hem_cli.core.lp_model", fromlist=["Decoupler"]).Decoupler(
        Id=M["Id"], Rd1=1e30, Rd2=0.0, Ad=M["Ad"], gap=M["gap"], E=0.0, gamma=M["gamma"], contact="resistance"))
    result = calibrate(off(dec, ["Kr", "Id"]), linear_measured(params=dec), ["Kr", "Id"], linear=True)
    by = {e.name: e for e in result.estimates}
    assert not by["Id"].determined and "does not depend" in by["Id"].reason
    assert by["Kr"].determined and abs(by["Kr"].value / TRUE.Kr - 1) < 0.02


def test_custom_model_callable_and_determinism():
    measured = linear_measured()
    calls = []

    def model(p):
        calls.append(p)
        return closed_form_stiffness(p, FREQ)

    a = calibrate(off(TRUE, FREE4), measured, FREE4, model=model)
    b = calibrate(off(TRUE, FREE4), measured, FREE4, linear=True)
    assert len(calls) == a.nfev
    assert [e.value for e in a.estimates] == [e.value for e in b.estimates]


# ------------------------------------------------------------------ bad input (core)


@pytest.mark.parametrize("free, bounds, message", [
    (["Ix"], {}, "not a parameter"),
    (["Kr", "Kr"], {}, "freed twice"),
    (["Id"], {}, "no decoupler"),
    (["loss_factor"], {}, "loss_factor is not in the set"),
    (["Ri2"], {}, "linearised model does not depend"),
    (["Ap"], {"Ap": (1e-3, 5e-3)}, "outside the bounds"),
    (["Ap"], {"Ap": (-1.0, 1e-2)}, "physical range"),
    (["Ap"], {"Kr": (1.0, 1e9)}, "not freed"),
])
def test_bad_free_and_bounds(free, bounds, message):
    with pytest.raises(InputError, match=message):
        calibrate(TRUE, linear_measured(), free, bounds=bounds, linear=True)


def test_frequencies_outside_the_model_range():
    m = linear_measured()
    for f in (0.05, 2000.0):
        bad = MeasuredSweep(np.r_[m.frequency[:-1], f], m.amplitude, m.K, "m.csv")
        with pytest.raises(InputError, match=r"outside the model's range 0.1 Hz..1000 Hz") as exc:
            calibrate(TRUE, bad, ["Kr"], linear=True)
        assert exc.value.where == "m.csv"


def test_zero_start_needs_an_upper_bound():
    start = dataclasses.replace(TRUE, Br=0.0)
    with pytest.raises(InputError, match="starts at 0"):
        calibrate(start, linear_measured(), ["Br"], linear=True)
    r = calibrate(start, linear_measured(), ["Br"], bounds={"Br": (0.0, 5e3)}, linear=True)
    assert r.estimates[0].scaling == "linear" and abs(r.estimates[0].value / TRUE.Br - 1) < 0.1


# ------------------------------------------------------------------ CLI





def write_measured(path, m: MeasuredSweep):
    lines = ["# SYNTHETIC closed-form sweep, 1 % noise", "frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]"]
    lines += [f"{f:.17g},{a * 1e3:.17g},{k / 1e3:.17g},{phi:.17g}" for f, a, k, phi in zip(m.frequency, m.amplitude, m.K_dyn, m.loss_angle)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def files(tmp_path):
    start = tmp_path / "start.yaml"
    start.write_text(set_text(off(TRUE, FREE4 + ["C2"])))
    meas = write_measured(tmp_path / "m.csv", linear_measured())
    return start, meas


def test_cli_equals_core_and_merges(run, files, tmp_path):
    start, meas = files
    res = run(["calibrate", start, "--measured", meas, "--free", "Kr,Ap", "--free", "Ii,Ri1,C2", "--linear",
               "--plot", tmp_path / "cal.png"])
    assert res.exit_code == 0, res.stderr
    out = parse_params_text(res.stdout)
    from hem_cli.cli.lp_input import load_model
    from hem_cli.io.sweep_csv import read_measured

    _, p0 = load_model(str(start))
    core = calibrate(p0, read_measured(str(meas)), FREE4 + ["C2"], linear=True)
    for e in core.estimates:
        entry = out.entries[FREE_KEYS[e.name]]
        if e.determined:
            assert entry.value == pytest.approx(e.value, rel=1e-12) and entry.stderr == pytest.approx(e.stderr, rel=1e-12)
            assert entry.provenance == "calibrate-1"
        else:  # held: the set keeps its start value, no stderr, no calibrate provenance
            assert entry.value == pytest.approx(e.start, rel=1e-12) and entry.stderr is None and entry.provenance is None
    rec = out.provenance["calibrate-1"]
    assert rec["freed"] == ["Kr", "Ap", "Ii", "Ri1", "C2"] and "C2" in rec["undetermined"]
    assert rec["inputs"][0]["path"] == str(meas) and len(rec["inputs"][0]["sha256"]) == 64
    assert rec["quality"]["rms_rel"] == pytest.approx(core.rms_rel)
    assert out.entries["chamber.C1"].value == TRUE.C1 and out.text["mount.name"] == "synthetic"
    # the report: before/after parameters, the undetermined one and why, errors before and after
    assert "C2 cannot be determined" in res.stderr
    for text in ("errors before calibration", "errors after calibration", "residuals", "correlation"):
        assert text in res.stderr
    assert (tmp_path / "cal.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_bounds_with_units_and_two_measured_files(run, files, tmp_path):
    start, meas = files
    m = linear_measured()
    half = len(m.frequency) // 2
    m1 = write_measured(tmp_path / "m1.csv", MeasuredSweep(m.frequency[:half], m.amplitude[:half], m.K[:half]))
    m2 = tmp_path / "m2.csv"
    m2.write_text("frequency [Hz],amplitude [mm],K_storage [N/mm],K_loss [N/mm]\n" + "".join(
        f"{f:.17g},{a * 1e3:.17g},{k.real / 1e3:.17g},{k.imag / 1e3:.17g}\n" for f, a, k in zip(m.frequency[half:], m.amplitude[half:], m.K[half:])))
    res = run(["calibrate", start, "--measured", m1, "--measured", m2, "--free", "Kr,Ap,Ii,Ri1", "--linear",
               "--bounds", "Ap=10cm^2:190cm^2"])
    assert res.exit_code == 0, res.stderr
    out = parse_params_text(res.stdout)
    both = parse_params_text(run(["calibrate", start, "--measured", meas, "--free", "Kr,Ap,Ii,Ri1", "--linear"]).stdout)
    for n in FREE4:
        assert out.entries[FREE_KEYS[n]].value == pytest.approx(both.entries[FREE_KEYS[n]].value, rel=1e-6)
    assert [i["path"] for i in out.provenance["calibrate-1"]["inputs"]] == [str(m1), str(m2)]


def test_cli_bad_inputs_exit_3_and_leave_the_file(run, files, tmp_path, existing_out):
    start, meas = files
    before = digest(existing_out)
    nocol = tmp_path / "nocol.csv"
    nocol.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm]\n1,1,400\n2,1,410\n")
    low = tmp_path / "low.csv"
    low.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]\n0.05,1,400,3\n2,1,410,4\n")
    cases = [
        (["--measured", nocol, "--free", "Kr"], "needs K_dyn and loss_angle columns"),
        (["--measured", meas, "--free", "Kr,Ix"], "'Ix' is not a parameter"),
        (["--measured", meas, "--free", "Ap", "--bounds", "Ap=10cm^2:90cm^2"], "outside the bounds"),
        (["--measured", meas, "--free", "Ap", "--bounds", "Ap=10"], "not NAME=LO:HI"),
        (["--measured", low, "--free", "Kr"], "low.csv:2: frequency 0.05 Hz is outside 0.1 Hz .. 1000 Hz"),
        (["--measured", tmp_path / "missing.csv", "--free", "Kr"], "file not found"),
    ]
    for args, message in cases:
        res = run(["calibrate", start, *args, "--linear", "-o", existing_out])
        assert res.exit_code == 3, (args, res.stderr)
        assert message in res.stderr and res.stderr.startswith("hem: error:"), res.stderr
        assert digest(existing_out) == before


def test_cli_not_converged_exits_4_and_writes_only_with_out(run, files, tmp_path):
    start, meas = files
    args = ["calibrate", start, "--measured", meas, "--free", "Kr,Ap,Ii,Ri1", "--linear", "--max-nfev", "2"]
    res = run(args)
    assert res.exit_code == 4
    assert res.stdout == "" and "did not converge" in res.stderr and "stopped after" in res.stderr
    out = tmp_path / "kept.yaml"
    res = run(args + ["-o", out])
    assert res.exit_code == 4
    rec = parse_params_text(out.read_text()).provenance["calibrate-1"]
    assert rec["quality"]["converged"] is False and any("did not converge" in w for w in rec["warnings"])


# ------------------------------------------------------------------ nonlinear model


def test_nonlinear_four_parameters_recovered_from_30_percent_off():
    """The issue's recovery criterion with the nonlinear sweep as the model (quadratic track loss
    active, so the two amplitudes differ): 2 x 50 points, 1 % noise, four parameters 30 % off."""
    from hem_cli.core.sweep import sweep

    true = dataclasses.replace(TRUE, Ri2=M["Ri2"])
    K = np.empty(FREQ.size, complex)
    for amp in (1e-3, 1e-4):
        rows = AMP == amp
        r = sweep(true, FREQ[rows], [amp])
        assert r.converged.all()
        K[rows] = r.K_storage + 1j * r.K_loss
    measured = MeasuredSweep(FREQ, AMP, noisy(K, 7), "nonlinear, synthetic")
    result = calibrate(off(true, FREE4), measured, FREE4)
    assert result.converged
    for e in result.estimates:
        truth = get_value(true, e.name)
        assert e.determined and abs(e.value / truth - 1) < 0.02, (e.name, e.value, truth)
        assert abs(e.value - truth) < 3 * e.stderr, (e.name, e.value, truth, e.stderr)
    assert 0.008 < result.noise < 0.014


def test_nonlinear_recovery_with_fewer_points():
    """The nonlinear sweep as the model: Ri2 (quadratic track loss) is fixed by the amplitude dependence."""
    from hem_cli.core.sweep import sweep

    true = dataclasses.replace(TRUE, Ri2=M["Ri2"])
    f = np.geomspace(3, 20, 10)
    amps = np.array([1e-3, 1e-4])
    r = sweep(true, f, amps)
    assert r.converged.all()
    measured = MeasuredSweep(r.frequency, r.amplitude, noisy(r.K_storage + 1j * r.K_loss, 3, rel=0.002), "nl")
    free = ["Ii", "Ri1", "Ri2"]
    result = calibrate(off(true, free, 1.2), measured, free)
    assert result.converged
    for e in result.estimates:
        truth = get_value(true, e.name)
        assert e.determined and abs(e.value / truth - 1) < 0.02 and abs(e.value - truth) < 3 * e.stderr, e


@pytest.mark.slow
def test_example_mount_calibration_reduces_its_errors(run, tmp_path):
    """The example mount (decoupler at its stop), truth perturbed, against data/measured_sweep.csv."""
    from hem_cli.synthetic.measured import true_params, write_examples

    meas, _ = write_examples(tmp_path)
    true = true_params()
    start = with_values(true, {"Ii": 1.25 * true.Ii, "Ri2": 0.7 * true.Ri2, "Ap": 0.9 * true.Ap})
    text = set_text(start) + (f"  Ri2: {{value: {start.Ri2:.17g}, unit: N*s^2/m^8}}\ndecoupler:\n"
                              + "".join(f"  {k}: {{value: {getattr(true.decoupler, k):.17g}, unit: {u}}}\n" for k, u in
                                        (("Id", "kg/m^4"), ("Rd1", "N*s/m^5"), ("Rd2", "N*s^2/m^8"), ("Ad", "m^2"),
                                         ("gap", "m"), ("E", "Pa"), ("gamma", "1")))
                              + "  contact: stop\n")
    path = tmp_path / "start.yaml"
    path.write_text(text)
    res = run(["calibrate", path, "--measured", meas, "--free", "Ii,Ri1,Ri2,Ap", "-o", tmp_path / "out.yaml"])
    assert res.exit_code == 0, res.stderr
    rec = parse_params_text((tmp_path / "out.yaml").read_text()).provenance["calibrate-1"]["quality"]
    for amp in ("1 mm", "0.1 mm"):
        before, after = rec["errors_before"][amp], rec["errors_after"][amp]
        assert after["kd_rel_mean"] < 0.5 * before["kd_rel_mean"]
        assert after["phase_abs_mean_deg"] < 0.5 * before["phase_abs_mean_deg"]
        # the data carry 1 % Kd and 0.3 deg noise: a calibrated model is that close, no closer
        assert after["kd_rel_mean"] < 0.015 and after["phase_abs_mean_deg"] < 0.6
    assert "errors before calibration" in res.stderr and "errors after calibration" in res.stderr
