"""Catalog of the actuators and amplifiers the thesis uses, as TOML data files.

Files give datasheet values in the units a datasheet prints (µm, N/µm, µF, mA);
:func:`load_actuator` and :func:`load_amplifier` validate them and return SI objects.
Derived values (Km, d33, Tem, blocked force) are computed here, never typed in a file.
A user passes either a catalog id (``pst150``, the file stem, or the part name) or a
path to a TOML file of the same shape.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, Discriminator, Field, Tag, ValidationError, model_validator

from ..errors import InputError
from ..io.files import read_text
from ..schema import StrictModel, validate_data
from .amplifier import Amplifier
from .creep import CreepLags, LogCreep
from .hysteresis import BoucWen, HysteresisModel, as_samples
from .linear import LinearStack
from .prandtl_ishlinskii import Envelope, PIHysteresis

__all__ = ["Actuator", "load_actuator", "load_amplifier", "list_catalog", "load_spec",
           "ACTUATOR_ALIASES"]

ACTUATOR_ALIASES = {"pst150": "pst150-10-40-vs15", "pst1000-25": "pst1000-25-40-vs35",
                    "pst1000-16": "pst1000-16-40-vs25", "svr150": "svr150-3",
                    "le500": "le500-200"}


class _HysteresisSpec(StrictModel):
    """Bouc-Wen, the thesis's model (the default when ``model`` is not given)."""

    model: Literal["bouc-wen"] = "bouc-wen"
    k1: float
    alpha: float
    beta: float
    gamma: float
    n: float = Field(1.0, gt=0)
    delta: float = 0.0
    tau_s: float = Field(0.0, ge=0)


class _PIHysteresisSpec(StrictModel):
    """A Prandtl-Ishlinskii voltage modifier (``mechacell piezo fit-hysteresis --model pi*
    --actuator-section`` prints one fitted to a record): play radii [V], the first 0, and
    dimensionless weights whose sum is the static gain (about 1); the asymmetric form's
    polynomial about ``vc_v``; the rate form's input lag; the generalized form's
    envelopes."""

    model: Literal["pi"]
    thresholds_v: list[float] = Field(min_length=1)
    weights: list[float] = Field(min_length=1)
    c2_per_v: float = 0.0
    c3_per_v2: float = 0.0
    vc_v: float = 0.0
    tau_s: float = Field(0.0, ge=0)
    #: the generalized form's envelopes (``Envelope``'s fields in order)
    envelope: list[float] | None = Field(None, min_length=8, max_length=8)

    @model_validator(mode="after")
    def _shape(self):
        if len(self.thresholds_v) != len(self.weights):
            raise ValueError(f"{len(self.thresholds_v)} thresholds_v for "
                             f"{len(self.weights)} weights")
        return self


def _hysteresis_model(v) -> str:
    """The variant's tag: a file's table (a dict, ``model`` optional: Bouc-Wen by
    default), or a spec already built (both kinds declare ``model``)."""
    if isinstance(v, dict):
        return v.get("model", "bouc-wen")
    return v.model


_AnyHysteresis = Annotated[
    Annotated[_HysteresisSpec, Tag("bouc-wen")] | Annotated[_PIHysteresisSpec, Tag("pi")],
    Discriminator(_hysteresis_model)]


class _CreepSpec(StrictModel):
    gamma: float
    t0_s: float = Field(gt=0)


class _ActuatorSpec(StrictModel):
    name: str
    stroke_um: float = Field(gt=0)
    stiffness_n_per_um: float = Field(gt=0)
    capacitance_uf: float = Field(gt=0)
    voltage_min: float
    voltage_max: float
    datasheet_blocking_force_n: float | None = Field(None, gt=0)
    prestress_n: float | None = Field(None, ge=0)
    hysteresis: _AnyHysteresis | None = None
    creep: _CreepSpec | None = None

    @model_validator(mode="after")
    def _range(self):
        if self.voltage_min >= self.voltage_max:
            raise ValueError(f"voltage_min ({self.voltage_min}) must be below voltage_max "
                             f"({self.voltage_max})")
        return self


class _AmplifierSpec(StrictModel):
    name: str
    gain: float
    offset_v: float = 0.0
    input_min_v: float = -10.0
    input_max_v: float = 10.0
    output_min_v: float
    output_max_v: float
    peak_current_ma: float = Field(gt=0)
    mean_current_ma: float | None = Field(None, gt=0)
    output_resistance_ohm: float = Field(0.0, ge=0)


