"""`hem stiffness` and `hem chamber` end to end: output equals the core on the same arrays, the
known truth of the SYNTHETIC example data is recovered, chaining keeps earlier values, and every
bad input exits 3 with a message naming the file or option and leaves --out untouched."""

import math

import numpy as np
import pytest

from conftest import DATA, digest
from hem_cli.core.chamber import chamber_compliance, lower_compliance, piston_area, volume_from_piston
from hem_cli.core.stiffness import rubber_dynamics, static_stiffness
from hem_cli.params import load_params, parse_params_text
from hem_cli.synthetic import EXAMPLE_MOUNT, chamber as chamber_data, spring as spring_data

FACE_AREA_MM2 = 1963.0


@pytest.fixture(scope="module")
def ex(tmp_path_factory):
    """Example files written by the generators, plus the arrays (SI) read independently of hem."""
    d = tmp_path_factory.mktemp("examples")
    spring_data.write_examples(d)
    chamber_data.write_examples(d)
    files = {"fd": d / "spring_fd.csv", "pv": d / "chamber_pv.csv", "lower": d / "lower_pv.csv",
             "ap": d / "chamber_piston.csv"}
    raw = {k: np.loadtxt(p, delimiter=",", comments="#", skiprows=2) for k, p in files.items()}
    arrays = {
        "fd": (raw["fd"][:, 0] * 1e-3, raw["fd"][:, 1]),
        "pv": (raw["pv"][:, 0] * 1e3, raw["pv"][:, 1] * 1e-9),
        "lower": (raw["lower"][:, 0] * 1e3, raw["lower"][:, 1] * 1e-9),
        "ap": (raw["ap"][:, 0] * 1e-3, raw["ap"][:, 1] * 1e-9),
    }
    # the second method: the volume as a piston displacement S = V / A of a known face area
    stroke = d / "pv_stroke.csv"
    s_mm = raw["pv"][:, 1] / FACE_AREA_MM2
    stroke.write_text("# stroke of a piston of face area 1963 mm^2\nstroke [mm],pressure [kPa]\n"
                      + "".join(f"{s:.9g},{p:.6g}\n" for s, p in zip(s_mm, raw["pv"][:, 0])))
    files["stroke"] = stroke
    arrays["stroke"] = (raw["pv"][:, 0] * 1e3, np.array([float(f"{s:.9g}") for s in s_mm]) * 1e-3)
    return files, arrays


def _set(result):
    assert result.exit_code == 0, result.stderr
    return parse_params_text(result.stdout)


def _record(pset, key):
    return pset.provenance[pset.entries[key].provenance]


# ------------------------------------------------------------------ stiffness equals the core


@pytest.mark.parametrize(
    "args,kwargs",
    [
        ([], {}),
        (["--range", "1:5mm"], {"window": (1e-3, 5e-3)}),
        (["--at", "2mm"], {"at": 2e-3}),
        (["--at-force", "2000N"], {"at_force": 2000.0}),
        (["--branch", "unloading"], {"branch": "unloading"}),
    ],
    ids=["default", "range", "at", "at-force", "unloading"],
)
def test_stiffness_equals_core(run, ex, args, kwargs):
    files, arrays = ex
    pset = _set(run(["stiffness", files["fd"], *args]))
    core = static_stiffness(*arrays["fd"], **kwargs)
    dyn = rubber_dynamics(core.Ks)
    assert pset.value("rubber.Ks") == pytest.approx(core.Ks, rel=1e-12)
    assert pset.entries["rubber.Ks"].stderr == pytest.approx(core.Ks_stderr, rel=1e-9)
    assert pset.value("rubber.dynamic_factor") == 1.4
    assert pset.value("rubber.Kr") == pytest.approx(dyn.Kr, rel=1e-12)
    # Kr = 1.4 Ks carries Ks's standard error times the factor
    assert pset.entries["rubber.Kr"].stderr == pytest.approx(1.4 * core.Ks_stderr, rel=1e-9)
    assert not pset.has("rubber.Br")
    record = _record(pset, "rubber.Ks")
    q = record["quality"]
    assert q["r2"] == pytest.approx(core.r2, rel=1e-12) and q["n"] == core.n_points
    assert q["secant"] == pytest.approx(core.secant, rel=1e-9)
    assert q["tangent"] == pytest.approx(core.tangent, rel=1e-9)
    assert q["hysteresis"]["energy"] == pytest.approx(core.hysteresis.energy, rel=1e-9)
    assert q["branch"] == core.branch and q["method"] == core.method
    assert f"{core.branch} branch" in record["method"]
    assert "standard error times the factor" in record["uncertainty"]["rubber.Kr"]
    assert record["inputs"] == [{"path": str(files["fd"]), "sha256": digest(files["fd"])}]


