"""`hem rig`: K* from rig time histories, held against the stepped sweep that marched the same test."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import DATA, digest
from hem_cli.core.rig import rig_stepped
from hem_cli.core.stepped import Protocol, stepped_sweep
from hem_cli.synthetic.family import family
from hem_cli.synthetic.rig_record import stepped_record

PROTOCOL = Protocol(dwell=20, measure=5)
FREQS = (3.0, 9.0, 20.0)


@pytest.mark.parametrize("contact, seed, k", [("resistance", 77, 1), ("spring", 91, 2), ("example", 0, 0)])
def test_recovers_the_stepped_sweep_on_unseen_mounts(contact, seed, k):
    """A record of the stepped test (from rest, states carried over, 2048 samples per period) of a
    family mount (and of the example mount, its rubber a Maxwell chain whose states carry over
    too): hem rig's K* is the stepped sweep's (converged, check=True) within 0.2 % and 0.1 deg,
    with commanded columns and with the steps found from x alone."""
    from hem_cli.synthetic.measured import true_params

    p = true_params() if contact == "example" else family(4, contact, seed=seed)[k]
    ref = stepped_sweep(p, FREQS, [1e-3], PROTOCOL)
    rec = stepped_record(p, FREQS, 1e-3, PROTOCOL, steps_per_period=2048)
    for commanded in (True, False):
        r = rig_stepped(rec.t, rec.x, rec.F, settle=15, frequency_hz=rec.frequency if commanded else None,
                        amplitude_m=rec.amplitude if commanded else None)
        np.testing.assert_allclose(r.frequency, FREQS, rtol=1e-6)
        np.testing.assert_allclose(r.K_dyn, ref.K_dyn, rtol=2e-3)
        np.testing.assert_allclose(r.loss_angle, ref.loss_angle, atol=0.1)
        assert r.protocol == PROTOCOL  # 20 cycles a step, stepped up, 15 dropped: measure 5
        assert list(r.dwell) == [20, 20, 20] and list(r.cycles) == [5, 5, 5]


def test_noisy_record_within_its_standard_error():
    """Seeded noise (x: 0.2 % of X, F: 1 % of the force amplitude): K* within 4 standard errors
    of the noise-free reading, and the standard errors of the size the noise implies."""
    p = family(4, "resistance", seed=77)[1]
    clean = stepped_record(p, FREQS, 1e-3, PROTOCOL, steps_per_period=256)
    ref = rig_stepped(clean.t, clean.x, clean.F, settle=10, frequency_hz=clean.frequency)
    Fa = 0.01 * np.max(np.abs(clean.F))
    hits = []
    for seed in range(4):
        rec = stepped_record(p, FREQS, 1e-3, PROTOCOL, steps_per_period=256, noise_x=2e-6, noise_F=Fa, seed=seed)
        r = rig_stepped(rec.t, rec.x, rec.F, settle=10, frequency_hz=rec.frequency)
        assert np.all(np.abs(r.K_dyn - ref.K_dyn) < 4 * r.K_dyn_se + 1e-4 * ref.K_dyn)
        assert np.all(np.abs(r.loss_angle - ref.loss_angle) < 4 * r.loss_angle_se + 5e-3)
        hits.append(r.K_dyn_se / r.K_dyn)
    # white noise sigma_F over n samples of a cycle: |F1| error ~ sigma_F sqrt(2 / n) per cycle
    expect = Fa * np.sqrt(2 / 256) / (ref.K_dyn * 1e-3) / np.sqrt(10)
    assert 0.3 < np.mean(hits) / np.mean(expect) < 3


def test_detrend_and_settle_on_a_known_linear_record():
    """x = X sin, F = Re(K* X e^{jwt}) + a ramp: the detrending leaves K* exact; steps of unequal
    length state no protocol."""
    K = 4e5 * np.exp(1j * np.radians(12.0))
    parts, t0 = [], 0.0
    for f, n in ((4.0, 12), (11.0, 15)):
        t = np.arange(n * 200) / (200 * f)
        parts.append((t0 + t, 1e-3 * np.sin(2 * np.pi * f * t),
                      (K * 1e-3 * np.exp(1j * 2 * np.pi * f * t)).imag, np.full(t.size, f)))
        t0 += n / f
    t, x, F, fr = (np.concatenate(v) for v in zip(*parts))
    F = F + 50.0 + 30.0 * t
    r = rig_stepped(t, x, F, frequency_hz=fr, settle=3)
    np.testing.assert_allclose(r.K_dyn, abs(K), rtol=1e-4)
    np.testing.assert_allclose(r.loss_angle, 12.0, atol=1e-3)
    assert r.protocol is None and r.warnings


def test_cli_writes_the_library_result_for_calibrate(run, tmp_path):
    from hem_cli.io.protocol import read_protocol_line
    from hem_cli.cli.rig import read_record
    from hem_cli.io.sweep_csv import read_measured
    from hem_cli.tables import read_table

    out = tmp_path / "measured.csv"
    res = run(["rig", DATA / "rig_stepped.csv", "--settle", "15", "-o", out])
    assert res.exit_code == 0, res.stderr
    t, x, F, f, a = read_record(str(DATA / "rig_stepped.csv"))
    lib = rig_stepped(t, x, F, settle=15)
    m = read_measured(str(out))  # the reader of hem calibrate --measured
    np.testing.assert_allclose(m.frequency, lib.frequency, rtol=1e-9)
    np.testing.assert_allclose(np.abs(m.K), lib.K_dyn, rtol=1e-9)
    np.testing.assert_allclose(np.degrees(np.angle(m.K)), lib.loss_angle, atol=1e-8)
    table = read_table(str(out))
    np.testing.assert_allclose(table.frame["K_dyn_se [N/mm]"], lib.K_dyn_se / 1e3, rtol=1e-9)
    assert read_protocol_line(str(out)) == Protocol(dwell=20, measure=5)


@pytest.mark.parametrize("body, where", [
    ("time,displacement [mm],force [N]\n0,0,0\n0.01,0.1,1\n0.02,0.2,2\n", "has no unit"),
    ("time [s],displacement [mm],force [N]\n0,0,0\n0.02,0.1,1\n0.01,0.2,2\n", "does not increase"),
    ("time [s],displacement [mm],force [N]\n0,0,0\n0.01,nan,1\n0.02,0.2,2\n", "NaN"),
    ("time [s],displacement [mm],force [N]\n" + "".join(f"{i / 100},{np.sin(i / 10):.6f},{i}\n" for i in range(30)),
     "shorter than a cycle"),
])
def test_bad_records_refused(run, tmp_path, body, where):
    path = tmp_path / "record.csv"
    path.write_text(body)
    out = tmp_path / "measured.csv"
    out.write_text("keep\n")
    before = digest(out)
    res = run(["rig", path, "-o", out])
    assert res.exit_code == 3, (res.exit_code, res.stderr)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip() and not ln.strip().startswith("hint:")]
    assert len(lines) == 1 and where in lines[0], res.stderr
    assert digest(out) == before


LINEAR = dict(Kr=4e5, Br=300.0, Ap=6e-3, C1=2e-10, C2=2e-7, Ii=2e6, Ri1=8e7, Ri2=0.0)


def test_h1_of_a_linear_mount_under_random_input_is_its_closed_form():
    """Random input through the linear model marched in time (`linear_random_record`: no closed form in it): H1 at 0.25 Hz
    resolution over 1-60 Hz within 0.6 % and 0.3 deg of closed_form_stiffness everywhere (the
    worst bins: the response leaking in from outside each 4 s segment), 2e-4 and 0.03 deg in the
    median; with 2 % force noise, within 5 standard errors plus that leakage."""
    from hem_cli.core.lp_model import LPParams, closed_form_stiffness
    from hem_cli.core.rig import rig_h1
    from hem_cli.synthetic.rig_record import linear_random_record

    p = LPParams(**LINEAR)
    rec = linear_random_record(p, duration_s=120.0, cutoff_hz=40.0, seed=3)
    noisy = rec.F + 0.02 * np.std(rec.F) * np.random.default_rng(4).standard_normal(rec.F.size)
    for noise, F in ((0.0, rec.F), (0.02, noisy)):
        r = rig_h1(rec.t, rec.x, F, resolution_hz=0.25, band_hz=(1.0, 60.0))
        assert r.resolution == pytest.approx(0.25) and r.frequency[0] >= 1.0 and r.frequency[-1] <= 60.0
        K = closed_form_stiffness(p, r.frequency)
        e = r.K_dyn / np.abs(K) - 1
        ph = r.loss_angle - np.degrees(np.angle(K))
        assert np.max(np.abs(e)) < 6e-3 and np.max(np.abs(ph)) < 0.3
        if noise == 0:
            assert np.median(np.abs(e)) < 2e-4 and np.median(np.abs(ph)) < 0.03 and r.coherence.min() > 0.999
        else:
            assert np.all(np.abs(e) * r.K_dyn < 5 * r.K_dyn_se + 6e-3 * r.K_dyn)
            assert 0.9 < r.coherence.min() < 0.9999
            assert np.median(np.abs(e) * r.K_dyn / r.K_dyn_se) < 2  # the error is of the size stated


def test_cli_broadband_writes_the_h1_result(run, tmp_path):
    from hem_cli.core.lp_model import LPParams
    from hem_cli.core.rig import rig_h1
    from hem_cli.synthetic.rig_record import linear_random_record
    from hem_cli.tables import read_table

    rec = linear_random_record(LPParams(**LINEAR), duration_s=20.0, seed=5, noise_F=1.0)
    path = tmp_path / "random.csv"
    path.write_text("time [s],x [mm],force [kN]\n" + "".join(
        f"{t:.10g},{x * 1e3:.10g},{F / 1e3:.10g}\n" for t, x, F in zip(rec.t, rec.x, rec.F)))
    out = tmp_path / "h1.csv"
    res = run(["rig", path, "--excitation", "broadband", "--resolution", "0.5Hz", "--band", "2:50Hz", "-o", out])
    assert res.exit_code == 0, res.stderr
    lib = rig_h1(rec.t, rec.x, rec.F, resolution_hz=0.5, band_hz=(2.0, 50.0))
    frame = read_table(str(out)).frame
    np.testing.assert_allclose(frame["frequency [Hz]"], lib.frequency, rtol=1e-9)
    np.testing.assert_allclose(frame["K_dyn [N/mm]"], lib.K_dyn / 1e3, rtol=1e-6)
    np.testing.assert_allclose(frame["loss_angle [deg]"], lib.loss_angle, atol=1e-6)
    np.testing.assert_allclose(frame["coherence [-]"], lib.coherence, atol=1e-8)
    bad = run(["rig", path, "--settle", "3", "--resolution", "0.5Hz"])  # a broadband option on a stepped reading
    assert bad.exit_code == 3 and "--resolution" in bad.stderr
    uneven = tmp_path / "uneven.csv"
    uneven.write_text("time [s],x [mm],force [N]\n" + "".join(
        f"{t + (0.0004 if i == 500 else 0):.10g},{x * 1e3:.10g},{F:.10g}\n"
        for i, (t, x, F) in enumerate(zip(rec.t[:4000], rec.x, rec.F))))
    bad = run(["rig", uneven, "--excitation", "broadband", "-o", out])
    assert bad.exit_code == 3 and "not uniform" in bad.stderr and len(bad.stderr.strip().splitlines()) <= 2


def test_the_example_record_is_what_its_seeded_script_makes(tmp_path):
    from hem_cli.synthetic.rig_record import write_examples

    (path,) = write_examples(tmp_path)
    assert path.read_bytes() == (DATA / "rig_stepped.csv").read_bytes()
    assert path.stat().st_size < 2**20 and path.read_text().startswith("# SYNTHETIC")
