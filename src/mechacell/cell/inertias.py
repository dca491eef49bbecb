"""The links' masses and inertias from a file, in place of a URDF's.

Vendors' URDFs often carry no real inertias: the ROS-Industrial KUKA descriptions give
every link 2 kg and 0.01 kg m², enough for a simulator to load, useless for an arm's
modes. A link-inertia file (TOML) gives them from CAD or a datasheet::

    # where the numbers come from
    [[link]]
    name = "link_2"              # as in the URDF
    mass_kg = 55.0
    com_m = [0.34, 0.0, 0.0]     # the centre of mass in the link's frame
    inertia_kgm2 = [0.3, 2.2, 2.2, 0.0, 0.0, 0.0]   # ixx, iyy, izz, ixy, ixz, iyz at the
                                                    # centre of mass, link axes

and :func:`with_inertias` writes them into the URDF's XML (each named link's
``<inertial>`` replaced) for pinocchio to read.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import Field

from ..errors import InputError
from ..schema import StrictModel, load_toml_file

__all__ = ["LinkInertia", "load_link_inertias", "with_inertias", "placeholder_inertias"]


class LinkInertia(StrictModel):
    name: str = Field(min_length=1)
    mass_kg: float = Field(gt=0)
    com_m: list[float] = Field(min_length=3, max_length=3)
    inertia_kgm2: list[float] = Field(min_length=6, max_length=6)


class _InertiaFile(StrictModel):
    link: list[LinkInertia] = Field(min_length=1)


def load_link_inertias(path: str | Path) -> list[LinkInertia]:
    """A link-inertia file's links, each inertia checked physical (positive definite, the
    triangle inequalities of its principal moments)."""
    data = load_toml_file(Path(path), "link-inertia file", _InertiaFile)
    names = [lk.name for lk in data.link]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"{path}: link {twice[0]!r} is given twice")
    for lk in data.link:
        ixx, iyy, izz, ixy, ixz, iyz = lk.inertia_kgm2
        i = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        p = np.linalg.eigvalsh(i)
        if p[0] <= 0 or p[0] + p[1] < p[2] * (1 - 1e-9):
            raise InputError(f"{path}: link {lk.name!r}: the inertia is not a body's "
                             f"(principal moments {np.round(p, 6).tolist()} kg m²: each "
                             "must be > 0 and no more than the sum of the other two)")
    return list(data.link)


def with_inertias(xml: bytes, links: list[LinkInertia], source: str = "") -> str:
    """The URDF's XML with each named link's ``<inertial>`` replaced by the file's."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    by_name = {lk.get("name"): lk for lk in root.findall("link")}
    unknown = [lk.name for lk in links if lk.name not in by_name]
    if unknown:
        raise InputError(f"{source}: no link {unknown[0]!r} in the URDF (its links: "
                         f"{', '.join(sorted(n for n in by_name if n))})")
    for lk in links:
        el = by_name[lk.name]
        for old in el.findall("inertial"):
            el.remove(old)
        new = ET.SubElement(el, "inertial")
        ET.SubElement(new, "origin", xyz=" ".join(repr(float(v)) for v in lk.com_m),
                      rpy="0 0 0")
        ET.SubElement(new, "mass", value=repr(float(lk.mass_kg)))
        ixx, iyy, izz, ixy, ixz, iyz = (repr(float(v)) for v in lk.inertia_kgm2)
        ET.SubElement(new, "inertia", ixx=ixx, iyy=iyy, izz=izz, ixy=ixy, ixz=ixz, iyz=iyz)
    return ET.tostring(root, encoding="unicode")


def placeholder_inertias(model) -> str | None:
    """What gives a model's inertias away as placeholders, or ``None``: three or more
    moving bodies of the very same mass and inertia (a CAD-derived arm never has that)."""
    bodies = [model.inertias[j] for j in range(1, model.njoints)]
    if len(bodies) < 3:
        return None
    first = bodies[0]
    if first.mass == 0:
        return None          # no <inertial> at all: the mass matrix says so, in its words
    same = all(b.mass == first.mass and np.array_equal(b.inertia, first.inertia)
               and np.array_equal(b.lever, first.lever) for b in bodies[1:])
    if not same:
        return None
    return (f"every link on the chain has the same {first.mass:g} kg and inertia "
            f"{np.round(np.diag(first.inertia), 6).tolist()} kg m²")