def test_stiffness_recovers_true_ks_and_loop_energy(run, ex):
    files, _ = ex
    pset = _set(run(["stiffness", files["fd"], "--range", "0:8mm"]))
    truth = spring_data.generate_fd().truth
    assert pset.value("rubber.Ks") == pytest.approx(EXAMPLE_MOUNT["Ks"], rel=0.01)
    record = _record(pset, "rubber.Ks")
    assert record["method"].startswith("least-squares line over 0..8 mm, loading branch")
    assert record["quality"]["hysteresis"]["energy"] == pytest.approx(truth["energy"], rel=0.05)
    assert record["quality"]["hysteresis"]["max_force_gap"] == pytest.approx(truth["H"], rel=0.1)


def test_stiffness_tangent_matches_analytic_derivative(run, ex):
    files, _ = ex
    t = spring_data.generate_fd().truth
    pset = _set(run(["stiffness", files["fd"], "--at", "4mm"]))
    assert pset.value("rubber.Ks") == pytest.approx(float(spring_data.tangent_true(4e-3, t["k1"], t["k3"])), rel=0.02)


def test_stiffness_tangent_of_issue_cubic(run, tmp_path):
    """The CLI's tangent is the library's; no warning about a line the tangent does not use."""
    x = np.linspace(0, 6, 61)
    fd = tmp_path / "fd.csv"
    fd.write_text("displacement [mm],force [N]\n" + "".join(f"{a:.6g},{4 * a**3 + 250 * a:.9g}\n" for a in x))
    result = run(["stiffness", fd, "--at", "2mm"])
    assert result.exit_code == 0, result.stderr
    assert "warning" not in result.stderr
    lib = static_stiffness(x * 1e-3, 4 * x**3 + 250 * x, at=2e-3)
    assert _set(result).value("rubber.Ks") == pytest.approx(lib.Ks, rel=1e-9)
    assert _set(result).value("rubber.Ks") == pytest.approx(298e3, rel=1e-6)


