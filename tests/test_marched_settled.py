"""`converged` means converged for a marched test's reading: the reading a sweep reports where no
stable periodic orbit exists equals the state a long march settles to, or it is not converged.

The case (issue 27): a resistance-law plate (the paper's contact form, E = 2e9 N s/m^5, gamma 9,
gap 0.4 mm) rattling near the centre gives readings that agree within 0.2 % for 150 cycles, then
escapes to a held position beyond its gap, where the loss angle is up to 0.6 deg higher. A test
cut short on readings that merely agree reported the rattle, `converged` true.
"""

import dataclasses

import numpy as np

from hem_cli.core.orbits import periodic_orbit
from hem_cli.core.sweep import sweep
from hem_cli.synthetic.family import family

# resistance family mount 53 (not tuned on) with the contact; 1 mm
MOUNT = family(100, "resistance")[53]
MOUNT = dataclasses.replace(MOUNT, decoupler=dataclasses.replace(
    MOUNT.decoupler, contact="resistance", E=2e9, gamma=9.0, gap=0.4e-3))
# Kd [N/m] and loss angle [deg] of 3000-cycle marches, computed once: from the linearised state
# with the plate 0.01 gap off centre, fixed-step SDIRK2 on uniform grids of 4096 steps per period
# (OrbitModel.run, no error control, no cutting short), K* over the last 50 cycles; on 8192 steps
# the same to 1e-9 and 1e-6 deg. The plate is held at 1.15, 1.17, 1.19 gap. A test cut short on
# agreeing readings read 0.47, 0.51 and 0.03 deg low (at 1.1 Hz after 150 cycles, residual 22).
LONG_MARCH = {1.1: (214199.2527, 1.987401), 1.3: (213998.9579, 2.416542), 1.6: (213686.6698, 3.109119)}


def test_a_rattle_that_escapes_later_is_read_where_it_settles():
    """At 1.1, 1.3 and 1.6 Hz every reading is converged and equals the long march to 0.3 % in Kd
    and 0.2 deg (measured: 0.002 % and 0.005 deg at most)."""
    f = np.array(list(LONG_MARCH))
    o = periodic_orbit(MOUNT, f, np.full(f.size, 1e-3))
    for j, fj in enumerate(f):
        kd, phi = LONG_MARCH[fj]
        assert o.converged[j], o.notes[j]
        assert abs(abs(o.K[j]) / kd - 1) < 3e-3, (fj, abs(o.K[j]))
        assert abs(np.degrees(np.angle(o.K[j])) - phi) < 0.2, (fj, np.degrees(np.angle(o.K[j])))
        assert o.offset[j] > 1.0  # held beyond its gap, as in the long march


def test_a_reading_that_has_not_settled_is_not_converged_and_check_does_not_use_it():
    """The same plate in a 300-cycle test: at 1.1 Hz it is still creeping out when the test ends (its
    chunk readings move by 0.3 %), so the reading is not converged, says why, the sweep warns, and
    a `hem check` target over it is not decided (it reads `converged`)."""
    from hem_cli.core.spec import Target, evaluate

    r = sweep(MOUNT, [1.0, 1.1, 1.2], [1e-3], test_cycles=300)
    assert not r.converged[1] and r.state[1] == "non-periodic"
    assert any(w.startswith("not converged at 1.1 Hz, 1 mm: marched test not settled") for w in r.warnings)
    t = Target(name="peak", quantity="loss_angle", statistic="max", amplitude=1e-3, band=(1.0, 1.2), min=1.0)
    res = evaluate(t, r.frequency, r.amplitude, r.loss_angle, r.converged)
    assert not res.passed and np.isnan(res.value) and "not converged" in res.note
