"""Spec targets mount specifications use: the frequency of the loss-angle peak and of the Kd notch,
peak values interpolated between grid points (against a 0.001 Hz grid)."""

import dataclasses

import numpy as np
import pytest

from hem_cli.core.lp_model import closed_form_stiffness
from hem_cli.core.spec import extremum
from hem_cli.synthetic import EXAMPLE_MOUNT
from hem_cli.synthetic.measured import hysteretic_params, true_params

MOUNT = dataclasses.replace(hysteretic_params(), decoupler=None, Ri2=0.0)  # linear: a closed form
FINE = np.arange(1.0, 50.0, 0.001)


def _phase(f):
    return np.degrees(np.angle(closed_form_stiffness(MOUNT, f)))


def test_peak_between_grid_points():
    """50 log-spaced points over 1-50 Hz put the grid's peak at 6.79 Hz; the true peak (0.001 Hz
    grid) is at 6.54 Hz: the interpolated one is within 0.5 % of it, its value within 0.02 deg."""
    coarse = np.geomspace(1, 50, 50)
    f_fine = FINE[np.argmax(_phase(FINE))]
    f_grid = coarse[np.argmax(_phase(coarse))]
    assert abs(f_grid / f_fine - 1) > 0.02
    f_peak, phi_peak = extremum(coarse, _phase(coarse), "max")
    assert f_peak == pytest.approx(f_fine, rel=5e-3)
    assert phi_peak == pytest.approx(_phase(FINE).max(), abs=0.02)


def test_extremum_at_an_end_is_the_grid_point():
    f = np.geomspace(1, 5, 10)
    assert extremum(f, f, "max") == (5.0, 5.0)
    assert extremum(f, f, "min") == (1.0, 1.0)


def _sweep_csv(path, f):
    K = closed_form_stiffness(MOUNT, f)
    rows = "".join(f"{x:.10g},1,{abs(k) / 1e3:.10g},{np.degrees(np.angle(k)):.10g},true\n" for x, k in zip(f, K))
    path.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg],converged\n" + rows)


@pytest.mark.parametrize("target, tolerance, code", [("6.55Hz", "0.1Hz", 0), ("6.85Hz", "0.1Hz", 4),
                                                     ("6.55Hz", "1%", 0), ("6.9 Hz", "2%", 4)])
def test_cli_peak_frequency_target(run, tmp_path, target, tolerance, code):
    """The grid's peak (6.79 Hz) would pass 6.85 +- 0.1 Hz; the interpolated one (6.54 Hz) does not."""
    sweep = tmp_path / "s.csv"
    _sweep_csv(sweep, np.geomspace(1, 50, 50))
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n  peak: {quantity: loss_angle, statistic: max_frequency, band: '1:50Hz', "
                    f"amplitude: 1mm, target: {target}, tolerance: {tolerance}}}\n")
    result = run(["check", sweep, "--spec", spec, "--format", "json"])
    assert result.exit_code == code, result.stderr
    import json

    doc = json.loads(result.stdout)[0]
    assert doc["value"] == pytest.approx(extremum(np.geomspace(1, 50, 50), _phase(np.geomspace(1, 50, 50)), "max")[0])
    assert doc["value"] == pytest.approx(FINE[np.argmax(_phase(FINE))], rel=5e-3)


def test_cli_notch_frequency_and_bare_tolerance(run, tmp_path):
    """A Kd notch: the softest point in the band of the example mount's linearised model with the
    paper's viscous rubber (Br of 4 deg at 10 Hz), whose notch is at 12.17 Hz on a 0.001 Hz grid
    (with the mount's own hysteretic rubber Kd falls all through 5-30 Hz: the notch is made by
    the viscous rubber's j w Br)."""
    full = dataclasses.replace(true_params(), chain=None, Br=EXAMPLE_MOUNT["Br_viscous"])
    f = np.geomspace(1, 50, 50)
    K = closed_form_stiffness(full, f, force_linear=True)
    sweep = tmp_path / "s.csv"
    sweep.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]\n"
                     + "".join(f"{x:.10g},1,{abs(k) / 1e3:.10g},{np.degrees(np.angle(k)):.10g}\n" for x, k in zip(f, K)))
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n  notch: {quantity: K_dyn, statistic: min_frequency, band: '5:30Hz', amplitude: 1mm, "
                    "min: 11Hz, max: 13Hz}\n")
    result = run(["check", sweep, "--spec", spec, "--format", "json"])
    assert result.exit_code == 0, result.stderr
    import json

    fine = FINE[np.argmin(np.abs(closed_form_stiffness(full, FINE, force_linear=True)))]
    assert json.loads(result.stdout)[0]["value"] == pytest.approx(fine, rel=5e-3)
    spec.write_text("spec: hem.spec/1\ntargets:\n  notch: {quantity: K_dyn, statistic: min_frequency, band: '5:30Hz', amplitude: 1mm, "
                    "target: 12Hz, tolerance: 1}\n")
    result = run(["check", sweep, "--spec", spec])
    assert result.exit_code == 3 and "has no unit" in result.stderr


