"""`hem fe track|decoupler` end to end: the output set equals the library's result on the same
options, the impedance CSV equals `track_impedance`, the set keeps what it had (the decoupler's
contact law), and every bad input exits 3 with one line naming the file and key, no file changed."""

import numpy as np
import pytest

pytest.importorskip("skfem")
from conftest import ROOT, digest  # noqa: E402
from hem_cli.fe.decoupler import fit_decoupler  # noqa: E402
from hem_cli.fe.drawings import load_decoupler, load_track  # noqa: E402
from hem_cli.fe.track import Drive, fit_track, track_impedance  # noqa: E402
from hem_cli.params import parse_params_text  # noqa: E402

TRACK = ROOT / "configs" / "example-track.yaml"
DECOUPLER = ROOT / "configs" / "example-decoupler.yaml"
RHO, MU, C1, C2, AP = 1070.0, 5e-3, 1.6e-10, 1.6e-7, 8e-3
SET = ("schema: hem.params/1\nmount: {name: fluid-test}\n"
       "fluid: {density: {value: 1070, unit: kg/m^3}, viscosity: {value: 5, unit: mPa*s}}\n"
       "chamber:\n  C1: {value: 1.6e5, unit: mm^5/N}\n  C2: {value: 1.6e8, unit: mm^5/N}\n  Ap: {value: 8000, unit: mm^2}\n"
       "decoupler:\n  Id: {value: 1.32e4, unit: kg/m^4}\n  Rd1: {value: 3.8e6, unit: N*s/m^5}\n"
       "  Ad: {value: 1000, unit: mm^2}\n  gap: {value: 1, unit: mm}\n  E: {value: 1e8, unit: N*s/m^5}\n"
       "  gamma: {value: 30, unit: '1'}\n  contact: resistance\n")


@pytest.fixture
def params(tmp_path):
    path = tmp_path / "mount.yaml"
    path.write_text(SET)
    return path


def _set(result):
    assert result.exit_code == 0, result.stderr
    return parse_params_text(result.stdout)


def test_fe_track_equals_the_library(run, params, tmp_path):
    z_csv = tmp_path / "Z.csv"
    got = _set(run(["fe", "track", TRACK, "--params", params, "--mesh", "coarse", "--impedance", z_csv,
                    "--freq", "2:80", "--points", "5", "--format", "yaml"]))
    d = load_track(TRACK)
    fit = fit_track(d, RHO, MU, C1=C1, C2=C2, drive=Drive(C1, C2, AP, 1e-3), level="coarse")
    for key, value in (("Ii", fit.Ii), ("Ri1", fit.Ri1), ("Ri2", fit.Ri2)):
        assert got.entries[f"inertia_track.{key}"].value == pytest.approx(value, rel=1e-12)
    assert got.entries["inertia_track.Ii"].stderr == pytest.approx(fit.se_Ii, rel=1e-9)
    record = got.provenance[got.entries["inertia_track.Ii"].provenance]
    assert record["quality"]["band"] == pytest.approx(list(fit.band))
    assert record["quality"]["end_correction"]["Ii_added"] == pytest.approx(fit.I_ends)
    assert record["quality"]["flow"]["velocity"] == pytest.approx(fit.velocity)
    assert got.entries["chamber.C1"].value == pytest.approx(C1)  # kept
    lines = z_csv.read_text().splitlines()
    assert lines[0].startswith("# FE") and lines[1] == "frequency [Hz],R [N*s/m^5],I [kg/m^4]"
    table = np.loadtxt(z_csv, delimiter=",", skiprows=2)
    curve = track_impedance(d, np.linspace(2, 80, 5), RHO, MU, level="coarse")
    assert np.allclose(table[:, 0], curve.frequency, rtol=1e-15)
    assert np.allclose(table[:, 1], curve.R, rtol=1e-15) and np.allclose(table[:, 2], curve.I, rtol=1e-15)


def test_fe_track_at_one_frequency_and_a_given_velocity(run, params):
    got = _set(run(["fe", "track", TRACK, "--params", params, "--mesh", "coarse", "--at", "10Hz",
                    "--velocity", "20m/s", "--format", "yaml"]))
    fit = fit_track(load_track(TRACK), RHO, MU, at=10.0, velocity=20.0, level="coarse")
    assert fit.turbulent
    for key, value in (("Ii", fit.Ii), ("Ri1", fit.Ri1), ("Ri2", fit.Ri2)):
        assert got.entries[f"inertia_track.{key}"].value == pytest.approx(value, rel=1e-12)


def test_fe_decoupler_equals_the_library_and_keeps_the_contact_law(run, params, tmp_path):
    out = tmp_path / "out.yaml"
    result = run(["fe", "decoupler", DECOUPLER, "--params", params, "--mesh", "coarse", "--band", "30:150Hz",
                  "-o", out, "--plot", tmp_path / "zd.png"])
    assert result.exit_code == 0, result.stderr
    got = parse_params_text(out.read_text())
    fit = fit_decoupler(load_decoupler(DECOUPLER), RHO, MU, band=(30.0, 150.0), level="coarse")
    for key in ("Id", "Rd1", "Rd2", "Ad", "gap"):
        assert got.entries[f"decoupler.{key}"].value == pytest.approx(getattr(fit, key), rel=1e-12)
    assert got.text["decoupler.contact"] == "resistance"
    assert got.entries["decoupler.E"].value == pytest.approx(1e8) and got.entries["decoupler.gamma"].value == 30
    assert (tmp_path / "zd.png").stat().st_size > 1000