def test_damping_from_loss_angle_and_direct(run, ex):
    """--loss-angle: the causal chain (core.rubber.fit_loss_angle, rubber.damping: chain);
    --damping hysteretic: the loss factor tan(phi) (no Br); --damping viscous: the paper's
    Br = Kr tan(phi) / w (no loss factor); --damping VALUE and --loss-factor as given."""
    from hem_cli.core.rubber import fit_loss_angle
    from hem_cli.params import rubber_chain

    files, arrays = ex
    ks = static_stiffness(*arrays["fd"]).Ks
    kr = 1.5 * ks
    chain = _set(run(["stiffness", files["fd"], "--factor", "1.5", "--loss-angle", "4deg", "--at-frequency", "20Hz"]))
    want = fit_loss_angle(math.radians(4), kr, 20.0).chain
    assert chain.text["rubber.damping"] == "chain" and not chain.has("rubber.loss_factor") and not chain.has("rubber.Br")
    assert chain.value("rubber.chain.k") == pytest.approx(want.k, rel=1e-9)
    assert chain.value("rubber.chain.tau") == pytest.approx(want.tau, rel=1e-12)
    assert chain.value("rubber.chain.K_inf") == pytest.approx(want.K_inf, rel=1e-9)
    assert chain.value("rubber.chain.frequency") == 20.0
    assert abs(rubber_chain(chain).K_ref) == pytest.approx(kr, rel=1e-9) == chain.value("rubber.Kr")
    assert _record(chain, "rubber.chain.k")["quality"]["damping_form"] == "chain"
    hyst = _set(run(["stiffness", files["fd"], "--factor", "1.5", "--loss-angle", "4deg", "--at-frequency", "10Hz",
                     "--damping", "hysteretic"]))
    assert hyst.value("rubber.loss_factor") == pytest.approx(math.tan(math.radians(4)), rel=1e-12)
    assert not hyst.has("rubber.Br")
    assert "--loss-angle" in _record(hyst, "rubber.loss_factor")["uncertainty"]["rubber.loss_factor"]
    assert _record(hyst, "rubber.loss_factor")["quality"]["damping_form"] == "hysteretic"
    pset = _set(run(["stiffness", files["fd"], "--factor", "1.5", "--loss-angle", "4deg", "--at-frequency", "10Hz",
                     "--damping", "viscous"]))
    assert pset.value("rubber.Kr") == pytest.approx(kr, rel=1e-12)
    assert pset.value("rubber.Br") == pytest.approx(kr * math.tan(math.radians(4)) / (2 * math.pi * 10), rel=1e-12)
    assert not pset.has("rubber.loss_factor")
    ks_se = static_stiffness(*arrays["fd"]).Ks_stderr  # propagated: Br / Kr is exact, so their relative errors agree
    assert pset.entries["rubber.Br"].stderr / pset.value("rubber.Br") == pytest.approx(ks_se / ks, rel=1e-9)
    unc = _record(pset, "rubber.Br")["uncertainty"]
    assert "--loss-angle" in unc["rubber.Br"]
    direct = _set(run(["stiffness", files["fd"], "--damping", "0.5kN*s/m"]))
    assert direct.value("rubber.Br") == 500.0
    eta = _set(run(["stiffness", files["fd"], "--loss-factor", "0.07"]))
    assert eta.value("rubber.loss_factor") == 0.07 and not eta.has("rubber.Br")


def test_one_damping_form_in_the_set(run, ex, tmp_path):
    """Writing one form of rubber damping drops the other from the set, with a warning naming it
    (lp_params would otherwise use the loss factor and ignore a new Br)."""
    files, _ = ex
    viscous = tmp_path / "v.yaml"
    assert run(["stiffness", files["fd"], "--loss-angle", "4deg", "--at-frequency", "10Hz", "--damping", "viscous",
                "-o", viscous]).exit_code == 0
    res = run(["stiffness", files["fd"], "--loss-angle", "5deg", "--damping", "hysteretic", "--params", viscous,
               "-o", tmp_path / "h.yaml"])
    assert res.exit_code == 0, res.stderr
    hyst = load_params(tmp_path / "h.yaml")
    assert not hyst.has("rubber.Br") and hyst.value("rubber.loss_factor") == pytest.approx(math.tan(math.radians(5)))
    assert "rubber.Br = 451.9 N*s/m (from stiffness-1) is dropped" in res.stderr
    back = run(["stiffness", files["fd"], "--damping", "300N*s/m", "--params", tmp_path / "h.yaml",
                "-o", tmp_path / "b.yaml"])
    assert back.exit_code == 0 and "rubber.loss_factor = 0.08749 (from stiffness-1) is dropped" in back.stderr
    b = load_params(tmp_path / "b.yaml")
    assert b.value("rubber.Br") == 300.0 and not b.has("rubber.loss_factor")
    res = run(["stiffness", files["fd"], "--loss-angle", "4deg", "--params", tmp_path / "b.yaml", "-o", tmp_path / "c.yaml"])
    assert res.exit_code == 0 and "rubber.Br = 300 N*s/m (from stiffness-1) is dropped: the rubber's damping is now chain" in res.stderr
    c = load_params(tmp_path / "c.yaml")
    assert c.text["rubber.damping"] == "chain" and not c.has("rubber.Br") and len(c.value("rubber.chain.k")) == 10


