"""Hostile inputs (issue 15): CSV columns, bounded resources, option values, message form.

Every bad input exits 3 with one line `hem: error: <where>: <what>` (and perhaps a hint), where
`<where>` is the file (with its line) or the option as typed; nothing is written, no input changes.
"""

from __future__ import annotations

import re

import pytest

from conftest import DATA, ROOT, digest

SHANGGUAN = ROOT / "configs/shangguan2006.yaml"
FD = DATA / "spring_fd.csv"
ERROR_LINE = re.compile(r"hem: error: [^:\n]+(:\d+)?: \S[^\n]*\n(hint: [^\n]*\n)?")


def refused(result, where: str, *fragments: str) -> str:
    """Assert exit 3 with exactly one error line (plus an optional hint) naming `where`."""
    assert result.exit_code == 3, (result.exit_code, result.stderr)
    err = result.stderr
    assert ERROR_LINE.fullmatch(err), err
    assert err.startswith(f"hem: error: {where}: "), err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    assert "np.float64" not in err and "Warning" not in err
    return err


def fd_csv(tmp_path, header: str, rows=("0,0", "1,100", "2,200", "3,300"), comments: str = ""):
    path = tmp_path / "fd.csv"
    path.write_text(comments + header + "\n" + "\n".join(rows) + "\n")
    return path


# ------------------------------------------------------------- duplicate CSV columns


class TestDuplicateColumns:
    def test_same_header_twice_names_file_line_and_both_positions(self, run, tmp_path, existing_out):
        path = fd_csv(tmp_path, "displacement [mm],force [N],force [N]", ("0,0,1", "1,100,2", "2,200,3"),
                      comments="# rig export\n")
        before = digest(existing_out)
        res = run(["stiffness", path, "-o", existing_out])
        refused(res, f"{path}:2", "columns 2 and 3 are both 'force [N]'")
        assert digest(existing_out) == before

    def test_headers_naming_the_same_quantity_in_other_units(self, run, tmp_path):
        path = fd_csv(tmp_path, "displacement [mm],force [N],Force [kN]", ("0,0,0", "1,100,0.1", "2,200,0.2"))
        refused(run(["stiffness", path]), f"{path}:1",
                "columns 2 and 3 ('force [N]' and 'Force [kN]') are both the quantity force")

    def test_alias_and_suffix_form_are_the_same_quantity(self, run, tmp_path):
        path = fd_csv(tmp_path, "load_N,displacement [mm],force (kN)", ("0,0,0", "1,1,0.001", "2,2,0.002"))
        refused(run(["stiffness", path]), f"{path}:1", "columns 1 and 3", "quantity force")

    def test_duplicate_column_hem_does_not_use(self, run, tmp_path):
        path = fd_csv(tmp_path, "displacement [mm],force [N],comment,comment", ("0,0,a,b", "1,100,a,b", "2,200,a,b"))
        refused(run(["stiffness", path]), f"{path}:1", "columns 3 and 4 are both 'comment'")

    def test_unnamed_trailing_columns_are_not_duplicates(self, run, tmp_path):
        path = fd_csv(tmp_path, "displacement [mm],force [N],,", ("0,0,,", "1,100,,", "2,200,,", "3,300,,"))
        res = run(["stiffness", path])
        assert res.exit_code == 0, res.stderr

    def test_duplicate_in_a_measured_sweep_for_calibrate(self, run, tmp_path):
        path = tmp_path / "m.csv"
        path.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],kd [N/m],loss_angle [deg]\n10,1,400,4e5,10\n")
        refused(run(["sweep", SHANGGUAN, "--freq", "10", "--measured", path]), f"{path}:1",
                "columns 3 and 4", "quantity K_dyn")


# ------------------------------------------------------------- bounded reading


