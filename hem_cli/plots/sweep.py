"""Plots of LP sweeps and time histories (matplotlib, Agg backend, imported lazily)."""

import numpy as np


def plot_sweep(result, path, measured=None):
    """Kd [N/mm] and loss angle [deg] vs frequency (log axis), one curve per amplitude.

    measured : optional dict with arrays frequency [Hz], K_dyn [N/m], loss_angle [deg] and
    optionally amplitude [m], overlaid as markers. Non-converged points are marked with x.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for A in np.unique(result.amplitude):
        m = result.amplitude == A
        lab = f"{A * 1e3:g} mm"
        a1.plot(result.frequency[m], result.K_dyn[m] / 1e3, label=lab)
        a2.plot(result.frequency[m], result.loss_angle[m], label=lab)
        bad = m & ~result.converged
        a1.plot(result.frequency[bad], result.K_dyn[bad] / 1e3, "kx")
        a2.plot(result.frequency[bad], result.loss_angle[bad], "kx")
    if measured is not None:
        a1.plot(measured["frequency"], np.asarray(measured["K_dyn"]) / 1e3, "o", mfc="none",
                label="measured")
        a2.plot(measured["frequency"], measured["loss_angle"], "o", mfc="none", label="measured")
    a1.set_xscale("log")
    a1.set_ylabel("Kd [N/mm]")
    a2.set_ylabel("loss angle [deg]")
    a2.set_xlabel("frequency [Hz]")
    a1.legend()
    a1.grid(True, which="both", alpha=0.3)
    a2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_history(history, path):
    """x, F, P1, Qi/Qd and xd over time for one periodic steady state."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = history
    fig, ax = plt.subplots(5, 1, sharex=True, figsize=(7, 9))
    t = h.t * 1e3
    ax[0].plot(t, h.x * 1e3); ax[0].set_ylabel("x [mm]")
    ax[1].plot(t, h.F); ax[1].set_ylabel("F [N]")
    ax[2].plot(t, h.P1 / 1e3, label="P1"); ax[2].plot(t, h.P2 / 1e3, label="P2")
    ax[2].set_ylabel("P [kPa]"); ax[2].legend()
    ax[3].plot(t, h.Qi * 1e6, label="Qi"); ax[3].plot(t, h.Qd * 1e6, label="Qd")
    ax[3].set_ylabel("Q [cm^3/s]"); ax[3].legend()
    ax[4].plot(t, h.xd * 1e3); ax[4].set_ylabel("xd [mm]"); ax[4].set_xlabel("t [ms]")
    fig.suptitle(f"{h.frequency:g} Hz, {h.amplitude * 1e3:g} mm")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