@pytest.mark.parametrize("args, where, what", [
    (["--damping", "viscous"], "--damping", "--damping viscous says how to read --loss-angle"),
    (["--loss-angle", "4deg", "--damping", "viscous"], "--at-frequency", "a viscous loss angle needs --at-frequency"),
    (["--at-frequency", "10Hz"], "--at-frequency", "give --loss-angle too"),
    (["--loss-angle", "4deg", "--loss-factor", "0.07"], "--loss-factor/--loss-angle", "not both"),
    (["--damping", "500N*s/m", "--loss-factor", "0.07"], "--loss-factor/--damping", "not both"),
    (["--damping", "500N*s/m", "--loss-angle", "4deg"], "--damping/--loss-angle", "not both"),
])
def test_damping_options_refused(run, ex, tmp_path, args, where, what):
    files, _ = ex
    out = tmp_path / "m.yaml"
    res = run(["stiffness", files["fd"], *args, "-o", out])
    assert res.exit_code == 3 and res.stderr.startswith(f"hem: error: {where}: ") and what in res.stderr, res.stderr
    assert not out.exists()


def test_factor_outside_range_warns(run, ex):
    files, _ = ex
    result = run(["stiffness", files["fd"], "--factor", "2"])
    assert result.exit_code == 0 and "hem: warning: dynamic factor 2 is outside 1.2..1.6" in result.stderr
    assert any("1.2..1.6" in w for w in _record(parse_params_text(result.stdout), "rubber.Kr")["warnings"])


# ------------------------------------------------------------------ chamber equals the core


def test_chamber_pv_and_piston_equal_core(run, ex):
    files, arrays = ex
    pset = _set(run(["chamber", "--pv", files["pv"], "--piston", files["ap"]]))
    c1 = chamber_compliance(*arrays["pv"])
    ap = piston_area(*arrays["ap"])
    assert pset.value("chamber.C1") == pytest.approx(c1.C, rel=1e-12)
    assert pset.entries["chamber.C1"].stderr == pytest.approx(c1.stderr, rel=1e-9)
    assert pset.value("chamber.C2") == pytest.approx(lower_compliance(c1.C, 1000.0), rel=1e-12)
    assert pset.entries["chamber.C2"].stderr is None
    assert pset.value("chamber.Ap") == pytest.approx(ap.Ap, rel=1e-12)
    assert pset.entries["chamber.Ap"].stderr == pytest.approx(ap.stderr, rel=1e-9)
    # truth of the SYNTHETIC data within 1%
    assert pset.value("chamber.C1") == pytest.approx(EXAMPLE_MOUNT["C1"], rel=0.01)
    assert pset.value("chamber.Ap") == pytest.approx(EXAMPLE_MOUNT["Ap"], rel=0.01)
    record = _record(pset, "chamber.C1")
    assert record["quality"]["C1"]["nonlinearity"] == pytest.approx(c1.nonlinearity, rel=1e-9)
    assert record["quality"]["Ap"]["spread"] == pytest.approx(ap.spread, rel=1e-9)
    assert record["quality"]["Ap"]["slope"] == pytest.approx(ap.slope, rel=1e-9)
    assert "--c2-ratio" in record["uncertainty"]["chamber.C2"]
    assert [i["sha256"] for i in record["inputs"]] == [digest(files["pv"]), digest(files["ap"])]


def test_chamber_range_tangent_and_lower_pv(run, ex):
    files, arrays = ex
    pset = _set(run(["chamber", "--pv", files["pv"], "--range", "0:60kPa", "--at", "30kPa", "--lower-pv", files["lower"]]))
    c1 = chamber_compliance(*arrays["pv"], window=(0.0, 6e4), at=3e4)
    c2 = chamber_compliance(*arrays["lower"])
    assert pset.value("chamber.C1") == pytest.approx(c1.C, rel=1e-12)
    assert pset.value("chamber.C2") == pytest.approx(c2.C, rel=1e-12)
    assert pset.entries["chamber.C2"].stderr == pytest.approx(c2.stderr, rel=1e-9)
    assert pset.value("chamber.C2") == pytest.approx(EXAMPLE_MOUNT["C2"], rel=0.01)
    a = chamber_data.generate_pv().truth
    assert pset.value("chamber.C1") == pytest.approx(a["a"] - 2 * a["b"] * 3e4, rel=0.03)  # dV/dP of a P - b P^2
    assert not pset.has("chamber.Ap")
    assert "tangent dV/dP at 30 kPa" in _record(pset, "chamber.C1")["method"]


