"""The stepped-sine protocol (a virtual rig) against an independent integration of the same
protocol (solve_ivp Radau on the five-state ODE), against the settled sweep, and its hysteresis."""

from dataclasses import replace

import numpy as np
import pytest

from hem_cli.core.stepped import Protocol, stepped_sweep
from hem_cli.core.sweep import sweep
from hem_cli.errors import InputError
from helpers import radau_protocol, stepped_mount as mount


@pytest.mark.slow
@pytest.mark.parametrize("contact", ["stop", "resistance", "spring"])
def test_stepped_frequency_sweep_equals_radau_of_the_protocol(contact):
    """1 mm, 20 then 60 Hz (the plate at its cage, the second step starting from the first's end
    state), a 4-cycle dwell measured over the last 2: within 0.2 % in Kd and 0.1 deg."""
    p = mount(contact)
    proto = Protocol(dwell=4, measure=2, start_offset=0.3)
    r = stepped_sweep(p, [60.0, 20.0], [1e-3], proto)  # given out of order: stepped up, reported as given
    K = radau_protocol(p, [(20.0, 1e-3), (60.0, 1e-3)], 4, 2, start_offset=0.3)[::-1]
    assert r.converged.all()
    np.testing.assert_array_less(np.abs(r.K_dyn / np.abs(K) - 1), 2e-3)
    np.testing.assert_array_less(np.abs(r.loss_angle - np.degrees(np.angle(K))), 0.1)


@pytest.mark.slow
def test_stepped_amplitude_sweep_is_one_test_and_equals_radau():
    """One frequency, several amplitudes: one test stepping through the amplitudes (down here)."""
    p = mount("stop")
    r = stepped_sweep(p, [40.0], [0.2e-3, 1e-3], Protocol(direction="down", dwell=4, measure=2))
    K = radau_protocol(p, [(40.0, 1e-3), (40.0, 0.2e-3)], 4, 2)[::-1]
    np.testing.assert_array_less(np.abs(r.K_dyn / np.abs(K) - 1), 2e-3)
    np.testing.assert_array_less(np.abs(r.loss_angle - np.degrees(np.angle(K))), 0.1)
    alone = stepped_sweep(p, [40.0], [0.2e-3], Protocol(dwell=4, measure=2))
    assert abs(alone.K_dyn[0] / r.K_dyn[0] - 1) > 1e-3  # the state carried from 1 mm matters


@pytest.mark.parametrize("X", [1e-3, 1e-4])
def test_long_dwell_reaches_the_settled_sweep(X):
    """A 100-cycle dwell on the example mount reaches the periodic orbits `sweep` solves for:
    within 0.03 % in Kd and 0.03 deg, and the measured cycles periodic."""
    f = [3.0, 10.0, 40.0, 150.0]
    r = stepped_sweep(mount(), f, [X], Protocol(dwell=100))
    s = sweep(mount(), f, [X])
    np.testing.assert_array_less(np.abs(r.K_dyn / s.K_dyn - 1), 3e-4)
    np.testing.assert_array_less(np.abs(r.loss_angle - s.loss_angle), 0.03)
    assert (r.state == "centred").all() and (r.residual < 1e-6).all()


@pytest.mark.slow
def test_up_and_down_differ_where_two_stable_states_coexist():
    """Spring contact at 0.1 mm: near 164 Hz the plate's resonance has two stable periodic states;
    a test coming from below stays on the one it was on (Kd ~0.84 kN/mm, 24 deg at 164 Hz) and one
    coming from above on the other (0.97 kN/mm, 9 deg). Away from it, up and down agree."""
    p = mount("spring")
    f = np.linspace(150, 200, 26)
    proto = dict(dwell=40, measure=5)
    up = stepped_sweep(p, f, [1e-4], Protocol(direction="up", **proto))
    down = stepped_sweep(p, f, [1e-4], Protocol(direction="down", **proto))
    assert up.converged.all() and down.converged.all()
    both = (f >= 162) & (f <= 166)
    assert (np.abs(up.loss_angle - down.loss_angle)[both] > 10).all()
    assert (up.residual[both] < 1e-3).all() and (down.residual[both] < 1e-3).all()  # both periodic
    apart = (f < 160) | (f > 170)
    np.testing.assert_array_less(np.abs(up.K_dyn / down.K_dyn - 1)[apart], 1e-3)


