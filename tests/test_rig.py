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


@pytest.mark.parametrize("contact, seed, k", [("resistance", 77, 1), ("spring", 91, 2)])
def test_recovers_the_stepped_sweep_on_unseen_mounts(contact, seed, k):
    """A record of the stepped test (from rest, states carried over, 2048 samples per period) of a
    family mount: hem rig's K* is the stepped sweep's (converged, check=True) within 0.2 % and
    0.1 deg, with commanded columns and with the steps found from x alone."""
    p = family(4, contact, seed=seed)[k]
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
    from hem_cli.cli.protocol import read_protocol_line
    from hem_cli.cli.rig import read_record
    from hem_cli.cli.sweep_csv import read_measured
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