def test_chamber_piston_face_area_path(run, ex):
    files, arrays = ex
    pset = _set(run(["chamber", "--pv", files["stroke"], "--piston-face-area", f"{FACE_AREA_MM2}mm^2"]))
    p, s = arrays["stroke"]
    core = chamber_compliance(p, volume_from_piston(s, FACE_AREA_MM2 * 1e-6))
    assert pset.value("chamber.C1") == pytest.approx(core.C, rel=1e-12)
    assert pset.value("chamber.C1") == pytest.approx(EXAMPLE_MOUNT["C1"], rel=0.01)
    assert "face area" in _record(pset, "chamber.C1")["method"]


def test_chamber_c2_ratio(run, ex):
    files, arrays = ex
    pset = _set(run(["chamber", "--pv", files["pv"], "--c2-ratio", "500"]))
    assert pset.value("chamber.C2") == pytest.approx(500 * chamber_compliance(*arrays["pv"]).C, rel=1e-12)
    assert "500" in _record(pset, "chamber.C2")["uncertainty"]["chamber.C2"]


def test_piston_only_keeps_c1_c2_of_the_set_unless_ratio_given(run, ex, existing_out):
    files, arrays = ex
    kept = _set(run(["chamber", "--piston", files["ap"], "--params", existing_out]))
    assert kept.value("chamber.C1") == 1.6e-10 and not kept.has("chamber.C2")
    assert kept.value("chamber.Ap") == pytest.approx(piston_area(*arrays["ap"]).Ap, rel=1e-12)
    ratio = _set(run(["chamber", "--piston", files["ap"], "--c2-ratio", "1000", "--params", existing_out]))
    assert ratio.value("chamber.C2") == pytest.approx(1.6e-7, rel=1e-12)
    assert "input set" in _record(ratio, "chamber.C2")["uncertainty"]["chamber.C2"]


def test_min_displacement_changes_plateau(run, ex):
    files, arrays = ex
    pset = _set(run(["chamber", "--piston", files["ap"], "--min-displacement", "4mm"]))
    core = piston_area(*arrays["ap"], min_displacement=4e-3)
    assert pset.value("chamber.Ap") == pytest.approx(core.Ap, rel=1e-12)
    assert _record(pset, "chamber.Ap")["quality"]["Ap"]["n"] == core.n_plateau == 22


# ------------------------------------------------------------------ chain, gates, plots


def test_chain_keeps_earlier_values_and_adds_provenance(run, ex):
    files, arrays = ex
    ogden = run(["fit-ogden", "--uniaxial", DATA / "treloar1944_uniaxial.csv", "--terms", "2"])
    assert ogden.exit_code == 0, ogden.stderr
    stiff = run(["stiffness", files["fd"]], input=ogden.stdout)
    cham = run(["chamber", "--pv", files["pv"], "--piston", files["ap"]], input=stiff.stdout)
    first, final = parse_params_text(ogden.stdout), _set(cham)
    assert final.value("rubber.ogden.mu") == first.value("rubber.ogden.mu")
    assert final.entries["rubber.ogden.mu"].provenance == "fit-ogden-1"
    assert final.value("rubber.Ks") == pytest.approx(static_stiffness(*arrays["fd"]).Ks, rel=1e-12)
    assert final.entries["rubber.Ks"].provenance == "stiffness-1"
    assert final.entries["chamber.Ap"].provenance == "chamber-1"
    assert set(final.provenance) == {"fit-ogden-1", "stiffness-1", "chamber-1"}
    assert final.provenance["stiffness-1"]["command"].startswith("hem stiffness ")


