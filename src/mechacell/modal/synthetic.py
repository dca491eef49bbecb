"""Synthetic tap tests from a known structure, to check the chain that measures one.

The response is the exact band-limited response to the sampled hammer force: the force's
DFT times the structure's FRF, on a record padded long enough that the last hit has
decayed before the periodic transform wraps. It is what an ideal anti-aliased
acquisition of that structure would record, so an identification that recovers the
structure from it is right for the reasons it claims.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..structures import ModalStructure, Mode
from .taptest import Channel, TapTest

__all__ = ["synthetic_tap_test", "hammer_pulse", "random_modal_structure"]


def hammer_pulse(t: np.ndarray, t0: float, peak_n: float, width_s: float) -> np.ndarray:
    """A half-sine force pulse [N] starting at ``t0`` (a hammer tip's contact)."""
    x = (t - t0) / width_s
    return np.where((x >= 0) & (x <= 1), peak_n * np.sin(np.pi * np.clip(x, 0, 1)), 0.0)


def synthetic_tap_test(receptance, *, fs: float = 10240.0, hits: int = 5,
                       spacing_s: float = 1.0, peak_n: float = 200.0,
                       width_s: float | None = None, quantity: str = "acceleration",
                       noise: float = 0.0, force_noise: float = 0.0,
                       double_hit: int | None = None, double_hit_delay_s: float = 0.004,
                       decay_s: float = 1.0, name: str = "x",
                       seed: int = 0) -> TapTest:
    """A tap test of a structure given by its receptance.

    Parameters
    ----------
    receptance
        Callable ``f_hz -> H(i2πf)`` [m/N] (e.g. a :class:`~mechacell.structures`
        object's ``frf(f)[:, 0, 0]``), or a mapping of channel names to such callables:
        several responses to the same hits (a tap test at several points).
    fs, hits, spacing_s
        Sample rate [Hz], number of hits and their spacing [s].
    peak_n, width_s
        Hammer pulse peak [N] and contact time [s] (default 2.5 samples: a hard tip whose
        force spectrum stays flat to about a third of the sample rate).
    quantity
        Response channel: ``"displacement"``, ``"velocity"`` or ``"acceleration"``.
    noise, force_noise
        White noise on the response and on the force, as fractions of each signal's
        peak.
    double_hit
        Index of a hit that bounces (a second pulse of 30 % after
        ``double_hit_delay_s``), or None.
    decay_s
        Zero padding after the last hit [s] before the periodic transform wraps.
    name
        The response channel's name (``x`` / ``y`` sets the direction), for one callable.
    seed
        Noise seed.

    Returns
    -------
    TapTest
    """
    if quantity not in ("displacement", "velocity", "acceleration"):
        raise InputError(f"unknown quantity {quantity!r}")
    width_s = 2.5 / fs if width_s is None else width_s
    if width_s * fs < 2:
        raise InputError(f"a {width_s * 1e3:g} ms pulse is not resolved at {fs:g} Hz: "
                         "the contact needs two samples at least")
    n = int(round(hits * spacing_s * fs))
    pad = int(round(decay_s * fs))
    t = np.arange(n + pad) / fs
    force = np.zeros_like(t)
    for k in range(hits):
        t0 = 0.01 + k * spacing_s
        force += hammer_pulse(t, t0, peak_n * (1 + 0.1 * np.sin(k)), width_s)
        if double_hit == k:
            force += hammer_pulse(t, t0 + double_hit_delay_s, 0.3 * peak_n, width_s)
    freq = np.fft.rfftfreq(t.size, 1 / fs)
    power = {"displacement": 0, "velocity": 1, "acceleration": 2}[quantity]
    unit = {"displacement": "m", "velocity": "m_s", "acceleration": "m_s2"}[quantity]
    rng = np.random.default_rng(seed)
    spectrum = np.fft.rfft(force)
    responses = receptance if isinstance(receptance, dict) else {name: receptance}
    channels = []
    for ch_name, rec in responses.items():
        h = np.zeros(freq.size, complex)
        h[1:] = rec(freq[1:])
        h *= (2j * np.pi * freq) ** power
        x = np.fft.irfft(spectrum * h, n=t.size)[:n]
        x = x + noise * np.max(np.abs(x)) * rng.standard_normal(n)
        channels.append(Channel(ch_name, quantity, x, unit))
    f_meas = force[:n] + force_noise * peak_n * rng.standard_normal(n)
    return TapTest(t[:n], f_meas, tuple(channels), "synthetic tap test")


def random_modal_structure(rng: np.random.Generator, direction=(1.0, 0.0)):
    """A random test structure: 2-5 modes in 60-1500 Hz at least 10 % apart, damping
    0.5-3 %, modal masses 0.5-20 kg; from 3 modes on, the lowest two made a close pair
    3-8 % apart with damping that keeps their modal overlap below 2/3 (separable, but
    only just: the hard case of an identification).

    Parameters
    ----------
    rng
        The random generator (its seed makes the structure).
    direction
        The modes' direction.

    Returns
    -------
    ModalStructure
    """

    n = int(rng.integers(2, 6))
    while True:
        f = np.sort(rng.uniform(60, 1500, n))
        if np.all(np.diff(f) / f[:-1] > 0.1):
            break
    if n >= 3:
        f[1] = f[0] * (1 + rng.uniform(0.03, 0.08))
        f = np.sort(f)
    z = rng.uniform(0.005, 0.03, n)
    if n >= 3:
        z[:2] = np.minimum(z[:2], (f[1] / f[0] - 1) / 3)
    m = rng.uniform(0.5, 20, n)
    return ModalStructure(tuple(Mode(tuple(direction), float(a), float(b), float(c))
                                for a, b, c in zip(f, z, m, strict=True)))