class TestBoundedReading:
    def test_sparse_2gb_file_is_refused_by_its_size(self, run, tmp_path):
        path = tmp_path / "huge.csv"
        with open(path, "wb") as fh:
            fh.truncate(2 * 2**30)
        refused(run(["stiffness", path]), str(path), "2048 MiB", "up to 512 MiB")

    def test_line_without_a_break_is_refused_before_parsing(self, run, tmp_path):
        path = tmp_path / "nul.csv"
        with open(path, "wb") as fh:
            fh.truncate(3 * 2**20)  # NUL bytes, no line break
        refused(run(["stiffness", path]), f"{path}:1", "line longer than 1 MiB")

    def test_long_data_line_names_its_line(self, run, tmp_path):
        path = tmp_path / "long.csv"
        path.write_bytes(b"displacement [mm],force [N]\n0,1\n" + b"1" * (2**20 + 10) + b"\n2,3\n")
        refused(run(["stiffness", path]), f"{path}:3", "line longer than 1 MiB")

    def test_too_many_values_is_refused_while_counting(self, run, tmp_path, monkeypatch):
        import hem_cli.tables as tables

        monkeypatch.setattr(tables, "MAX_VALUES", 100_000)
        monkeypatch.setattr(tables, "MAX_LINE_BYTES", 4096)
        path = fd_csv(tmp_path, "displacement [mm],force [N]", [f"{i},{i}" for i in range(60_000)])
        refused(run(["stiffness", path]), str(path), "more than 50,000 rows of 2 columns", "100,000 values")

    def test_100k_distinct_headers_fail_fast(self, run, tmp_path):
        import time

        path = fd_csv(tmp_path, ",".join(f"c{i}" for i in range(100_000)), (",".join(["1"] * 100_000),))
        t0 = time.perf_counter()
        refused(run(["stiffness", path]), f"{path}:1", "100000 columns; hem reads at most 1000")
        assert time.perf_counter() - t0 < 5

    def test_too_many_columns(self, run, tmp_path):
        path = fd_csv(tmp_path, ",".join(f"c{i}" for i in range(1001)), (",".join(["1"] * 1001),))
        refused(run(["stiffness", path]), f"{path}:1", "1001 columns; hem reads at most 1000")

    def test_many_duplicate_headers_fail_fast(self, run, tmp_path):
        import time

        path = fd_csv(tmp_path, ",".join(["force [N]"] * 1000), (",".join(["1"] * 1000),))
        t0 = time.perf_counter()
        refused(run(["stiffness", path]), f"{path}:1", "columns 1 and 2 are both 'force [N]'")
        assert time.perf_counter() - t0 < 5

    def test_a_pipe_is_not_read(self, run, tmp_path):
        import os

        fifo = tmp_path / "fifo.csv"
        os.mkfifo(fifo)
        refused(run(["stiffness", fifo]), str(fifo), "not a regular file")

    def test_header_with_a_quote_left_open(self, run, tmp_path):
        path = fd_csv(tmp_path, 'displacement [mm],"force [N]', ("0,0", "1,100"), comments="# rig\n")
        refused(run(["stiffness", path]), f"{path}:2", "the header is not one line of CSV")

    def test_byte_order_mark_is_no_part_of_the_first_name(self, run, tmp_path):
        path = tmp_path / "bom.csv"
        path.write_bytes("\ufeffdisplacement [mm],force [N]\n0,0\n1,100\n2,200\n3,300\n".encode())
        res = run(["stiffness", path])
        assert res.exit_code == 0, res.stderr

    def test_missing_column_message_lists_a_few_columns(self, run, tmp_path):
        path = fd_csv(tmp_path, ",".join(f"c{i} [mm]" for i in range(500)), (",".join(["1"] * 500),))
        err = refused(run(["stiffness", path]), f"{path}:1", "no displacement column", "and 488 more")
        assert len(err) < 500


# ------------------------------------------------------------- bounded options


OGDEN_SET = ("schema: hem.params/1\nrubber:\n  ogden:\n    convention: ogden\n"
             "    mu: {value: [6.3e5, 1.2e3, -1.0e4], unit: Pa}\n    alpha: {value: [1.3, 5.0, -2.0], unit: '1'}\n")
GEOMETRY = ROOT / "configs/example-spring.yaml"


@pytest.fixture
def ogden_set(tmp_path):
    path = tmp_path / "ogden.yaml"
    path.write_text(OGDEN_SET)
    return path


