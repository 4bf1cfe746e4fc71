"""A command keeps a value it did not measure unless asked, and says so; it warns when it
replaces one from another source (C2 after hem chamber --lower-pv; Br under a new Kr)."""

import pytest

from conftest import DATA, ROOT
from hem_cli.params import load_params


@pytest.fixture
def measured_c2(run, tmp_path):
    """A set whose C2 was measured (hem chamber --lower-pv)."""
    path = tmp_path / "mount.yaml"
    res = run(["chamber", "--pv", DATA / "chamber_pv.csv", "--piston", DATA / "chamber_piston.csv",
               "--lower-pv", DATA / "lower_pv.csv", "-o", path])
    assert res.exit_code == 0, res.stderr
    return path


def test_chamber_pv_alone_keeps_a_measured_c2(run, measured_c2, tmp_path):
    before = load_params(measured_c2).value("chamber.C2")
    out = tmp_path / "after.yaml"
    res = run(["chamber", "--pv", DATA / "chamber_pv.csv", "--params", measured_c2, "-o", out])
    assert res.exit_code == 0, res.stderr
    assert load_params(out).value("chamber.C2") == before
    assert "chamber.C2 = " in res.stderr and "kept" in res.stderr


def test_c2_ratio_replaces_it_with_a_warning(run, measured_c2, tmp_path):
    out = tmp_path / "after.yaml"
    res = run(["chamber", "--pv", DATA / "chamber_pv.csv", "--params", measured_c2, "--c2-ratio", "1000", "-o", out])
    assert res.exit_code == 0, res.stderr
    after = load_params(out)
    assert after.value("chamber.C2") == pytest.approx(1000 * after.value("chamber.C1"), rel=1e-12)
    assert "replaced by 1000 x C1" in res.stderr


@pytest.mark.slow
def test_fe_chamber_keeps_a_measured_c2(run, measured_c2, tmp_path):
    """The issue's case: after hem chamber --lower-pv (C2 1.6e8 mm^5/N), hem fe chamber wrote 1000 x C1(FE)."""
    pytest.importorskip("felupe")
    ogden = tmp_path / "ogden.yaml"  # the FE needs the rubber's Ogden constants
    assert run(["fit-ogden", "--uniaxial", DATA / "treloar1944_uniaxial.csv", "--params", measured_c2,
                "-o", ogden]).exit_code == 0
    measured_c2 = ogden
    before = load_params(measured_c2)
    out = tmp_path / "fe.yaml"
    res = run(["fe", "chamber", ROOT / "configs/example-spring.yaml", "--params", measured_c2, "--pressure", "50kPa",
               "--stroke", "4mm", "-o", out])
    assert res.exit_code == 0, res.stderr
    after = load_params(out)
    assert after.value("chamber.C2") == before.value("chamber.C2")
    assert after.value("chamber.C1") != before.value("chamber.C1")  # FE's C1 replaces the measured one, as asked
    assert "kept" in res.stderr


def test_stiffness_rerun_without_damping_says_br_is_stale(run, tmp_path):
    first = tmp_path / "m.yaml"
    assert run(["stiffness", DATA / "spring_fd.csv", "--loss-angle", "4deg", "--at-frequency", "10Hz", "--damping",
                "viscous", "-o", first]).exit_code == 0
    out = tmp_path / "m2.yaml"
    res = run(["stiffness", DATA / "spring_fd.csv", "--factor", "1.5", "--params", first, "-o", out])
    assert res.exit_code == 0, res.stderr
    assert "rubber.Br" in res.stderr and "is kept, but Kr changes" in res.stderr
    same = run(["stiffness", DATA / "spring_fd.csv", "--params", first, "-o", tmp_path / "m3.yaml"])
    assert "rubber.Br" not in same.stderr  # Kr unchanged: nothing stale
