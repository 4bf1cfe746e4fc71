"""The experiments as objects (core.experiments), the orbit solver's options and states, and the
estimate type and identifiability rule the fits share (core.fitstats)."""

import math

import numpy as np
import pytest

from hem_cli.core.compare import measured_sweep, model_at
from hem_cli.core.experiments import Linear, Settled, Stepped, experiment_of
from hem_cli.core.fitstats import Estimate, stderr_too_large, too_correlated
from hem_cli.core.lp_model import closed_form_stiffness
from hem_cli.core.orbits import STATES, OrbitOptions, State
from hem_cli.core.stepped import Protocol, stepped_sweep
from hem_cli.core.sweep import sweep
from hem_cli.errors import InputError
from hem_cli.synthetic.family import family

F = np.array([4.0, 30.0])
A = np.array([1e-3, 0.2e-3])


@pytest.fixture(scope="module")
def mount():
    return family(3, "resistance", seed=7)[1]  # not tuned on


def test_linear_is_the_closed_form(mount):
    r = Linear().run(mount, F, A)
    K = closed_form_stiffness(mount, np.tile(F, A.size), force_linear=True)
    np.testing.assert_allclose(r.K_storage + 1j * r.K_loss, K, rtol=1e-12)
    assert list(r.state) == ["centred"] * 4 and all(type(s) is str for s in r.state)


def test_settled_and_stepped_run_what_their_functions_run(mount):
    s = Settled(OrbitOptions(ktol=2e-3)).run(mount, F, A[:1])
    ref = sweep(mount, F, A[:1], ktol=2e-3)
    np.testing.assert_array_equal(s.K_dyn, ref.K_dyn)
    assert s.method == ref.method
    p = Protocol(dwell=6, measure=2)
    t = Stepped(p, OrbitOptions(steps_per_period=256), check=False).run(mount, F, A[:1])
    ref = stepped_sweep(mount, F, A[:1], p, steps_per_period=256, check=False)
    np.testing.assert_array_equal(t.K_dyn, ref.K_dyn)


def test_model_at_runs_the_points_as_the_experiment_groups_them(mount):
    # an amplitude sweep at one frequency: one stepped test stepping through the amplitudes; the
    # settled and linear states: one run per amplitude
    m = measured_sweep([10.0, 10.0], [0.2e-3, 1e-3], K_dyn=[4e5, 4e5], loss_angle=[10.0, 10.0])
    p = Protocol(dwell=6, measure=2)
    stepped = Stepped(p, OrbitOptions(steps_per_period=256), check=False)
    one_test = stepped_sweep(mount, [10.0], [0.2e-3, 1e-3], p, steps_per_period=256, check=False)
    np.testing.assert_array_equal(model_at(mount, m, stepped).K, one_test.K_storage + 1j * one_test.K_loss)
    lin = model_at(mount, m, Linear()).K
    np.testing.assert_allclose(lin, closed_form_stiffness(mount, np.array([10.0, 10.0]), force_linear=True),
                               rtol=1e-12)


@pytest.mark.parametrize("kw, word", [({"rtol": 0.5}, "rtol"), ({"ktol": 0.0}, "ktol"),
                                      ({"steps_per_period": 30}, "multiple of 4"),
                                      ({"max_steps": 256}, "max_steps"), ({"rtol": math.nan}, "rtol")])
def test_orbit_options_are_checked_once_on_construction(kw, word):
    with pytest.raises(InputError, match=word):
        OrbitOptions(**kw)
    with pytest.raises(InputError, match=word):  # and sweep's keywords are the same options
        sweep(family(3, "stop")[0], [10.0], [1e-3], **kw)


def test_states_are_their_names():
    assert STATES == ("centred", "off-centre", "drifting", "non-periodic", "unknown")
    assert [str(s) for s in State] == list(STATES) and f"{State.OFF_CENTRE}" == "off-centre"
    assert OrbitOptions(test_cycles=1000).threshold == pytest.approx(10 ** 0.001)


def test_identifiability_rule():
    assert not stderr_too_large(0.5) and stderr_too_large(0.5000001) and stderr_too_large(math.nan)
    assert too_correlated(-0.995) and not too_correlated(0.99) and not too_correlated(math.nan)
    e = Estimate(name="Ii", value=-2.0, stderr=1.5)
    assert e.rel_stderr == 0.75 and e.determined and e.reason is None
    assert Estimate(name="Ri2", value=0.0, stderr=0.0, fixed=True, note="fixed").rel_stderr == 0.0
    held = Estimate(name="Ap", value=1.0, stderr=math.nan, identifiable=False, note="correlated")
    assert not held.determined and held.reason == "correlated" and math.isnan(held.rel_stderr)


def test_experiment_of_the_sweep_choices():
    p = Protocol(direction="down")
    assert experiment_of() == Settled() and experiment_of(linear=True) == Linear()
    assert experiment_of(protocol=p) == Stepped(p)
    with pytest.raises(InputError, match="no test protocol"):
        experiment_of(True, p)


def test_mount_of_a_set_carries_its_operating_conditions(tmp_path, mount):
    from conftest import ROOT

    from hem_cli.core.cavitation import WATER_GLYCOL_VAPOUR_PRESSURE
    from hem_cli.core.mount import Mount
    from hem_cli.params import lp_params, load_params, mount_of

    src = (ROOT / "configs/shangguan2006.yaml").read_text()
    plain = mount_of(load_params(str(ROOT / "configs/shangguan2006.yaml")))
    assert plain.static_pressure == 0.0 and plain.vapour_pressure == WATER_GLYCOL_VAPOUR_PRESSURE
    path = tmp_path / "preloaded.yaml"
    path.write_text(src.replace("mount:\n", "mount:\n  preload: {value: 1000, unit: N}\n", 1)
                    + "fluid:\n  vapour_pressure: {value: 3, unit: kPa}\n")
    pset = load_params(str(path))
    m = mount_of(pset)
    p = lp_params(pset)
    Ks = pset.value("rubber.Ks") or p.Kr
    # the static balance of the preloaded mount (core.cavitation.static_pressure):
    # F = Ks x + Ap P1, Ap x = C1 P1 + C2 P2 and P1 = P2 at rest: P1 = F / (Ks (C1 + C2) / Ap + Ap)
    assert m.static_pressure == pytest.approx(1000.0 / (Ks * (p.C1 + p.C2) / p.Ap + p.Ap), rel=1e-12)
    assert m.params == p and not m.cavitation_modelled and m.vapour_pressure == pytest.approx(3e3)
    r = Linear().run(Mount(mount, 1e5), F, A)  # the conditions do not enter the dynamics
    np.testing.assert_array_equal(r.K_dyn, Linear().run(mount, F, A).K_dyn)
