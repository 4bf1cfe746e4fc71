"""LP model: closed forms (DESIGN 4.2) and bad input."""

import numpy as np
import pytest

from hem_cli.core.lp_model import Decoupler, LPParams, closed_form_stiffness
from hem_cli.errors import InputError
from hem_cli.synthetic import EXAMPLE_MOUNT as M


def track_only(**kw):
    base = dict(Kr=M["Kr"], Br=M["Br_viscous"], Ap=M["Ap"], C1=M["C1"], C2=M["C2"], Ii=M["Ii"], Ri1=M["Ri1"])
    base.update(kw)
    return LPParams(**base)


def test_track_only_closed_form_is_design_formula():
    p = track_only()
    f = np.geomspace(1, 200, 30)
    w = 2 * np.pi * f
    K = (p.Kr + 1j * w * p.Br + (p.Ap**2 / p.C1) * (1 / p.C2 - p.Ii * w**2 + 1j * w * p.Ri1)
         / (1 / p.C1 + 1 / p.C2 - p.Ii * w**2 + 1j * w * p.Ri1))
    np.testing.assert_allclose(closed_form_stiffness(p, f), K, rtol=1e-12)


def test_decoupler_closed_form_limits():
    # a decoupler with huge inertance carries no flow; the held plate then transmits Ad (P1 - P2)
    # less than the track-only force: K = K_track - Ad dP/X, dP/X = (Ap/C1) s Zi / (s Zi + 1/C1 + 1/C2)
    d = Decoupler(Id=1e30, Rd1=0.0, Rd2=0.0, Ad=M["Ad"], gap=1.0, E=0.0, gamma=10, contact="resistance")
    f = np.geomspace(1, 200, 7)
    s = 2j * np.pi * f
    sZi = s * (s * M["Ii"] + M["Ri1"])
    dP = (M["Ap"] / M["C1"]) * sZi / (sZi + 1 / M["C1"] + 1 / M["C2"])
    np.testing.assert_allclose(closed_form_stiffness(track_only(decoupler=d), f),
                               closed_form_stiffness(track_only(), f) - M["Ad"] * dP, rtol=1e-9)
    # static limit: both chambers in series with the rubber, K -> Kr + Ap^2/(C1+C2)
    d = Decoupler(Id=M["Id"], Rd1=M["Rd1"], Rd2=0.0, Ad=M["Ad"], gap=1.0, E=0.0, gamma=10, contact="resistance")
    K0 = closed_form_stiffness(track_only(decoupler=d, Br=0.0), [1e-6])[0]
    assert K0.real == pytest.approx(M["Kr"] + M["Ap"] ** 2 / (M["C1"] + M["C2"]), rel=1e-6)


def test_loss_factor_gives_j_eta_kr():
    p = track_only(Ap=1e-9, loss_factor=0.07)
    K = closed_form_stiffness(p, [3.0, 50.0])
    np.testing.assert_allclose(K, p.Kr * (1 + 0.07j), rtol=1e-6)


@pytest.mark.parametrize("kw, word", [
    (dict(C1=-1e-10), "C1"), (dict(Ii=0.0), "Ii"), (dict(Kr=np.nan), "Kr"),
    (dict(Ri2=-1.0), "Ri2"), (dict(Ap=np.inf), "Ap"),
])
def test_bad_params(kw, word):
    with pytest.raises(InputError, match=word):
        closed_form_stiffness(track_only(**kw), [10.0])


def test_bad_frequency_and_nonlinear():
    with pytest.raises(InputError, match="frequency"):
        closed_form_stiffness(track_only(), [0.0])
    with pytest.raises(InputError, match="nonlinear"):
        closed_form_stiffness(track_only(Ri2=1e11), [10.0])


def test_spring_contact_needs_odd_gamma():
    d = Decoupler(M["Id"], M["Rd1"], 0.0, M["Ad"], M["gap"], 0.0, 10.0, contact="spring")
    with pytest.raises(InputError, match="odd"):
        closed_form_stiffness(track_only(decoupler=d), [10.0])
    d = Decoupler(M["Id"], M["Rd1"], 0.0, M["Ad"], M["gap"], 0.0, 9.0, contact="bump")
    with pytest.raises(InputError, match="contact"):
        closed_form_stiffness(track_only(decoupler=d), [10.0])