@dataclass(frozen=True)
class Actuator:
    """A catalog actuator: linear stack, voltage range, and optional nonlinear models."""

    name: str
    linear: LinearStack
    voltage_min: float
    voltage_max: float
    hysteresis: HysteresisModel | None = None   # BoucWen or PIHysteresis
    creep: LogCreep | None = None
    datasheet_blocking_force: float | None = None
    prestress: float | None = None

    @property
    def voltage_span(self) -> float:
        return self.voltage_max - self.voltage_min

    @property
    def transformer_ratio(self) -> float:
        """Tem [N/V] = blocked force over the voltage span."""
        return self.linear.transformer_ratio

    @property
    def blocked_force(self) -> float:
        """Km times the full free stroke [N]."""
        return self.linear.blocked_force(self.voltage_span)

    def creep_lags(self, t_end: float = 100.0) -> CreepLags | None:
        """The creep law as a steppable transfer function, fitted on [t0, t_end]."""
        return None if self.creep is None else self.creep.to_lags(t_end).normalised()

    def free_displacement(self, v, dt: float, *, hysteresis: bool = True):
        """Unloaded elongation [m] for voltage samples ``v`` (from rest at ``v[0]``)."""
        if hysteresis and self.hysteresis is not None:
            v_eff, _ = self.hysteresis.run(v, dt)
        else:
            v_eff = as_samples("voltage", v)
        return self.linear.d33 * v_eff


def _format_validation(kind: str, source: str, err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        loc = ".".join(str(x) for x in e["loc"]) or "(file)"
        val = e.get("input")
        shown = "" if isinstance(val, dict) else f" (got {val!r})"
        parts.append(f"{loc}: {e['msg']}{shown}")
    return f"{kind} file {source}: " + "; ".join(parts)


def _squash(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", name.lower())


def _resolve(kind: str, ref: str | Path) -> tuple[dict, str]:
    path = Path(ref)
    # a folder of the same name as a catalog entry (an output folder "awh") is not a file
    if path.suffix == ".toml" or path.is_file():
        if not path.is_file():
            raise InputError(f"{kind} file not found: {path}")
        text, source = read_text(path, f"{kind} file"), str(path)
    else:
        folder = resources.files("mechacell") / "data" / f"{kind}s"
        names = sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))
        # "PST 150/10/40 VS15", "pst150-10-40-vs15" and the alias "pst150" all match
        by_key = {_squash(n): n for n in names} | {
            _squash(a): n for a, n in ACTUATOR_ALIASES.items() if n in names}
        key = by_key.get(_squash(str(ref)))
        if key is None:
            raise InputError(f"unknown {kind} {ref!r}; catalog has: {', '.join(names)}")
        entry = folder / f"{key}.toml"
        text, source = entry.read_text(), f"catalog:{key}"
    try:
        return tomllib.loads(text), source
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{kind} file {source} is not valid TOML: {e}") from None


def load_spec(kind: str, ref: str | Path, schema: type[BaseModel]):
    """Validate the TOML file ``ref`` (a path or an id of ``data/<kind>s/``) with ``schema``;
    returns ``(spec, source)``."""
    raw, source = _resolve(kind, ref)
    try:
        return validate_data(schema, raw), source
    except ValidationError as e:
        raise InputError(_format_validation(kind, source, e)) from None


def load_actuator(ref: str | Path) -> Actuator:
    """Load and validate an actuator by catalog id or TOML path; values in SI."""
    spec, _ = load_spec("actuator", ref, _ActuatorSpec)
    span = spec.voltage_max - spec.voltage_min
    linear = LinearStack.from_datasheet(spec.stroke_um * 1e-6, span,
                                        spec.stiffness_n_per_um * 1e6, spec.capacitance_uf * 1e-6)
    hyst = None
    h = spec.hysteresis
    if isinstance(h, _PIHysteresisSpec):
        try:
            env = None if h.envelope is None else Envelope(*h.envelope)
            hyst = PIHysteresis(h.thresholds_v, h.weights, h.c2_per_v, h.c3_per_v2, h.vc_v,
                                h.tau_s, env)
        except InputError as e:
            raise InputError(f"actuator file {ref}: hysteresis: {e}") from None
    elif h is not None:
        hyst = BoucWen(h.k1, h.alpha, h.beta, h.gamma, h.n, h.delta, h.tau_s)
    creep = None if spec.creep is None else LogCreep(spec.creep.gamma, spec.creep.t0_s)
    return Actuator(spec.name, linear, spec.voltage_min, spec.voltage_max, hyst, creep,
                    spec.datasheet_blocking_force_n, spec.prestress_n)


def load_amplifier(ref: str | Path) -> Amplifier:
    """Load and validate an amplifier by catalog id or TOML path; values in SI."""
    spec, source = load_spec("amplifier", ref, _AmplifierSpec)
    try:
        return Amplifier(spec.gain, spec.offset_v, spec.output_min_v, spec.output_max_v,
                         spec.peak_current_ma * 1e-3, spec.output_resistance_ohm, spec.name,
                         None if spec.mean_current_ma is None else spec.mean_current_ma * 1e-3)
    except InputError as e:
        raise InputError(f"amplifier file {source}: {e}") from None


def list_catalog() -> dict[str, list[str]]:
    """Catalog ids by kind."""
    base = resources.files("mechacell") / "data"
    return {kind: sorted(p.name[:-5] for p in (base / f"{kind}s").iterdir()
                         if p.name.endswith(".toml")) for kind in ("actuator", "amplifier")}
