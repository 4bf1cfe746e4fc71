"""The spring at its preload (hem_cli.fe.model.static_deflection, fe_chamber(preload_displacement=),
hem_cli.fe.preload; `hem fe stiffness|chamber --preload`, `hem fe preload`): the static deflection
carries the preload, a run from the preloaded state equals the same load path from the unloaded
spring, and the commands and the table give the same values. Coarse meshes, few steps."""

import numpy as np
import pytest

from conftest import ROOT, digest
from hem_cli.params import parse_params_text

pytest.importorskip("felupe")
from hem_cli.core.chamber import chamber_compliance, piston_area  # noqa: E402
from hem_cli.core.stiffness import static_stiffness  # noqa: E402
from hem_cli.fe.geometry import load_geometry  # noqa: E402
from hem_cli.fe.model import fe_chamber, fe_stiffness, static_deflection  # noqa: E402
from hem_cli.fe.preload import preload_table  # noqa: E402

GEOMETRY = ROOT / "configs" / "example-spring.yaml"
MU, ALPHA = (6.3e5, 1.2e3, -1.0e4), (1.3, 5.0, -2.0)  # Ogden (1972)
OGDEN = ("schema: hem.params/1\nmount: {name: preload-test}\nrubber:\n  ogden:\n    convention: ogden\n"
         "    mu: {value: [6.3e5, 1.2e3, -1.0e4], unit: Pa}\n    alpha: {value: [1.3, 5.0, -2.0], unit: '1'}\n")
FE = {"mesh": "coarse", "steps": 3}


@pytest.fixture(scope="module")
def geom():
    return load_geometry(GEOMETRY)


@pytest.fixture
def params(tmp_path):
    path = tmp_path / "ogden.yaml"
    path.write_text(OGDEN)
    return path


def test_static_deflection_carries_the_preload(geom):
    x0, run = static_deflection(geom, MU, ALPHA, 1000.0, **FE)
    assert run.force[-1] >= 1000.0
    at_x0 = fe_stiffness(geom, MU, ALPHA, x0, mesh="coarse", steps=2)
    assert at_x0.force[-1] == pytest.approx(1000.0, rel=5e-3)


def test_a_run_from_the_preloaded_state_is_the_rest_of_the_load_path(geom):
    """Piston run 3 -> 4 mm from the preloaded state = the run 0 -> 4 mm read between 3 and 4 mm
    (a hyperelastic static problem: the state depends on the load, not on the path)."""
    whole = fe_stiffness(geom, MU, ALPHA, 4e-3, mesh="coarse", steps=4)
    _, piston = fe_chamber(geom, MU, ALPHA, pressure=10e3, stroke=1e-3, mesh="coarse", steps=1, piston_steps=1,
                           preload_displacement=3e-3, preload_steps=3)
    assert piston.preload_displacement == 3e-3
    assert piston.preload_force == pytest.approx(whole.force[3], rel=1e-6)
    assert piston.force[-1] == pytest.approx(whole.force[4] - whole.force[3], rel=1e-5)
    assert piston.volume[-1] == pytest.approx(whole.volume[4] - whole.volume[3], rel=1e-5)


@pytest.mark.slow  # about 20 FE runs: 15 s of CPU
def test_the_commands_and_the_table_agree(run, params, geom, tmp_path):
    s = parse_params_text(run(["fe", "stiffness", GEOMETRY, "--params", params, "--mesh", "coarse", "--steps", "3",
                               "--preload", "1000N", "--format", "yaml"]).stdout)
    x0, curve = static_deflection(geom, MU, ALPHA, 1000.0, **FE)
    assert s.entries["rubber.Ks"].value == pytest.approx(static_stiffness(curve.displacement, curve.force,
                                                                          at_force=1000.0).Ks, rel=1e-12)
    record = s.provenance[s.entries["rubber.Ks"].provenance]
    assert record["quality"]["preload"]["static_deflection"] == pytest.approx(x0, rel=1e-12)
    # mount.preload in the set does the same as --preload
    params.write_text(OGDEN.replace("mount: {name: preload-test}", "mount: {name: preload-test, preload: 1000 N}"))
    c = parse_params_text(run(["fe", "chamber", GEOMETRY, "--params", params, "--mesh", "coarse", "--steps", "3",
                               "--pressure-steps", "2", "--stroke", "1mm", "--format", "yaml"]).stdout)
    pv, piston = fe_chamber(geom, MU, ALPHA, pressure=50e3, stroke=1e-3, mesh="coarse", steps=2, piston_steps=3,
                            preload_displacement=x0)
    c1 = chamber_compliance(pv.pressure, pv.volume).C
    ap = piston_area(piston.displacement, piston.displaced_volume, min_displacement=0.0).Ap
    assert c.entries["chamber.C1"].value == pytest.approx(c1, rel=1e-12)
    assert c.entries["chamber.Ap"].value == pytest.approx(ap, rel=1e-12)
    assert c.provenance[c.entries["chamber.C1"].provenance]["quality"]["preload"]["from"] == "mount.preload"
    # the table's row at 1000 N holds the same three numbers; its CSV equals the library
    table = preload_table(geom, MU, ALPHA, [0.0, 1000.0], pressure=50e3, pressure_steps=2, stroke=1e-3, **FE)
    assert (table.Ks[1], table.C1[1], table.Ap[1]) == (pytest.approx(s.entries["rubber.Ks"].value, rel=1e-12),
                                                       pytest.approx(c1, rel=1e-12), pytest.approx(ap, rel=1e-12))
    assert table.deflection[0] == 0.0 and table.deflection[1] == pytest.approx(x0, rel=1e-12)
    out = tmp_path / "table.csv"
    result = run(["fe", "preload", GEOMETRY, "--params", params, "--mesh", "coarse", "--steps", "3",
                  "--pressure-steps", "2", "--preload", "0:1000N", "--points", "2", "--csv", out,
                  "--plot", tmp_path / "p.png"])
    assert result.exit_code == 0, result.stderr
    got = np.loadtxt(out, delimiter=",", skiprows=2)
    want = np.column_stack([table.preload, table.deflection * 1e3, table.Ks * 1e-3, table.C1 * 1e15, table.Ap * 1e6])
    assert np.allclose(got, want, rtol=1e-12)
    assert (tmp_path / "p.png").stat().st_size > 1000


@pytest.mark.parametrize("args,where", [(["--preload", "2000"], "--preload"), (["--preload", "0N"], "--preload"),
                                        (["--preload", "2000N", "--at", "2mm"], "--preload")])
def test_bad_preload(run, params, existing_out, args, where):
    before = digest(existing_out)
    result = run(["fe", "stiffness", GEOMETRY, "--params", params, "--mesh", "coarse", "-o", existing_out, *args])
    assert result.exit_code == 3, result.stderr
    assert result.stderr.startswith(f"hem: error: {where}")
    assert digest(existing_out) == before