# resistance family mount 2 (not tuned on) with the paper's contact (E = 2e9 N s/m^5, gamma 9, gap
# 0.4 mm): `--protocol stepped --direction up --dwell 20 --measure 5 --start-offset 0.05 --freq 1:3
# --points 9 --amplitude 1mm`. The plate creeps from 0.02 to 1.0 gap over the test. Reference, computed
# once: the same protocol on uniform grids of 32768 and 65536 steps per period (check=False), Richardson-
# extrapolated (65536 steps alone is within 0.0004 deg; 16384 within 0.02). Kd [N/m], loss angle [deg].
CREEP_KD = [463793.3, 462804.07, 461607.37, 460213.45, 458713.35, 457249.56, 456138.53, 456377.54, 460432.2]
CREEP_DEG = [3.9698, 4.7012, 5.5966, 6.7034, 8.085, 9.8276, 12.1022, 15.3161, 19.829]


@pytest.mark.slow
def test_step_control_checks_the_state_a_creeping_plate_hands_on():
    """The step doubling compares each whole test with one on half the steps that carries its own
    states, K* and the state handed to the next step (plate position, pressure): where the plate
    creeps, the drift's time-stepping error is carried from step to step, which a check of the
    measured cycles' K* from a shared start does not see (it kept 2048 steps, 0.65 deg low at 3 Hz).
    Within 0.1 deg and 0.1 % of the reference (measured: 0.03 deg, 0.006 %), converged."""
    from hem_cli.synthetic.family import family

    q = family(100, "resistance")[2]
    q = replace(q, decoupler=replace(q.decoupler, contact="resistance", E=2e9, gamma=9.0, gap=0.4e-3))
    proto = Protocol(direction="up", dwell=20, measure=5, start_offset=0.05)
    r = stepped_sweep(q, np.geomspace(1, 3, 9), [1e-3], proto)
    assert r.converged.all(), r.warnings
    assert r.decoupler_offset[0] < 0.05 and r.decoupler_offset[-1] > 0.9  # the plate creeps out
    np.testing.assert_array_less(np.abs(r.loss_angle - CREEP_DEG), 0.1)
    np.testing.assert_array_less(np.abs(r.K_dyn / CREEP_KD - 1), 1e-3)


def test_without_decoupler():
    p = mount(decoupler=False)
    r = stepped_sweep(p, [5.0, 50.0], [1e-3], Protocol(dwell=60))
    s = sweep(p, [5.0, 50.0], [1e-3])
    np.testing.assert_array_less(np.abs(r.K_dyn / s.K_dyn - 1), 1e-4)
    assert np.isnan(r.decoupler_offset).all() and (r.state == "centred").all()


def test_dwell_cycles_rule():
    proto = Protocol(dwell=20, dwell_time=0.5)
    np.testing.assert_array_equal(proto.cycles([1.0, 40.0, 100.0, 101.0]), [20, 20, 50, 51])


@pytest.mark.parametrize("kwargs, where", [
    (dict(direction="sideways"), "--direction"),
    (dict(dwell=0), "--dwell"),
    (dict(dwell=2.5), "--dwell"),
    (dict(dwell=3, measure=5), "--measure"),
    (dict(dwell_time=float("nan")), "--dwell-time"),
    (dict(dwell_time=-1.0), "--dwell-time"),
    (dict(start_offset=1.5), "--start-offset"),
])
def test_bad_protocol(kwargs, where):
    with pytest.raises(InputError) as e:
        Protocol(**kwargs)
    assert e.value.where == where


def test_too_long_a_test_is_refused_before_it_runs():
    with pytest.raises(InputError, match="cap"):
        stepped_sweep(mount(), np.geomspace(1, 200, 1000), [1e-3], Protocol(dwell=10_000, measure=5))


# ------------------------------------------------------------------ the CLI

