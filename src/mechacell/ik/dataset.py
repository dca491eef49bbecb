"""IK data sets: unique random joint samples of the learned joints, their FK poses, and a
seeded 70/15/15 split (thesis Section II §3.2–3.3), saved with their provenance.

Inputs are the pose features of :func:`~mechacell.robotics.robot.pose_features`
(position in metres and the 6D orientation); outputs the learned joints [rad].
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError, require_int
from ..io.files import new_file
from ..robotics.robot import Robot, pose_features

__all__ = ["IKDataset", "make_dataset", "load_dataset", "SPLIT"]

SPLIT = (0.70, 0.15, 0.15)


@dataclass(frozen=True)
class IKDataset:
    """Joint samples ``q`` (N, n_learn), features ``x`` (N, 9), split index arrays."""

    q: np.ndarray
    x: np.ndarray
    train: np.ndarray
    val: np.ndarray
    test: np.ndarray
    meta: dict

    def part(self, name: str):
        idx = {"train": self.train, "val": self.val, "test": self.test}[name]
        return self.x[idx], self.q[idx]

    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` (arrays plus the metadata as JSON). Refuses to overwrite."""
        path = new_file(path, ".npz")
        np.savez_compressed(path, q=self.q, x=self.x, train=self.train, val=self.val,
                            test=self.test, meta=json.dumps(self.meta))
        return path


#: redraw rounds for duplicated samples before the ranges are judged too narrow for n
_MAX_REDRAWS = 50


def _bytes_per_sample(robot: Robot) -> int:
    """Peak memory of one sample while the set is made: the joints, the features and the
    FK's 4x4 transforms per joint (with the temporaries, about twice that)."""
    return 2 * 8 * (robot.n_joints + len(robot.learn) + 9 + 16 * (robot.n_joints + 2))


def _memory_bytes() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


#: the smallest share of the learned ranges a ``keep`` rule may accept
_MIN_ACCEPTED = 1e-3


def _draw(rng, lo, hi, n: int, keep) -> np.ndarray:
    """``n`` rows uniform in [lo, hi] that ``keep`` accepts (all rows without one)."""
    if keep is None:
        return rng.uniform(lo, hi, (n, lo.size))
    rows, have, tried = [], 0, 0
    while have < n:
        m = max(64, 2 * (n - have))
        q = rng.uniform(lo, hi, (m, lo.size))
        q = q[keep(q)]
        tried += m
        rows.append(q)
        have += len(q)
        if tried > 1000 and have < _MIN_ACCEPTED * tried:
            raise InputError(f"the learned ranges {np.column_stack([lo, hi]).tolist()} hold "
                             f"almost no configuration on the asked branch ({have} of "
                             f"{tried} draws); widen the ranges or ask another branch")
    return np.concatenate(rows)[:n]


def make_dataset(robot: Robot, n: int = 10_000, seed: int = 0, split=SPLIT,
                 keep=None) -> IKDataset:
    """``n`` unique joint samples drawn uniformly in the learned ranges, held joints fixed.

    Parameters
    ----------
    robot : the robot; its ``learn`` joints are sampled, the others held.
    n : number of samples (>= 10, and no more than half this machine's memory holds).
    seed : seed of the draw and the split (>= 0).
    split : train, validation and test shares.
    keep : optional rule ``keep(q) -> (N,) bool`` on the learned joints: only the rows it
        accepts are drawn (one configuration branch, for the wrist scheme).

    Returns
    -------
    IKDataset
    """
    n = require_int("n", n, low=10)
    seed = require_int("seed", seed, low=0)
    memory, need = _memory_bytes(), n * _bytes_per_sample(robot)
    if memory is not None and need > memory // 2:
        raise InputError(f"n = {n} samples need about {need / 2**30:.1f} GiB, more than half "
                         f"this machine's {memory / 2**30:.0f} GiB; ask for fewer")
    if len(split) != 3 or abs(sum(split) - 1) > 1e-9 or min(split) <= 0:
        raise InputError(f"split must be three positive shares adding to 1, got {split}")
    rng = np.random.default_rng(seed)
    lo, hi = robot.learn_ranges[:, 0], robot.learn_ranges[:, 1]
    q = _draw(rng, lo, hi, n, keep)
    # sampling without repetition: redraw any duplicated row (rare with floats, but the
    # contract is that every row is unique)
    for _ in range(_MAX_REDRAWS):
        _, first = np.unique(q, axis=0, return_index=True)
        dup = np.setdiff1d(np.arange(n), first)
        if dup.size == 0:
            break
        q[dup] = _draw(rng, lo, hi, dup.size, keep)
    else:
        raise InputError(f"the learned ranges {robot.learn_ranges.tolist()} hold fewer "
                         f"distinct joint vectors than n = {n} (still {dup.size} duplicates "
                         f"after {_MAX_REDRAWS} redraws); widen the ranges or ask for fewer")
    x = pose_features(robot.fk(robot.full_joints(q)))
    perm = rng.permutation(n)
    n_tr = int(round(split[0] * n))
    n_va = int(round(split[1] * n))
    meta = {"robot": robot.name, "robot_sha256": robot.source_hash, "seed": seed, "n": n,
            "split": list(split), "learn_joints": [i + 1 for i in robot.learn],
            "ranges": robot.learn_ranges.tolist(), "hold": robot.hold.tolist(),
            "features": "position_m(3), rotation_col1(3), rotation_col2(3)",
            "mechacell_version": __version__}
    return IKDataset(q, x, np.sort(perm[:n_tr]), np.sort(perm[n_tr:n_tr + n_va]),
                     np.sort(perm[n_tr + n_va:]), meta)


def load_dataset(path: str | Path) -> IKDataset:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"data set not found: {path}")
    try:
        z = np.load(path, allow_pickle=False)
        meta = json.loads(str(z["meta"]))
        return IKDataset(z["q"], z["x"], z["train"], z["val"], z["test"], meta)
    except (OSError, ValueError, KeyError) as e:
        raise InputError(f"{path} is not a mechacell IK data set ({e})") from None