# ------------------------------------------------------------------ JUnit XML for CI

def test_junit_report_is_valid_and_carries_each_target(run, tmp_path):
    """One test case per target; a missed one has a <failure> with its value and margin, an
    undecided one an <error>; the file validates against the JUnit schema CI test views read."""
    import xml.etree.ElementTree as ET

    from lxml import etree

    from conftest import ROOT

    sweep = tmp_path / "s.csv"
    f = np.geomspace(1, 50, 50)
    K = closed_form_stiffness(MOUNT, f)
    ok = ["true"] * 50
    ok[10] = "false"  # 2.2 Hz: the kd-2hz target reads it
    sweep.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg],converged\n" + "".join(
        f"{x:.10g},1,{abs(k) / 1e3:.10g},{np.degrees(np.angle(k)):.10g},{c}\n" for x, k, c in zip(f, K, ok)))
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n"
                    "  peak: {quantity: loss_angle, statistic: max_frequency, band: '4:50Hz', amplitude: 1mm, "
                    "target: 6.6Hz, tolerance: 0.1Hz}\n"
                    "  kd-40hz: {quantity: K_dyn, at: 40Hz, amplitude: 1mm, max: 100 N/mm}\n"
                    "  kd-2hz: {quantity: K_dyn, at: 2.2Hz, amplitude: 1mm, max: 1000 N/mm}\n")
    xml = tmp_path / "targets.xml"
    result = run(["check", sweep, "--spec", spec, "--junit", xml])
    assert result.exit_code == 4
    schema = etree.XMLSchema(etree.parse(str(ROOT / "tests/fixtures/junit.xsd")))
    schema.assertValid(etree.parse(str(xml)))
    suite = ET.parse(xml).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("3", "1", "1")
    cases = {c.get("name"): c for c in suite.findall("testcase")}
    assert cases["peak"].find("failure") is None and cases["peak"].find("error") is None
    failure = cases["kd-40hz"].find("failure")
    assert "N/mm" in failure.get("message") and "missed by -" in failure.get("message")
    assert "undecided" in cases["kd-2hz"].find("error").get("message")


def test_junit_output_may_not_be_an_input(run, tmp_path):
    from conftest import ROOT

    spec = tmp_path / "spec.yaml"
    spec.write_text((ROOT / "configs/example-spec.yaml").read_text())
    result = run(["check", ROOT / "data/measured_sweep.csv", "--spec", spec, "--junit", spec])
    assert result.exit_code == 3 and result.stderr.startswith("hem: error: --junit: ")
    assert spec.read_text() == (ROOT / "configs/example-spec.yaml").read_text()


def test_dynamic_to_static_ratio_needs_ks_and_equals_kd_over_ks(run, tmp_path):
    """dynamic_ratio = Kd / Ks at a frequency, Ks from --params (rubber.Ks); a bare bound is fine
    (dimensionless), and without --params the target is refused, exit 3."""
    import json

    sweep = tmp_path / "s.csv"
    _sweep_csv(sweep, np.geomspace(1, 50, 50))
    ks = 290e3
    mount = tmp_path / "m.yaml"
    mount.write_text(f"schema: hem.params/1\nrubber: {{Ks: {ks} N/m}}\n")
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n  ratio: {quantity: dynamic_ratio, at: 20Hz, amplitude: 1mm, max: 2.5}\n")
    result = run(["check", sweep, "--spec", spec, "--params", mount, "--format", "json"])
    kd20 = np.abs(closed_form_stiffness(MOUNT, np.array([20.0])))[0]
    doc = json.loads(result.stdout)[0]
    assert doc["value"] == pytest.approx(kd20 / ks, rel=1e-3)
    assert result.exit_code == (0 if kd20 / ks <= 2.5 else 4)
    refused = run(["check", sweep, "--spec", spec])
    assert refused.exit_code == 3 and "needs the static stiffness" in refused.stderr