class TestBoundedOptions:
    @pytest.mark.parametrize("args,where,fragment", [
        (["--points", "10000000"], "--points", "10000000 is above 20,000, the largest allowed"),
        (["--points", "1000000000000"], "--points", "above 20,000"),  # a MemoryError (exit 1) before
        (["--amplitude", "0.05:1mm", "--amplitude-points", "1000000000000"], "--amplitude-points", "above 20,000"),
        (["--freq", ",".join(["10"] * 20001)], "--freq", "20001 frequencies in the list"),
        (["--freq", "1:200", "--points", "5000", "--amplitude", "0.05:2mm", "--amplitude-points", "5"], "--points",
         "= 25000 points; at most 20000"),
    ], ids=["points-1e7", "points-1e12", "amplitude-points-1e12", "long-list", "product"])
    def test_sweep_sizes_are_capped_before_allocating(self, run, tmp_path, args, where, fragment):
        out = tmp_path / "s.csv"
        res = run(["sweep", SHANGGUAN, "--linear", "-o", out, *args])
        refused(res, where, fragment)
        assert not out.exists() and res.stdout == ""

    def test_simulate_cycles_are_capped(self, run):
        refused(run(["simulate", SHANGGUAN, "--freq", "10", "--cycles", "100000"]), "--cycles",
                "100000 is above 100, the largest allowed")

    def test_calibrate_max_nfev_is_capped(self, run):
        refused(run(["calibrate", SHANGGUAN, "--measured", DATA / "measured_sweep.csv", "--free", "Ri1", "--linear",
                     "--max-nfev", "100000000000"]), "--max-nfev", "above 100,000")

    def test_fit_ogden_terms(self, run):
        refused(run(["fit-ogden", "--uniaxial", DATA / "treloar1944_uniaxial.csv", "--terms", "1000000"]), "--terms",
                "1000000 is above 6")

    @pytest.mark.parametrize("args,where,fragment", [
        (["--mesh", "0.25mm"], "--mesh", "35,800 elements; hem fe solves at most 20,000"),
        (["--mesh", "0.5mm", "--convergence", "--levels", "3", "--order", "3"], "--order", "3 is above 2"),
        (["--steps", "100000000"], "--steps", "100000000 is above 1,000"),
        (["--max-cutbacks", "1000000"], "--max-cutbacks", "1000000 is above 30"),
        (["--levels", "5"], "--levels", "5 is above 3"),
        (["--stroke", "5"], "--stroke", "'5' (5000 mm) is not smaller than the spring's 90 mm outline"),
        (["--mesh", "0"], "--mesh", "'0' must be positive"),
    ], ids=["mesh-elements", "order", "steps", "cutbacks", "levels", "bare-stroke-is-metres", "mesh-zero"])
    def test_fe_sizes_are_capped_before_any_fe(self, run, ogden_set, existing_out, args, where, fragment):
        pytest.importorskip("felupe")
        import time

        before = digest(existing_out)
        t0 = time.perf_counter()
        res = run(["fe", "stiffness", GEOMETRY, "--params", ogden_set, "-o", existing_out, *args])
        refused(res, where, fragment)
        assert time.perf_counter() - t0 < 5 and digest(existing_out) == before

    def test_fe_chamber_pressure_steps(self, run, ogden_set):
        pytest.importorskip("felupe")
        refused(run(["fe", "chamber", GEOMETRY, "--params", ogden_set, "--pressure-steps", "100000000"]),
                "--pressure-steps", "above 1,000")


# ------------------------------------------------------------- values checked where they enter


TRACK = [DATA / "track_level1.csv"]