@pytest.mark.parametrize("cmd", ["stiffness", "chamber"])
def test_min_r2_gate_exits_4_and_still_writes(run, ex, tmp_path, cmd):
    files, _ = ex
    out = tmp_path / "m.yaml"
    args = ["stiffness", files["fd"]] if cmd == "stiffness" else ["chamber", "--pv", files["pv"]]
    result = run([*args, "--min-r2", "0.9999", "-o", out])
    assert result.exit_code == 4 and "--min-r2" in result.stderr
    pset = load_params(out)
    key = "rubber.Ks" if cmd == "stiffness" else "chamber.C1"
    assert any("min-r2" in w for w in _record(pset, key)["warnings"])
    assert run([*args, "--min-r2", "0.99"]).exit_code == 0


def test_plots_are_written(run, ex, tmp_path):
    files, _ = ex
    for args in (["stiffness", files["fd"], "--at", "3mm"], ["chamber", "--pv", files["pv"], "--piston", files["ap"]]):
        png = tmp_path / f"{args[0]}.png"
        assert run([*args, "--plot", png]).exit_code == 0
        assert png.read_bytes()[:4] == b"\x89PNG"


def test_help_has_examples(run):
    for cmd in ("stiffness", "chamber"):
        result = run([cmd, "--help"])
        assert result.exit_code == 0 and "Example" in result.stdout and f"hem {cmd} " in result.stdout


# ------------------------------------------------------------------ bad input


def _write(tmp_path, text, name):
    path = tmp_path / name
    path.write_text(text)
    return path


def _fails(run, args, existing_out, match, names):
    before = digest(existing_out)
    result = run([*args, "--params", existing_out, "-o", existing_out])
    assert result.exit_code == 3, result.stderr
    assert result.stderr.startswith("hem: error: ") and "Traceback" not in result.stderr
    assert match in result.stderr
    assert str(names) in result.stderr
    assert digest(existing_out) == before


FD_OK = "displacement [mm],force [N]\n0,0\n1,300\n2,600\n3,900\n"
BAD_FD = [
    ("missing", None, "file not found"),
    ("empty", "", "empty"),
    ("header only", "displacement [mm],force [N]\n", "no data rows"),
    ("missing unit", "displacement,force [N]\n0,0\n1,300\n2,600\n", "no unit"),
    ("wrong columns", "travel [mm],load_cell [N]\n0,0\n1,300\n2,600\n", "no displacement column"),
    ("text in numbers", "displacement [mm],force [N]\n0,0\n1,abc\n2,600\n", "is not a number"),
    ("nan", "displacement [mm],force [N]\n0,0\n1,nan\n2,600\n", "NaN"),
    ("constant displacement", "displacement [mm],force [N]\n1,0\n1,300\n1,600\n1,900\n", "constant"),
]


@pytest.mark.parametrize("label,text,match", BAD_FD, ids=[b[0] for b in BAD_FD])
def test_stiffness_bad_csv(run, tmp_path, existing_out, label, text, match):
    path = tmp_path / "fd.csv" if text is None else _write(tmp_path, text, "fd.csv")
    _fails(run, ["stiffness", path], existing_out, match, path)


@pytest.mark.parametrize(
    "args,match,names",
    [
        (["--range", "0:0.06mm"], "holds 2 points; need at least 3", "spring_fd.csv"),
        (["--factor", "0"], "dynamic factor must be positive", "--factor"),
        (["--loss-angle", "4deg", "--damping", "viscous"], "a viscous loss angle needs --at-frequency", "--at-frequency"),
        (["--loss-angle", "4deg", "--at-frequency", "10Hz", "--damping", "500N*s/m"], "not both", "--damping"),
        (["--at", "2mm", "--at-force", "100N"], "not both", "--at"),
        (["--at", "20mm"], "outside the data range", "spring_fd.csv"),
        (["--range", "0:5kg"], "unit", "--range"),
        (["--at-frequency", "abc", "--loss-angle", "4deg"], "not a number", "--at-frequency"),
    ],
    ids=["window-2-points", "factor-0", "loss-angle-no-frequency", "damping-and-loss-angle", "at-and-at-force",
         "at-outside", "range-unit", "frequency-text"],
)
def test_stiffness_bad_options(run, ex, existing_out, args, match, names):
    files, _ = ex
    _fails(run, ["stiffness", files["fd"], *args], existing_out, match, names)


