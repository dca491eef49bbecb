"""What a simulation returns: time series, limit events, and the divergence error."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, SimulationDiverged
from .analysis import sine_amplitudes

__all__ = ["LimitEvent", "LimitFlags", "SimResult", "SimulationDiverged", "events_from_flags"]


@dataclass(frozen=True)
class LimitEvent:
    """A limit that was hit: which, where, first and last time, share of samples."""

    kind: str
    channel: str
    first_time_s: float
    last_time_s: float
    samples: int
    fraction: float

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def events_from_flags(t, flags, names, kinds: dict[int, str]) -> list[LimitEvent]:
    """One event per (bit, channel) that is set at least once in ``flags`` (n x channels)."""
    out = []
    for bit, kind in kinds.items():
        hit = (flags & bit) > 0
        for j, name in enumerate(names):
            col = hit[:, j]
            if col.any():
                idx = np.flatnonzero(col)
                out.append(LimitEvent(kind, name, float(t[idx[0]]), float(t[idx[-1]]),
                                      int(idx.size), float(idx.size / col.size)))
    return out


@dataclass(frozen=True)
class LimitFlags:
    """A run's limit flags per sample, by group: ``(flags (n x channels), channel
    names, {bit: kind})``; what its :class:`LimitEvent` records are made from."""

    t: np.ndarray
    groups: tuple

    def events(self, t0: float = -np.inf, t1: float = np.inf) -> list[LimitEvent]:
        """The events of the samples with ``t0 <= t < t1`` (the whole run by default;
        each event's fraction is of that window's samples)."""
        keep = (self.t >= t0) & (self.t < t1)
        out = []
        for flags, names, kinds in self.groups:
            out += events_from_flags(self.t[keep], flags[keep], names, kinds)
        return out


@dataclass
class SimResult:
    """Time series at the controller's sample instants and the limit events.

    ``outputs`` holds every plant output (columns named by ``output_names``),
    ``measurements`` what the controller read, ``dac`` the commands, ``amplifier`` the
    amplifier output voltages and ``stack`` the voltages reaching the plant after
    hysteresis and creep. SI units.
    """

    t: np.ndarray
    outputs: np.ndarray
    output_names: list[str]
    measurements: np.ndarray
    dac: np.ndarray
    amplifier: np.ndarray
    stack: np.ndarray
    references: np.ndarray
    events: list[LimitEvent] = field(default_factory=list)
    dt: float = 0.0
    #: the flags per sample the events come from (None where a run did not keep them)
    flags: LimitFlags | None = None

    def events_between(self, t0: float, t1: float) -> list[LimitEvent]:
        """The limit events of the samples with ``t0 <= t < t1`` [s] (a protocol's
        phase: a positioning step's limit is not the cut's)."""
        if self.flags is None:
            raise InputError("this run kept no flags per sample")
        return self.flags.events(t0, t1)

    def output(self, name: str) -> np.ndarray:
        """One plant output by name."""
        if name not in self.output_names:
            raise KeyError(f"no output {name!r}; outputs: {', '.join(self.output_names)}")
        return self.outputs[:, self.output_names.index(name)]

    def events_of(self, kind: str) -> list[LimitEvent]:
        return [e for e in self.events if e.kind == kind]

    def amplitudes(self, name: str | list[str], freqs, *, t_start: float | None = None,
                   t_end: float | None = None) -> np.ndarray:
        """Steady-state amplitude of output ``name`` at ``freqs`` [Hz] (sine fit); a list
        of names gives (n_freq, n_names) from one fit."""
        y = (self.output(name) if isinstance(name, str)
             else np.column_stack([self.output(n) for n in name]))
        return sine_amplitudes(self.t, y, freqs, t_start=t_start, t_end=t_end)