class TestValuesAtEntry:
    def test_rtol_nan_is_not_equality(self, run):
        refused(run(["params", "diff", SHANGGUAN, SHANGGUAN, "--rtol", "nan"]), "--rtol", "nan is not a finite number")

    @pytest.mark.parametrize("rtol,fragment", [("-1", "-1 must be non-negative"), ("inf", "inf is not a finite")])
    def test_rtol_negative_or_infinite(self, run, rtol, fragment):
        refused(run(["params", "diff", SHANGGUAN, SHANGGUAN, "--rtol", rtol]), "--rtol", fragment)

    @pytest.mark.parametrize("cmd", [
        ["stiffness", FD], ["chamber", "--pv", DATA / "chamber_pv.csv"],
        ["fit-ogden", "--uniaxial", DATA / "treloar1944_uniaxial.csv"]], ids=["stiffness", "chamber", "fit-ogden"])
    @pytest.mark.parametrize("value,fragment", [("nan", "nan is not a finite number"), ("2", "2 is above 1"),
                                                ("-0.5", "-0.5 must be non-negative")])
    def test_min_r2_nan_does_not_turn_the_gate_off(self, run, existing_out, cmd, value, fragment):
        before = digest(existing_out)
        refused(run([*cmd, "--min-r2", value, "-o", existing_out]), "--min-r2", fragment)
        assert digest(existing_out) == before

    def test_max_frequency_below_min_frequency(self, run, existing_out):
        res = run(["identify", "inertia-track", *TRACK, "--min-frequency", "10Hz", "--max-frequency", "5Hz",
                   "-o", existing_out])
        refused(res, "--max-frequency", "'5Hz' is not above --min-frequency '10Hz'")

    @pytest.mark.parametrize("fix,fragment", [
        ("Ri1=-1e8", "'-1e8' must be non-negative"), ("Ii=0", "'0' must be positive"),
        ("Ri2=nan", "'nan' is not a number with a unit"), ("Ri1=1e999", "'1e999' is not finite"),
        ("Ri1=1e8mm", "unit 'mm' has dimension [length]")])
    def test_fix_values(self, run, fix, fragment):
        name = fix.split("=")[0]
        refused(run(["identify", "inertia-track", *TRACK, "--fix", fix]), f"--fix {name}", fragment)

    def test_fix_with_a_unit_is_accepted(self, run):
        res = run(["identify", "inertia-track", *TRACK, "--fix", "Ri2=1e11 N*s^2/m^8"])
        assert res.exit_code == 0, res.stderr

    def test_linear_names_what_it_drops(self, run):
        res = run(["sweep", SHANGGUAN, "--freq", "10", "--amplitude", "1mm", "--linear"])
        assert res.exit_code == 0, res.stderr
        assert ("hem: warning: --linear drops inertia_track.Ri2 = 0.314 N*s^2/m^8, decoupler.Rd2 = 47.4 N*s^2/m^8 "
                "and the decoupler's resistance contact") in res.stderr
        linear_kd = float(res.stdout.splitlines()[1].split(",")[4])
        full = run(["sweep", SHANGGUAN, "--freq", "10", "--amplitude", "1mm"])
        assert "--linear" not in full.stderr
        assert linear_kd == pytest.approx(406.6, abs=0.1) and float(full.stdout.splitlines()[1].split(",")[4]) > 800

    def test_linear_on_a_linear_set_says_nothing(self, run, tmp_path):
        text = SHANGGUAN.read_text()
        linear = text[:text.index("decoupler:")].replace("{value: 0.3140,", "{value: 0,")
        path = tmp_path / "linear.yaml"
        path.write_text(linear)
        res = run(["sweep", path, "--freq", "10", "--amplitude", "1mm", "--linear"])
        assert res.exit_code == 0 and res.stderr == "", res.stderr

    def test_linear_help_says_what_linear_means(self, run):
        help_text = " ".join(re.sub(r"[\u2500-\u257f]", " ", run(["sweep", "--help"]).stdout).split())
        assert "Ri2 and Rd2 set to 0" in help_text and "contact dropped" in help_text

    def test_calibrate_linear_records_what_it_drops(self, run, tmp_path):
        # the linear paper mount cannot follow the stop law's data (exit 4, far above the noise): -o keeps it
        out = tmp_path / "cal.yaml"
        res = run(["calibrate", SHANGGUAN, "--measured", DATA / "measured_sweep.csv", "--free", "Ri1,Ap", "--linear",
                   "-o", out])
        assert "--linear drops inertia_track.Ri2" in res.stderr
        from hem_cli.params import parse_params_text

        pset = parse_params_text(out.read_text())
        assert any("--linear drops" in w for w in pset.provenance["calibrate-1"]["warnings"])

    @pytest.mark.parametrize("cmd,where", [
        (["sweep", SHANGGUAN, "--linear", "--freq", "{}"], "--freq"),
        (["sweep", SHANGGUAN, "--linear", "--freq", "1:{}"], "--freq"),
        (["simulate", SHANGGUAN, "--freq", "{}"], "--freq"),
        (["identify", "inertia-track", *TRACK, "--min-frequency", "{}"], "--min-frequency"),
        (["stiffness", FD, "--loss-angle", "4deg", "--at-frequency", "{}"], "--at-frequency"),
    ], ids=["sweep", "sweep-range", "simulate", "identify", "stiffness"])
    @pytest.mark.parametrize("value,fragment", [
        ("2kHz", "'2kHz' is above 1000 Hz, the largest allowed"), ("0.01", "'0.01' is below 0.1 Hz, the smallest"),
        ("3mm", "unit 'mm' has dimension [length]"), ("1e999", "'1e999' is not finite"),
        ("-5Hz", "'-5Hz' must be positive"), ("nan", "'nan' is not a number with a unit")])
    def test_one_frequency_rule(self, run, cmd, where, value, fragment):
        refused(run([a.format(value) if isinstance(a, str) else a for a in cmd]), where, fragment)

    @pytest.mark.parametrize("cmd", [["sweep", SHANGGUAN, "--linear", "--freq", "10", "--measured"],
                                     ["calibrate", SHANGGUAN, "--linear", "--free", "Ri1", "--measured"]],
                             ids=["sweep", "calibrate"])
    def test_measured_frequencies_follow_the_same_rule(self, run, tmp_path, cmd):
        path = tmp_path / "m.csv"
        path.write_text("frequency [kHz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]\n0.01,1,400,10\n2,1,400,10\n")
        refused(run([*cmd, path]), f"{path}:3", "frequency 2 kHz is outside 0.0001 kHz .. 1 kHz")

    @pytest.mark.parametrize("args,where,fragment", [
        (["--amplitude", "1"], "--amplitude", "'1' has no unit"),
        (["--amplitude", "0.05:2"], "--amplitude", "has no unit"),
        (["--amplitude", "1e999mm"], "--amplitude", "is not finite"),
        (["--amplitude", "0.05:1e999mm"], "--amplitude", "'1e999mm' is not finite"),  # a RuntimeWarning before
        (["--amplitude", "1km"], "--amplitude", "'1km' is above 0.1 m, the largest allowed"),
        (["--amplitude", "1e-320m"], "--amplitude", "is below 1e-09 m"),
        (["--amplitude", "3Hz"], "--amplitude", "dimension 1 / [time]"),
        (["--amplitude", "-1mm"], "--amplitude", "'-1mm' must be positive"),
        (["--points", "0"], "--points", "0 is below 1"),
    ])
    def test_sweep_amplitudes(self, run, args, where, fragment):
        refused(run(["sweep", SHANGGUAN, "--linear", "--freq", "10", *args]), where, fragment)

    @pytest.mark.parametrize("args,where,fragment", [
        (["--factor", "1e308"], "--factor", "1e+308 is above 10"),  # Kr: .inf was written, exit 0
        (["--factor", "nan"], "--factor", "nan is not a finite number"),
        (["--loss-factor", "inf"], "--loss-factor", "inf is not a finite number"),
        (["--loss-factor", "2"], "--loss-factor", "2 is above 1"),
        (["--range", "0:1e999mm"], "--range", "'1e999mm' is not finite"),
        (["--at", "3N"], "--at", "dimension"),
        (["--at-force", "1e999N"], "--at-force", "not finite"),
        (["--damping", "-5N*s/m"], "--damping", "'-5N*s/m' must be non-negative"),
        (["--loss-angle", "-4deg", "--at-frequency", "10Hz"], "--loss-angle", "must be positive"),
        (["--at-frequency", "10Hz"], "--at-frequency", "the frequency of a loss angle; give --loss-angle too"),
    ])
    def test_stiffness_options(self, run, existing_out, args, where, fragment):
        before = digest(existing_out)
        refused(run(["stiffness", FD, *args, "-o", existing_out]), where, fragment)
        assert digest(existing_out) == before

    @pytest.mark.parametrize("args,where,fragment", [
        (["--c2-ratio", "inf"], "--c2-ratio", "inf is not a finite number"),  # no option was named before
        (["--c2-ratio", "nan"], "--c2-ratio", "nan is not a finite number"),
        (["--at", "1e999kPa"], "--at", "not finite"),
        (["--piston-face-area", "3mm"], "--piston-face-area", "dimension"),
        (["--range", "5kPa:1kPa"], "--range", "empty"),
    ])
    def test_chamber_options(self, run, args, where, fragment):
        refused(run(["chamber", "--pv", DATA / "chamber_pv.csv", *args]), where, fragment)

    def test_chamber_min_displacement(self, run):
        refused(run(["chamber", "--piston", DATA / "chamber_piston.csv", "--min-displacement", "-1mm"]),
                "--min-displacement", "'-1mm' must be non-negative")

    @pytest.mark.parametrize("args,where,fragment", [
        (["--length", "1e999m", "--area", "1cm^2"], "--length", "not finite"),
        (["--length", "0.2m", "--area", "0cm^2"], "--area", "'0cm^2' must be positive"),
        (["--length", "0.2m"], "--length", "needs both --length and --area"),
        (["--length", "0.2m", "--area", "1cm^2", "--density", "-1000kg/m^3"], "--density", "must be positive"),
        (["--length", "0.2m", "--area", "1cm^2", "--viscosity", "3kg"], "--viscosity", "dimension"),
    ])
    def test_identify_cross_check_options_before_the_fit(self, run, args, where, fragment):
        refused(run(["identify", "inertia-track", *TRACK, *args]), where, fragment)

    def test_identify_decoupler_mass(self, run):
        refused(run(["identify", "decoupler", DATA / "decoupler_level1.csv", "--mass", "-1kg"]), "--mass",
                "'-1kg' must be positive")

    @pytest.mark.parametrize("bounds,fragment", [("Ri1=-1e8:1e9 N*s/m^5", "must be non-negative"),
                                                 ("Ri1=1e7:1e999 N*s/m^5", "'1e999 N*s/m^5' is not finite"),
                                                 ("Ri1=1mm:2mm", "dimension")])
    def test_calibrate_bounds(self, run, bounds, fragment):
        refused(run(["calibrate", SHANGGUAN, "--measured", DATA / "measured_sweep.csv", "--free", "Ri1", "--linear",
                     "--bounds", bounds]), "--bounds Ri1", fragment)

    @pytest.mark.parametrize("rng,fragment", [("0.2:1e6", "'1e6' is above 100"), ("0.001:8", "is below 0.01"),
                                              ("0.2mm:8mm", "dimension")])
    def test_fit_ogden_stability_range(self, run, rng, fragment):
        refused(run(["fit-ogden", "--uniaxial", DATA / "treloar1944_uniaxial.csv", "--stability-range", rng]),
                "--stability-range", fragment)