BAD_PV = [
    ("missing", None, "file not found"),
    ("empty", "", "empty"),
    ("header only", "pressure [kPa],volume [mm^3]\n", "no data rows"),
    ("missing unit", "pressure [kPa],volume\n0,0\n1,2\n2,4\n", "no unit"),
    ("wrong columns", "p_gauge [kPa],vol_change [mm^3]\n0,0\n1,2\n2,4\n", "no pressure column"),
    ("text in numbers", "pressure [kPa],volume [mm^3]\n0,0\n1,two\n2,4\n", "is not a number"),
    ("nan", "pressure [kPa],volume [mm^3]\n0,0\nnan,2\n2,4\n", "NaN"),
    ("negative compliance", "volume [mm^3],pressure [kPa]\n0,0\n-160,1\n-320,2\n-480,3\n", "sign convention"),
]


@pytest.mark.parametrize("label,text,match", BAD_PV, ids=[b[0] for b in BAD_PV])
def test_chamber_bad_pv(run, tmp_path, existing_out, label, text, match):
    path = tmp_path / "pv.csv" if text is None else _write(tmp_path, text, "pv.csv")
    _fails(run, ["chamber", "--pv", path], existing_out, match, path)


@pytest.mark.parametrize(
    "args,match,names",
    [
        (["--piston", "AP", "--min-displacement", "10mm"], "holds 0 points", "chamber_piston.csv"),
        (["--pv", "PV", "--range", "0:1.5kPa"], "holds 2 points; need at least 3", "chamber_pv.csv"),
        (["--pv", "PV", "--piston-face-area", "1963mm^2"], "needs a piston displacement column", "chamber_pv.csv"),
        (["--pv", "PV", "--piston-face-area", "0mm^2"], "must be positive", "--piston-face-area"),
        (["--pv", "PV", "--c2-ratio", "0"], "must be positive", "--c2-ratio"),
        (["--pv", "PV", "--lower-pv", "LOWER", "--c2-ratio", "10"], "not both", "--c2-ratio"),
        (["--piston", "AP", "--range", "0:5kPa"], "needs --pv", "--range"),
        ([], "give --pv and/or --piston", "chamber"),
    ],
    ids=["plateau-empty", "window-2-points", "face-area-no-stroke", "face-area-0", "c2-ratio-0", "lower-and-ratio",
         "range-without-pv", "nothing"],
)
def test_chamber_bad_options(run, ex, existing_out, args, match, names):
    files, _ = ex
    subst = {"AP": files["ap"], "PV": files["pv"], "LOWER": files["lower"]}
    _fails(run, ["chamber", *[subst.get(a, a) for a in args]], existing_out, match, names)


def test_c2_ratio_without_any_c1_is_an_error(run, ex, tmp_path):
    files, _ = ex
    out = tmp_path / "m.yaml"
    result = run(["chamber", "--piston", files["ap"], "--c2-ratio", "1000", "-o", out])
    assert result.exit_code == 3 and "--c2-ratio" in result.stderr and "chamber.C1" in result.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "text,match",
    [("chamber:\n  C3: 1 m^5/N\n", "did you mean 'chamber.C2'"), ("rubber: [1,\n", "YAML syntax error")],
)
@pytest.mark.parametrize("cmd", ["stiffness", "chamber"])
def test_bad_parameter_file(run, ex, tmp_path, text, match, cmd):
    files, _ = ex
    bad = _write(tmp_path, text, "bad.yaml")
    before = digest(bad)
    args = ["stiffness", files["fd"]] if cmd == "stiffness" else ["chamber", "--pv", files["pv"]]
    result = run([*args, "--params", bad, "-o", bad])
    assert result.exit_code == 3 and match in result.stderr and str(bad) in result.stderr
    assert digest(bad) == before