def test_cli_stepped_sweep_equals_the_library_and_states_its_protocol(run, tmp_path):
    from conftest import ROOT
    from hem_cli.io.protocol import read_protocol_line
    from hem_cli.params import load_params, lp_params
    from hem_cli.tables import read_table

    src = ROOT / "configs/shangguan2006.yaml"
    out = tmp_path / "s.csv"
    result = run(["sweep", src, "--protocol", "stepped", "--freq", "20,40,60", "--amplitude", "1mm",
                  "--direction", "down", "--dwell", "6", "--measure", "2", "--start-offset", "0.5", "-o", out])
    assert result.exit_code == 0, result.stderr
    proto = Protocol(direction="down", dwell=6, measure=2, start_offset=0.5)
    assert read_protocol_line(out) == proto
    lib = stepped_sweep(lp_params(load_params(src)), [20.0, 40.0, 60.0], [1e-3], proto)
    table = read_table(out)
    assert table.get("K_dyn") == pytest.approx(lib.K_dyn, rel=1e-9)
    assert table.get("loss_angle") == pytest.approx(lib.loss_angle, abs=1e-8)
    assert [line.split(",")[10] for line in out.read_text().splitlines()[2:]] == list(lib.state)


@pytest.mark.parametrize("args, where", [
    (["--dwell", "10"], "--dwell"),  # settled: a protocol option would be ignored
    (["--protocol", "stepped", "--linear"], "--linear"),
    (["--protocol", "stepped", "--dwell", "3", "--measure", "5"], "--measure"),
    (["--protocol", "stepped", "--dwell-time", "2mm"], "--dwell-time"),
    (["--protocol", "stepped", "--start-offset", "nan"], "--start-offset"),
])
def test_cli_bad_protocol_options(run, tmp_path, args, where):
    from conftest import ROOT

    out = tmp_path / "s.csv"
    result = run(["sweep", ROOT / "configs/shangguan2006.yaml", "--freq", "10", "-o", out, *args])
    assert result.exit_code == 3, result.stderr
    assert result.stderr.startswith(f"hem: error: {where}: ")
    assert not out.exists()


def test_protocol_line_errors_name_file_and_line(tmp_path):
    from hem_cli.io.protocol import read_protocol_line

    bad = tmp_path / "m.csv"
    bad.write_text("# rig 7\n# protocol: stepped dwell=3 measure=5\nfrequency [Hz]\n")
    with pytest.raises(InputError) as e:
        read_protocol_line(bad)
    assert e.value.where == f"{bad}:2"
    bad.write_text("# protocol: stepped dwel=3\n")
    with pytest.raises(InputError, match="dwel=3"):
        read_protocol_line(bad)
    ok = tmp_path / "ok.csv"
    ok.write_text("# protocol: settled\nfrequency [Hz]\n")
    assert read_protocol_line(ok) is None


@pytest.mark.slow
def test_cli_hysteresis_up_and_down_in_one_plot(run, tmp_path):
    """The spring-contact mount stepped up, then down with the up run overlaid (--measured): the
    error table shows the branches apart (over 10 deg at the coexisting states), the plot is written."""
    from helpers import example_set

    path, _ = example_set(tmp_path)
    path.write_text(path.read_text().replace("gap:", "contact: spring, E: 2e5 Pa, gamma: 9, gap:"))
    common = ["--protocol", "stepped", "--freq", "150:200", "--points", "26", "--spacing", "linear",
              "--amplitude", "0.1mm", "--dwell", "40"]
    up, png = tmp_path / "up.csv", tmp_path / "hysteresis.png"
    assert run(["sweep", path, *common, "--direction", "up", "-o", up]).exit_code == 0
    res = run(["sweep", path, *common, "--direction", "down", "--measured", up, "--plot", png,
               "-o", tmp_path / "down.csv"])
    assert res.exit_code == 0, res.stderr
    assert png.stat().st_size > 10_000
    row = [line for line in res.stderr.splitlines() if "0.1 " in line and "deg" in line][0]
    assert float(row.split("│")[-2].split()[0]) > 10  # max loss-angle difference between the branches
