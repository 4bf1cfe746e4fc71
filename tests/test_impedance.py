"""The impedance Z(f) = dp/q of an identified branch: against the closed form j w I + R1, and the
identify plot that shows it."""

import numpy as np
import pytest

from hem_cli.core.impedance import impedance_spectrum
from hem_cli.synthetic.identify import band_limited_noise

FS, N = 5000.0, 20000  # a 4 s record, as the bundled ones
I, R1, R2 = 1.9084e6, 1.02e8, 1e11  # the example mount's inertia track


def _record(r2=0.0, noise=0.0, seed=3, rms=1e-4):
    """A flow q band-limited to 1-50 Hz (periodic over the record) and dp = I dq/dt + (R1 + R2|q|) q
    with dq/dt exact (spectral), plus `noise` (relative to each signal's RMS) on both."""
    rng = np.random.default_rng(seed)
    q = band_limited_noise(N, FS, (1.0, 50.0), rms, rng)
    w = 2 * np.pi * np.fft.rfftfreq(N, 1 / FS)
    dq = np.fft.irfft(1j * w * np.fft.rfft(q), N)
    dp = I * dq + (R1 + r2 * np.abs(q)) * q
    if noise:
        q = q + noise * q.std() * rng.standard_normal(N)
        dp = dp + noise * dp.std() * rng.standard_normal(N)
    return np.arange(N) / FS, dp, q


def test_linear_branch_against_the_closed_form():
    """R2 = 0, 1 % noise on q and dp: the measured line is scipy's H1 estimate (a second
    implementation); it and the model line are within 6 % of the closed form j w I + R1 at every
    line (the estimator's window bias, 2 % rms) and within 0.5 % rms of each other."""
    from scipy.signal import csd, welch

    t, dp, q = _record(noise=0.01)
    z = impedance_spectrum(t, dp, q, I, R1, 0.0, max_frequency=50.0)
    assert z.frequency.min() <= 2.0 and z.frequency.max() >= 45.0 and z.coherent.all()
    assert z.resolution == pytest.approx(1.0, rel=1e-9) and z.segments == 7  # 4 / duration: 1 s segments
    f, s_qq = welch(q, FS, nperseg=5000)
    _, s_qp = csd(q, dp, FS, nperseg=5000)
    on = np.isin(f, z.frequency)
    np.testing.assert_allclose(z.measured, s_qp[on] / s_qq[on], rtol=1e-9)
    closed = 1j * 2 * np.pi * z.frequency * I + R1
    for line in (z.measured, z.model):
        err = np.abs(line / closed - 1)
        assert err.max() < 0.06 and np.sqrt(np.mean(err**2)) < 0.02
    assert z.rms_error < 0.005


def test_quadratic_loss_enters_as_its_equivalent_linear_part():
    """With R2 the model line's resistance is R1 + R2 S_q,|q|q / S_qq; for a Gaussian flow that is
    (Bussgang) R1 + R2 E[|q|^3] / E[q^2] = R1 + R2 2 sqrt(2/pi) sigma_q at every frequency (so it
    doubles at twice the flow). The measured line agrees with the model line; a wrong inertance
    (10 % off) does not."""
    for rms in (1e-4, 2e-4):
        t, dp, q = _record(r2=R2, rms=rms)
        z = impedance_spectrum(t, dp, q, I, R1, R2, max_frequency=50.0)
        assert z.rms_error < 0.005
        quadratic = impedance_spectrum(t, dp, q, 0.0, 0.0, R2, max_frequency=50.0).model  # R2 S_q,|q|q / S_qq
        ratio = quadratic.real / (R2 * 2 * np.sqrt(2 / np.pi) * q.std())
        assert np.median(ratio) == pytest.approx(1.0, abs=0.03)  # each line scatters (7 segments): 7 % rms
        assert np.sqrt(np.mean((ratio - 1) ** 2)) < 0.1 and np.median(np.abs(quadratic.imag / quadratic.real)) < 0.1
    wrong = impedance_spectrum(t, dp, q, 1.1 * I, R1, R2, max_frequency=50.0)
    assert wrong.rms_error > 0.05


def test_identify_plot_shows_the_impedance(run, tmp_path):
    """`hem identify --plot`: the figure has the impedance panels (five rows of panels: 1250 px
    high at 100 dpi), and the library's spectrum of a bundled record against its identified
    model misfits by under 1 % rms (0.2-0.7 %), the decoupler's by under 0.5 %."""
    from matplotlib.image import imread

    from conftest import DATA
    from hem_cli.steps.identification import read_record
    from hem_cli.core.identify import identify

    files = [DATA / f"track_level{k}.csv" for k in (1, 2, 3)]
    png = tmp_path / "track.png"
    assert run(["identify", "inertia-track", *files, "--plot", png, "-o", tmp_path / "m.yaml"]).exit_code == 0
    assert imread(png).shape[0] == 1250
    for kind, name, limit in (("inertia-track", "track", 0.01), ("decoupler", "decoupler", 0.005)):
        recs = [read_record(str(DATA / f"{name}_level{k}.csv"), {}, flow_from=None, pset=None, resample=False)
                for k in (1, 2, 3)]
        result = identify(recs, kind=kind)
        for rec in recs:
            z = impedance_spectrum(rec.t, rec.dp, rec.q, *(e.value for e in result.estimates),
                                   max_frequency=result.max_frequency)
            assert z.rms_error < limit and z.coherent.mean() > 0.99