# ------------------------------------------------------------- message form


class TestMessageForm:
    def test_no_numpy_warning_reaches_stderr(self, run):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a RuntimeWarning becomes an exception: exit 1
            for args in (["--amplitude", "0.05:1e999mm"], ["--freq", "1:1e999"], ["--freq", "1e-320"]):
                refused(run(["sweep", SHANGGUAN, "--linear", *args]), args[0])

    def test_time_values_are_numbers_not_numpy_reprs(self, run, tmp_path):
        lines = (DATA / "track_level1.csv").read_text().splitlines()
        path = tmp_path / "rec.csv"
        path.write_text("\n".join(lines[:100] + lines[50:51] + lines[100:400]) + "\n")
        err = refused(run(["identify", "inertia-track", path]), str(path), "time decreases")
        assert re.search(r"t = [0-9.e-]+ s after [0-9.e-]+ s", err), err

    def test_core_hints_name_the_option(self, run):
        err = refused(run(["identify", "inertia-track", *TRACK, "--min-frequency", "0.1Hz"]), str(TRACK[0]),
                      "shorter than 3 periods")
        assert "--min-frequency" in err and "min_frequency" not in err

    @pytest.mark.parametrize("args,where,option,name", [
        (["stiffness", FD, "--at-force", "1e6N"], str(FD), "--at-force = 1e+06 N is outside", "at_force"),
        (["chamber", "--piston", DATA / "chamber_piston.csv", "--min-displacement", "10mm"],
         str(DATA / "chamber_piston.csv"), "hint: lower --min-displacement", "min_displacement"),
    ], ids=["at-force", "min-displacement"])
    def test_core_messages_name_the_options(self, run, args, where, option, name):
        err = refused(run(args), where, option)
        assert name not in err

    def test_messages_quote_the_value_as_typed(self, run):
        err = refused(run(["sweep", SHANGGUAN, "--linear", "--freq", "1:200", "--amplitude", "0.5:200mm"]),
                      "--amplitude")
        assert "'200mm' is above 0.1 m" in err


