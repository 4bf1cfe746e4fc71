"""The experiments a mount's dynamic stiffness is predicted for, as objects: each one `.run(mount,
frequencies, amplitudes)` and returns a `sweep.SweepResult` (flat arrays, amplitude-major).

- `Settled(options)`: the periodic steady state a long test settles to (`sweep.sweep`, the orbit
  solver with its `OrbitOptions`);
- `Stepped(protocol, options)`: a stepped-sine rig test marched on the model
  (`stepped.stepped_sweep`, its `OrbitOptions` the step counts; check=False marches on
  steps_per_period exactly, for calibration);
- `Linear()`: the linearised model by its closed form (Ri2, Rd2 and the contact dropped).

The mount is a `mount.Mount` (the LP parameters with the operating conditions) or the
`lp_model.LPParams` alone; the experiments run its LP parameters. `point_groups` says how the points
of a measured sweep are run: one run per amplitude, except a stepped test of several amplitudes
at one frequency, which is one test stepping through them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from hem_cli.core.lp_model import LPParams
from hem_cli.core.mount import Mount, lp_of
from hem_cli.errors import InputError

__all__ = ["Experiment", "Settled", "Stepped", "Linear", "experiment_of"]


class Experiment(ABC):
    """An experiment on a mount (module docstring)."""

    @abstractmethod
    def run(self, mount: Mount | LPParams, frequencies, amplitudes):
        """The `SweepResult` over frequencies [Hz] x amplitudes [m] (peak)."""

    def point_groups(self, frequency: np.ndarray, amplitude: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The runs that give K* at the points (frequency[i], amplitude[i]): (rows, frequencies,
        amplitudes) per run, one per amplitude."""
        from hem_cli.core.compare import amplitude_groups

        return [(rows, frequency[rows], np.array([amplitude[rows[0]]])) for rows in amplitude_groups(amplitude)]


@dataclass(frozen=True)
class Settled(Experiment):
    """The settled periodic state (`sweep.sweep`); options: its `orbits.OrbitOptions` (None: the
    defaults)."""

    options: object = None

    def run(self, mount: Mount | LPParams, frequencies, amplitudes):
        from hem_cli.core.sweep import sweep

        return sweep(lp_of(mount), frequencies, amplitudes, options=self.options)


@dataclass(frozen=True)
class Linear(Experiment):
    """The linearised model's closed form (`sweep.sweep(linear=True)`)."""

    def run(self, mount: Mount | LPParams, frequencies, amplitudes):
        from hem_cli.core.sweep import sweep

        return sweep(lp_of(mount), frequencies, amplitudes, linear=True)


@dataclass(frozen=True)
class Stepped(Experiment):
    """A stepped-sine rig test with the given `stepped.Protocol` (`stepped.stepped_sweep`)."""

    protocol: object = None  # a stepped.Protocol; None: the default one
    options: object = None  # its orbits.OrbitOptions; None: stepped.STEPPED_OPTIONS
    check: bool = True

    def run(self, mount: Mount | LPParams, frequencies, amplitudes):
        from hem_cli.core.stepped import Protocol, stepped_sweep

        return stepped_sweep(lp_of(mount), frequencies, amplitudes, Protocol() if self.protocol is None else self.protocol,
                             options=self.options, check=self.check)

    def point_groups(self, frequency, amplitude):
        if np.unique(frequency).size == 1 and frequency.size > 1:  # one test stepping through the amplitudes
            return [(np.arange(frequency.size), frequency[:1], np.asarray(amplitude, float))]
        return super().point_groups(frequency, amplitude)


def experiment_of(linear: bool = False, protocol=None) -> Experiment:
    """The experiment of `hem sweep`'s choices: --linear (Linear), a test protocol (Stepped), else
    Settled; InputError for both (the closed form has no protocol)."""
    if protocol is not None and linear:
        raise InputError("the linear closed form has no test protocol", where="--linear",
                         hint="leave out --linear or --protocol stepped")
    return Linear() if linear else Settled() if protocol is None else Stepped(protocol)
