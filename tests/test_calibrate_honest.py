"""Calibration that is continuous and honest: the noise floor estimated without the model, the
coverage of the standard errors over seeded noise draws, exit 4 for a fit far above the noise,
and the stepped-sine protocol as the model (recovery from 25 % and 30 % off)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hem_cli.core.calibrate import SteppedModel, calibrate, get_value, with_values
from hem_cli.core.compare import MeasuredSweep, measured_sweep, noise_floor
from hem_cli.core.stepped import Protocol
from hem_cli.core.sweep import sweep
from hem_cli.params import load_params
from hem_cli.synthetic import EXAMPLE_MOUNT as M
from hem_cli.synthetic.measured import generate, true_params

from conftest import DATA, ROOT, digest
from helpers import FREE4, TRUE, linear_measured, noisy, off

STEPPED_FREE = ["Ii", "Ri1", "C1", "Ap"]


# the library test's rig: the example file's stepped test (`stepped_protocol`, 20-cycle dwell, K* over
# the last 5) with a 10-cycle dwell, K* over the last 4: each stepped evaluation of the fit marches
# half the cycles (the fit takes ~35 of them); the CLI test below runs the file's own protocol
RIG = Protocol(direction="up", dwell=10, measure=4)


def stepped_data(protocol):
    rows = generate(20069, protocol=protocol)
    return measured_sweep(rows[:, 0], rows[:, 1], K_dyn=rows[:, 2], loss_angle=rows[:, 3], source="stepped")


# ------------------------------------------------------------------ the noise floor

def test_noise_floor_from_neighbouring_frequencies():
    """1 % on Kd and 0.01 rad on the phase: |r| has an rms of 1.41 %."""
    floor = noise_floor(linear_measured())
    assert floor.value == pytest.approx(np.hypot(0.01, 0.01), rel=0.15)
    assert "second differences" in floor.method


def test_noise_floor_from_repeated_points_and_stated():
    a, b = linear_measured(seed=1), linear_measured(seed=2)
    both = MeasuredSweep(np.concatenate([a.frequency, b.frequency]), np.concatenate([a.amplitude, b.amplitude]),
                         np.concatenate([a.K, b.K]), "repeats")
    floor = noise_floor(both)
    assert floor.value == pytest.approx(np.hypot(0.01, 0.01), rel=0.15)
    assert "repeated" in floor.method
    assert noise_floor(a, stated=0.02).value == 0.02
    few = MeasuredSweep(a.frequency[:2], a.amplitude[:2], a.K[:2], "two points")
    assert np.isnan(noise_floor(few).value)


# ------------------------------------------------------------------ coverage of the standard errors

def _coverage(z):
    return float(np.mean(np.abs(np.asarray(z)) < 1.96))


def test_standard_errors_cover_the_truth_linear():
    """95 % intervals over 150 seeded noise draws (4 parameters): cover the truth 90-99 % of the time."""
    z = []
    for seed in range(150):
        r = calibrate(off(TRUE, FREE4), linear_measured(seed=500 + seed), FREE4, linear=True)
        z += [(e.value - get_value(TRUE, e.name)) / e.stderr for e in r.estimates]
    assert 0.90 <= _coverage(z) <= 0.99


@pytest.mark.slow
def test_standard_errors_cover_the_truth_nonlinear():
    """The nonlinear sweep (quadratic track loss Ri2) at 1 and 3 mm, Ii, Ri1, Ri2 free, 60 draws."""
    true = dataclasses.replace(TRUE, Ri2=M["Ri2"])
    f = np.geomspace(1, 50, 20)
    K = np.concatenate([(lambda r: r.K_storage + 1j * r.K_loss)(sweep(true, f, [X])) for X in (1e-3, 3e-3)])
    F, A = np.tile(f, 2), np.repeat([1e-3, 3e-3], f.size)
    names = ["Ii", "Ri1", "Ri2"]
    z = []
    for seed in range(60):
        r = calibrate(off(true, names, 1.1), MeasuredSweep(F, A, noisy(K, 900 + seed), "nl"), names)
        z += [(e.value - get_value(true, e.name)) / e.stderr for e in r.estimates]
    assert 0.90 <= _coverage(z) <= 0.99


# ------------------------------------------------------------------ honest status

@pytest.mark.slow
def test_a_fit_far_above_the_noise_exits_4_and_writes_only_with_out(run, tmp_path):
    """The paper's mount (resistance law) cannot follow the example mount's data (stop law): the
    fit ends far above the noise floor, exit 4 naming it and the worst points."""
    out = tmp_path / "cal.yaml"
    args = ["calibrate", ROOT / "configs/shangguan2006.yaml", "--measured", DATA / "measured_sweep.csv",
            "--free", "Ii,Ri1"]
    result = run(args)
    assert result.exit_code == 4
    assert "local minimum or model error" in result.stderr and "worst points" in result.stderr
    assert result.stdout == ""  # nothing written without -o
    result = run([*args, "-o", out])
    assert result.exit_code == 4 and out.exists()
    quality = load_params(out).provenance["calibrate-1"]["quality"]
    assert quality["rms_rel"] > 2 * quality["noise_floor"]


def test_noise_option(run, tmp_path):
    start = tmp_path / "start.yaml"
    start.write_text((ROOT / "configs/shangguan2006.yaml").read_text())
    before = digest(start)
    result = run(["calibrate", start, "--measured", DATA / "measured_sweep.csv", "--free", "Ii", "--noise", "1"])
    assert result.exit_code == 3 and result.stderr.startswith("hem: error: --noise: ")
    result = run(["calibrate", start, "--measured", DATA / "measured_sweep.csv", "--free", "Ii", "--noise", "150%"])
    assert result.exit_code == 3
    assert digest(start) == before


# ------------------------------------------------------------------ the stepped protocol as the model

@pytest.mark.slow
def test_stepped_calibration_recovers_the_truth_from_25_percent_off():
    """Stepped rig data (10-cycle dwell, `RIG`; 1 % and 0.3 deg noise, 50 points): from Ii x1.25,
    Ri1 x0.75, C1 x1.3, Ap x0.9 the fit reaches the noise floor (rms within 1.5x) and each parameter
    lands within 3 standard errors (measured: |z| <= 1.6, errors <= 0.6 %). A stepped model 3 % off
    (K* x 1.03 in SteppedModel) fails it."""
    true = true_params()
    start = with_values(true, {n: f * get_value(true, n) for n, f in zip(STEPPED_FREE, (1.25, 0.75, 1.3, 0.9))})
    data = stepped_data(RIG)
    r = calibrate(start, data, STEPPED_FREE, model=SteppedModel(data, RIG))
    assert r.converged and not r.far_above_noise
    assert r.rms_rel <= 1.5 * r.noise_floor
    for e in r.estimates:
        assert e.determined and abs(e.value - get_value(true, e.name)) < 3 * e.stderr, e
    assert "stepped sine" in r.method and r.start == start


@pytest.mark.slow
def test_cli_stepped_calibration_from_30_percent_off_reads_the_protocol_from_the_file(run, tmp_path):
    """No protocol option: the measured file's '# protocol:' line makes the model the stepped test.
    The fluid path (Ii, Ri1) from 30 % off, the chamber at its truth (the library test above frees
    all four)."""
    from helpers import set_text

    free = STEPPED_FREE[:2]
    true = true_params()
    start = with_values(true, {n: f * get_value(true, n) for n, f in zip(free, (1.3, 0.7))})
    path = tmp_path / "start.yaml"
    path.write_text(set_text(start) + f"  Ri2: {{value: {start.Ri2:.17g}, unit: N*s^2/m^8}}\ndecoupler:\n"
                    + "".join(f"  {k}: {{value: {getattr(true.decoupler, k):.17g}, unit: {u}}}\n" for k, u in
                              (("Id", "kg/m^4"), ("Rd1", "N*s/m^5"), ("Rd2", "N*s^2/m^8"), ("Ad", "m^2"),
                               ("gap", "m"), ("E", "Pa"), ("gamma", "1")))
                    + "  contact: stop\n")
    out = tmp_path / "cal.yaml"
    result = run(["calibrate", path, "--measured", DATA / "measured_stepped.csv", "--free", ",".join(free),
                  "-o", out])
    assert result.exit_code == 0, result.stderr
    cal = load_params(out)
    quality = cal.provenance["calibrate-1"]["quality"]
    assert quality["rms_rel"] <= 1.5 * quality["noise_floor"]
    assert "stepped sine" in cal.provenance["calibrate-1"]["method"]
    for name in free:
        key = {"Ii": "inertia_track.Ii", "Ri1": "inertia_track.Ri1"}[name]
        e = cal.entries[key]
        assert abs(e.value - get_value(true, name)) < 3 * e.stderr, (name, e.value, e.stderr)