class TestBoundedData:
    def test_resample_grid_is_capped(self, run, tmp_path):
        lines = (DATA / "track_level1.csv").read_text().splitlines()
        path = tmp_path / "span.csv"
        path.write_text("\n".join(lines[:400] + ["1000000000,0.1,0.1,0.1"]) + "\n")
        refused(run(["identify", "inertia-track", path, "--resample"]), str(path),  # a 36 TiB MemoryError before
                "5e+12 samples; hem resamples at most 20,000,000")

    def test_measured_sweep_has_at_most_a_sweeps_points(self, run, tmp_path):
        path = tmp_path / "m.csv"
        path.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]\n" + "10,1,400,10\n" * 20001)
        refused(run(["sweep", SHANGGUAN, "--linear", "--freq", "10", "--measured", path]), str(path),
                "more than 20,000 data rows; this command reads at most 20,000")

    @pytest.mark.parametrize("module,cmd", [
        ("rubber", ["stiffness"]), ("compliance", ["chamber", "--pv"]), ("ogden", ["fit-ogden", "--uniaxial"]),
        ("identification", ["identify", "inertia-track"])])
    def test_each_command_states_its_rows(self, run, tmp_path, monkeypatch, module, cmd):
        import importlib

        monkeypatch.setattr(importlib.import_module(f"hem_cli.steps.{module}"), "MAX_ROWS", 10)
        path = tmp_path / "rows.csv"
        path.write_text("time [s],displacement [mm],force [N],pressure [kPa],volume [mm^3],stretch,stress [MPa],dp [kPa],"
                        "q [cm^3/s]\n" + "".join(f"{i},{i},{i},{i},{i},{1 + i / 10},{i},{i},{i}\n" for i in range(11)))
        refused(run([*cmd, path]), str(path), "more than 10 data rows; this command reads at most 10")

    def test_rows_are_counted_before_arrow_reads_numbers(self, run, tmp_path, monkeypatch):
        import hem_cli.steps.rubber as stiffness
        import hem_cli.tables as tables

        monkeypatch.setattr(stiffness, "MAX_ROWS", 1000)
        monkeypatch.setattr(tables, "MAX_LINE_BYTES", 4096)  # the file is larger: it is counted
        path = fd_csv(tmp_path, "displacement [mm],force [N]", [f"{i},{i}" for i in range(5000)])
        refused(run(["stiffness", path]), str(path), "more than 1,000 data rows; this command reads at most 1,000")

    def test_rows_are_counted_before_pandas_reads_text(self, run, tmp_path, monkeypatch):
        import pandas

        import hem_cli.steps.rubber as stiffness
        import hem_cli.tables as tables

        monkeypatch.setattr(stiffness, "MAX_ROWS", 1000)
        monkeypatch.setattr(tables, "MAX_LINE_BYTES", 4096)
        monkeypatch.setattr(pandas, "read_csv", None)  # reading the whole file would be a TypeError (exit 1)
        path = fd_csv(tmp_path, "displacement [mm],force [N],note", [f"{i},{i},text" for i in range(5000)])
        refused(run(["stiffness", path]), str(path), "more than 1,000 data rows")

    def test_calibrate_counts_all_measured_files(self, run, tmp_path):
        path = tmp_path / "m.csv"
        path.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]\n" + "10,1,400,10\n" * 10001)
        refused(run(["calibrate", SHANGGUAN, "--linear", "--free", "Ri1", "--measured", path, "--measured", path]),
                "--measured", "20002 measured points in all; at most 20000")