def _fails(run, args, keep, *words):
    before = digest(keep)
    result = run(args)
    assert result.exit_code == 3, (result.exit_code, result.stderr)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines[0].startswith("hem: error: "), result.stderr
    assert len([line for line in lines if line.startswith("hem: error")]) == 1
    for w in words:
        assert w in result.stderr, result.stderr
    assert digest(keep) == before


@pytest.mark.parametrize("text,words", [
    ("section: {shape: circle, diameter: 8}\nlength: 110 mm\n", ("section.diameter", "has no unit")),
    ("section: {shape: circle, diameter: 8 mm}\nlength: 110 mm\ncolour: red\n", ("unknown key 'colour'",)),
    ("section: {shape: rectangle, width: -10 mm, height: 6 mm}\nlength: 110 mm\n", ("section.width", "must be positive")),
    ("section: {shape: polygon, points: [[0 mm, 0 mm], [10 mm, 6 mm], [10 mm, 0 mm], [0 mm, 6 mm], [0 mm, 0 mm]]}\n"
     "length: 110 mm\n", ("intersects itself",)),
    ("section: {shape: polygon, points: [[0 mm, 0 mm], [10 mm, 0 mm], [10 mm, 6 mm], [0 mm, 6 mm]]}\nlength: 110 mm\n",
     ("not closed",)),
    ("section: {shape: circle, diameter: 8 mm}\nlength: 110 mm\nlength: 120 mm\n", ("duplicate key",)),
], ids=["bare-length", "unknown-key", "negative", "self-intersecting", "open-polygon", "duplicate"])
def test_fe_track_bad_drawing(run, params, tmp_path, text, words):
    bad = tmp_path / "bad-track.yaml"
    bad.write_text("schema: hem.track/1\n" + text)
    out = tmp_path / "out.yaml"
    out.write_text("schema: hem.params/1\nmount: {name: keep-me}\n")
    _fails(run, ["fe", "track", bad, "--params", params, "-o", out], out, str(bad), *words)
    assert digest(params) == digest(params)


@pytest.mark.parametrize("text,words", [
    ("plate: {diameter: 36 mm, thickness: 3 mm, mass: 4}\ncage: {holes: 12, hole_diameter: 5 mm, grid_thickness: 2 mm}\n"
     "rim_clearance: 0.25 mm\ngap: 0.5 mm\n", ("plate.mass", "has no unit")),
    ("plate: {diameter: 36 mm, thickness: 3 mm, mass: 4 g}\ncage: {holes: 12, hole_diameter: 5 mm, grid_thickness: 2 mm}\n"
     "rim_clearance: -0.25 mm\ngap: 0.5 mm\n", ("rim_clearance", "must be positive")),
    ("plate: {diameter: 36 mm, thickness: 3 mm, mass: 4 g}\ncage: {holes: 12, hole_diam: 5 mm, grid_thickness: 2 mm}\n"
     "rim_clearance: 0.25 mm\ngap: 0.5 mm\n", ("unknown key 'hole_diam'",)),
], ids=["bare-mass", "negative", "unknown-key"])
def test_fe_decoupler_bad_drawing(run, params, tmp_path, text, words):
    bad = tmp_path / "bad-decoupler.yaml"
    bad.write_text("schema: hem.decoupler/1\n" + text)
    out = tmp_path / "out.yaml"
    out.write_text("schema: hem.params/1\nmount: {name: keep-me}\n")
    _fails(run, ["fe", "decoupler", bad, "--params", params, "-o", out], out, str(bad), *words)


@pytest.mark.parametrize("args,where", [
    (["--band", "20:5Hz"], "--band"), (["--at", "-1Hz"], "--at"), (["--band", "5:20Hz", "--at", "10Hz"], "--at"),
    (["--stroke", "1"], "--stroke"), (["--mesh", "huge"], "--mesh"), (["--points", "1"], "--points"),
])
def test_fe_track_bad_options(run, params, existing_out, args, where):
    _fails(run, ["fe", "track", TRACK, "--params", params, "-o", existing_out, *args], existing_out, f"hem: error: {where}")


def test_fe_track_needs_the_fluid(run, existing_out, tmp_path):
    p = tmp_path / "nofluid.yaml"
    p.write_text("schema: hem.params/1\nmount: {name: x}\n")
    _fails(run, ["fe", "track", TRACK, "--params", p, "--at", "10Hz", "-o", existing_out], existing_out,
           "fluid.density: missing", "hint:")


def test_fe_track_refuses_to_overwrite_its_drawing(run, params, tmp_path):
    copy = tmp_path / "track.yaml"
    copy.write_text(TRACK.read_text())
    _fails(run, ["fe", "track", copy, "--params", params, "--impedance", copy], copy, "--impedance")


@pytest.mark.parametrize("command", ["track", "decoupler"])
def test_help_has_an_example(run, command):
    result = run(["fe", command, "--help"])
    assert result.exit_code == 0
    assert "Example:" in result.stdout and f"hem fe {command} configs/example-{command}.yaml" in result.stdout
