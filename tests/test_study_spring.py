"""hem study with the rubber spring's geometry entries as variables (hem_cli.study.spring): each
variant's Ks, Kr, C1 and Ap from the FE of `hem fe` on the coarse mesh, calibrated once against
the base set. One small study (two variants) is run by the library and once by the CLI; the FE
values are checked against direct calls of fe_stiffness and fe_chamber, evaluated by numpy."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow  # finite-element runs: seconds each

pytest.importorskip("felupe")

MOUNT = ROOT / "tests" / "fixtures" / "study-mount.yaml"
SPRING = ROOT / "configs" / "example-spring.yaml"
KEYS = ("rubber.Ks", "rubber.Kr", "chamber.C1", "chamber.Ap")
HEAD = "study: hem.study/1\nbase: mount.yaml\nsweeps:\n  - {freq: \"1:50\", points: 8, amplitude: 1mm, linear: true}\n"
STUDY = HEAD + """geometry: {spring: spring.yaml}
variables:
  spring.conical.rise: "30:50 mm"
design: {method: factorial, levels: 2}
"""


def folder_with(folder, body: str):
    shutil.copy(MOUNT, folder / "mount.yaml")
    shutil.copy(SPRING, folder / "spring.yaml")
    (folder / "study.yaml").write_text(body)
    return folder / "study.yaml"


@pytest.fixture(scope="module")
def library_run(tmp_path_factory):
    from hem_cli.study.executors import SerialExecutor
    from hem_cli.study.file import load_study
    from hem_cli.study.runner import run_study

    folder = tmp_path_factory.mktemp("spring-study")
    study = load_study(str(folder_with(folder, STUDY)))
    return folder, study, run_study(study, folder / "out", SerialExecutor())


def direct_fe(rise: float) -> dict:
    """Ks, C1, Ap of the example spring with this rise [m], by fe_stiffness / fe_chamber called
    here (conical_spring, not the study's file rewriting) and slopes taken by numpy."""
    from hem_cli.fe.geometry import conical_spring
    from hem_cli.fe.model import fe_chamber, fe_stiffness
    from hem_cli.params import load_params

    base = load_params(MOUNT)
    mu, alpha = base.require("rubber.ogden.mu"), base.require("rubber.ogden.alpha")
    geom = conical_spring(0.030, 0.050, 0.050, 0.050, rise, size=5.590e-3)  # configs/example-spring.yaml
    run = fe_stiffness(geom, mu, alpha, 4e-3, mesh="coarse", steps=8)
    pv, piston = fe_chamber(geom, mu, alpha, pressure=50e3, stroke=4e-3, mesh="coarse", steps=5, piston_steps=8)
    x, v = piston.displacement[1:], piston.displaced_volume[1:]
    return {"Ks": np.polyfit(run.displacement, run.force, 1)[0], "C1": np.polyfit(pv.pressure, pv.volume, 1)[0],
            "Ap": float(np.mean(v / x))}


def test_the_base_geometry_reproduces_the_base_set_exactly(library_run):
    from hem_cli.params import load_params
    from hem_cli.study.runner import base_values
    from hem_cli.study.variant import variant_set

    _, study, result = library_run
    base = load_params(MOUNT)
    assert base_values(study) == [0.040]  # the file's rise
    at_base = variant_set(study, base_values(study))
    for key in KEYS:
        assert at_base.value(key) == base.value(key)
        assert result.base[f"set:{key}"] == base.value(key)
    for key in ("chamber.C2", "rubber.Br", "rubber.Ks", "inertia_track.Ii"):  # not the spring's: the base set's
        assert at_base.value(key) == base.value(key)


def test_a_variant_moves_kr_c1_ap_by_the_fe_ratio(library_run):
    from hem_cli.params import load_params

    _, study, result = library_run
    base = load_params(MOUNT)
    rows = {r["spring.conical.rise"]: r for r in result.rows}
    assert sorted(rows) == [0.030, 0.050] and all(r["status"] == "ok" for r in rows.values())
    fe_base, fe_low = direct_fe(0.040), direct_fe(0.030)
    factors = {"Ks": base.value("rubber.Ks") / fe_base["Ks"], "Kr": base.value("rubber.Kr") / (1.4 * fe_base["Ks"]),
               "C1": base.value("chamber.C1") / fe_base["C1"], "Ap": base.value("chamber.Ap") / fe_base["Ap"]}
    for key, factor in study.spring.factors.items():
        assert factor == pytest.approx(factors[key.split(".")[1]], rel=1e-9)
    low = rows[0.030]
    assert low["set:rubber.Ks"] == pytest.approx(factors["Ks"] * fe_low["Ks"], rel=1e-9)
    assert low["set:rubber.Kr"] == pytest.approx(factors["Kr"] * 1.4 * fe_low["Ks"], rel=1e-9)  # the set's dynamic factor
    assert low["set:chamber.C1"] == pytest.approx(factors["C1"] * fe_low["C1"], rel=1e-9)
    assert low["set:chamber.Ap"] == pytest.approx(factors["Ap"] * fe_low["Ap"], rel=1e-9)
    # a flatter cone is stiffer and its chamber wall less compliant: the FE, not the calibration, says so
    assert low["set:rubber.Kr"] > base.value("rubber.Kr") > rows[0.050]["set:rubber.Kr"]
    assert low["set:chamber.C1"] < base.value("chamber.C1") < rows[0.050]["set:chamber.C1"]


def test_the_cli_run_equals_the_library_run(library_run, run, tmp_path):
    from hem_cli.study.outputs import results_frame

    folder, study, result = library_run
    path = folder_with(tmp_path, STUDY)
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    assert r.exit_code == 0, r.stderr
    import pandas as pd

    cli = pd.read_parquet(tmp_path / "out" / "results.parquet").drop(columns=["time [s]"])
    lib = results_frame(study, result.rows).drop(columns=["time [s]"])
    pd.testing.assert_frame_equal(cli.reset_index(drop=True), lib.reset_index(drop=True), check_exact=True)
    assert "`chamber.C1` x" in (tmp_path / "out" / "report.md").read_text()


@pytest.mark.parametrize("variables, geometry, message", [
    ('spring.conical.rize: "30:50 mm"', "geometry: {spring: spring.yaml}\n", "did you mean 'spring.conical.rise'"),
    ('spring.conical.rise: "30:50"', "geometry: {spring: spring.yaml}\n", "has no unit"),
    ('spring.conical.rise: "30:50 mm"', "", "needs geometry.spring"),
    ('spring.conical.rise: "30:50 mm"\n  rubber.Kr: "300:400 N/mm"', "geometry: {spring: spring.yaml}\n",
     "also set by the spring geometry"),
    ('spring.conical.rise: "30:50 mm"', "geometry: {spring: mount.yaml}\n", "unknown key"),
])
def test_bad_spring_variables_are_refused_and_nothing_is_written(tmp_path, run, variables, geometry, message):
    path = folder_with(tmp_path, HEAD + geometry + f"variables:\n  {variables}\ndesign: {{method: factorial, levels: 2}}\n")
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    assert r.exit_code == 3, r.stderr
    lines = r.stderr.strip().splitlines()
    assert lines[0].startswith("hem: error: ") and message in r.stderr
    assert len(lines) <= 2 and (len(lines) == 1 or lines[1].startswith("hint: "))
    assert not (tmp_path / "out").exists()
