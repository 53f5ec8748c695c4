"""Scenes: the complete, validated description of a run, read from TOML or built in Python.

A scene has sections; every key has a default, a unit and an allowed range (below). Unknown
sections or keys and bad values raise ValueError naming the key, the value and what is allowed.
"""

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources

from granjax._validation import require_choice, require_in_range, require_toml
from granjax.constants import P3M_REACHABLE_TOLERANCE, strength_from_thesis
from granjax.memory import contact_pairs_per_particle, require_memory, run_bytes


@dataclass(frozen=True)
class ParticlesSection:
    number: int = 1000                 # N, particles per ensemble member
    radius: float = 5e-4               # a [m]
    density: float = 2000.0            # material density [kg/m^3]; m = 4/3 pi a^3 density
    volume_fraction: float = 0.076     # nu, in (0, 0.64); sets the cubic box side
    placement: str = "random"          # "random" | "cubic" | "hcp"
    temperature: float = 1e-10 / 1.0471975511965976e-6  # T_g [m^2/s^2]; default m T_g = 1e-10 J
    seed: int = 0                      # member k uses seed + k

    def validate(self):
        require_in_range("particles.number", self.number, 2)
        require_in_range("particles.radius", self.radius, 0.0, low_open=True)
        require_in_range("particles.density", self.density, 0.0, low_open=True)
        require_in_range("particles.volume_fraction", self.volume_fraction, 0.0, 0.64, low_open=True, high_open=True)
        require_choice("particles.placement", self.placement, {"random", "cubic", "hcp"})
        require_in_range("particles.temperature", self.temperature, 0.0, low_open=True)

    @property
    def mass(self):
        return 4.0 / 3.0 * math.pi * self.radius**3 * self.density

    @property
    def box_side(self):
        return (self.number * 4.0 / 3.0 * math.pi * self.radius**3 / self.volume_fraction) ** (1.0 / 3.0)


@dataclass(frozen=True)
class BoundarySection:
    kind: str = "periodic"             # "periodic" | "walls" | "open"

    def validate(self):
        require_choice("boundary.kind", self.kind, {"periodic", "walls", "open"})


@dataclass(frozen=True)
class ContactSection:
    restitution: float = 0.9           # r, in (0, 1]
    contact_time: float = 1e-3         # t_c [s]
    clamp_calibrated: bool = True      # False: textbook eqs 3.8/3.11 mapping (as in the thesis)

    def validate(self):
        require_in_range("contact.restitution", self.restitution, 0.0, 1.0, low_open=True)
        require_in_range("contact.contact_time", self.contact_time, 0.0, low_open=True)


@dataclass(frozen=True)
class LongRangeSection:
    method: str = "none"               # "none" | "direct" | "pme" (periodic) | "hlc" | "p3m"
    strength: float = 0.0              # k of eq 2.1 [m^3 kg^-1 s^-2]; k > 0 attracts (c_i = m_i)
    thesis_c: float = 0.0              # alternative: k = -c G (c_b > 0 repulsive, c_e < 0 attractive)
    images: str = "minimum_image"      # direct, periodic: "minimum_image" | "sphere" | "shifted"
    levels: int = 0                    # HLC: H (3^H cells per axis); 0 chooses <= 10 per cell
    order: str = "m+q"                 # HLC: "m" | "m+q" | "exact"
    near_field: str = "sphere"         # HLC: "sphere" (inner cut-off) | "cells"
    background: bool = True            # HLC, periodic: neutralising background correction
    cover: str = "full"                # HLC, walls/open: "full" | "thesis"
    tolerance: float = 1e-3            # P3M: relative RMS force error to meet (periodic: vs Ewald)
    every: int = 1                     # steps between long-range kicks (impulse multiple time stepping)
    during_equilibration: bool = False # thesis ch 4: long-range forces start with dissipation

    def validate(self):
        require_choice("long_range.method", self.method, {"none", "direct", "pme", "hlc", "p3m"})
        require_in_range("long_range.tolerance", self.tolerance, P3M_REACHABLE_TOLERANCE, 1.0)
        require_in_range("long_range.strength", self.strength)
        require_in_range("long_range.thesis_c", self.thesis_c)
        if self.strength != 0.0 and self.thesis_c != 0.0:
            raise ValueError("long_range: give strength or thesis_c, not both "
                             f"(strength = {self.strength!r}, thesis_c = {self.thesis_c!r})")
        require_choice("long_range.images", self.images, {"minimum_image", "sphere", "shifted"})
        require_in_range("long_range.levels", self.levels, 0, 8)
        require_choice("long_range.order", self.order, {"m", "m+q", "exact"})
        require_choice("long_range.near_field", self.near_field, {"sphere", "cells"})
        require_choice("long_range.cover", self.cover, {"full", "thesis"})
        require_in_range("long_range.every", self.every, 1)

    @property
    def coupling(self):
        """k [m^3 kg^-1 s^-2] with the thesis's k = -c G when thesis_c is given."""
        return strength_from_thesis(self.thesis_c) if self.thesis_c != 0.0 else self.strength


@dataclass(frozen=True)
class IntegrationSection:
    steps_per_contact: float = 50.0    # z = t_c/dt, at least 50 (sec 5.2.2)
    duration: float = 1.0              # production time after equilibration [s]
    equilibration: float = 0.2         # elastic phase before dissipation starts [s] (ch 4, footnote 4)
    record_every: int = 100            # steps between records
    records_per_block: int = 50        # records per jitted block (= checkpoint interval)
    skin: float = 0.5                  # neighbour-list skin in particle diameters

    def validate(self):
        require_in_range("integration.steps_per_contact", self.steps_per_contact, 50.0)
        require_in_range("integration.duration", self.duration, 0.0, low_open=True)
        require_in_range("integration.equilibration", self.equilibration, 0.0)
        require_in_range("integration.record_every", self.record_every, 1)
        require_in_range("integration.records_per_block", self.records_per_block, 1)
        require_in_range("integration.skin", self.skin, 0.0, low_open=True)


@dataclass(frozen=True)
class OutputSection:
    snapshot_every: int = 0            # records between position/velocity snapshots; 0 = none

    def validate(self):
        require_in_range("output.snapshot_every", self.snapshot_every, 0)


@dataclass(frozen=True)
class EnsembleSection:
    members: int = 1                   # independent replicas, vmapped

    def validate(self):
        require_in_range("ensemble.members", self.members, 1)


@dataclass(frozen=True)
class Scene:
    """A whole run. ``Scene.from_dict`` / :func:`load_scene` build it from TOML data."""

    particles: ParticlesSection = field(default_factory=ParticlesSection)
    boundary: BoundarySection = field(default_factory=BoundarySection)
    contact: ContactSection = field(default_factory=ContactSection)
    long_range: LongRangeSection = field(default_factory=LongRangeSection)
    integration: IntegrationSection = field(default_factory=IntegrationSection)
    output: OutputSection = field(default_factory=OutputSection)
    ensemble: EnsembleSection = field(default_factory=EnsembleSection)
    name: str = "scene"

    def __post_init__(self):
        for section in _sections(self):
            getattr(self, section).validate()
        if self.long_range.method == "pme" and self.boundary.kind != "periodic":
            raise ValueError(f"long_range.method = 'pme' needs boundary.kind = 'periodic', got {self.boundary.kind!r}")
        if self.long_range.method == "hlc":
            levels = self.long_range.levels
            if levels:
                width = self.particles.box_side / 3**levels
                if width < 2.0 * self.particles.radius:
                    raise ValueError(
                        f"long_range.levels = {levels} makes linked cells {width:.3g} m wide, smaller than a particle "
                        f"diameter {2 * self.particles.radius:.3g} m; allowed: levels <= "
                        f"{int(math.log(self.particles.box_side / (2 * self.particles.radius), 3))}"
                    )
        if self.integration.record_every % self.long_range.every:
            raise ValueError(f"integration.record_every = {self.integration.record_every} must be a multiple of "
                             f"long_range.every = {self.long_range.every} (records fall on outer steps)")
        for key in ("record_every", "records_per_block"):
            value = getattr(self.integration, key)
            if int(value) != value:
                raise ValueError(f"integration.{key} = {value!r} must be a whole number")
        p = self.particles
        pairs = contact_pairs_per_particle(p.volume_fraction, 1.0 + self.integration.skin)
        require_memory(f"particles.number = {p.number} x ensemble.members = {self.ensemble.members}",
                       run_bytes(p.number, self.ensemble.members, pairs),
                       "lower particles.number, or run the members in several scenes (ensemble.members)")

    @classmethod
    def from_dict(cls, data, name="scene"):
        sections = _sections(cls)
        unknown = set(data) - set(sections)
        if unknown:
            raise ValueError(f"unknown scene section {sorted(unknown)[0]!r}; allowed sections: {sorted(sections)}")
        built = {}
        for section, section_type in sections.items():
            values = data.get(section, {})
            if not isinstance(values, dict):
                raise ValueError(f"scene section {section!r} must be a table, got {values!r}")
            allowed = {f.name: f for f in dataclasses.fields(section_type)}
            for key, value in values.items():
                if key not in allowed:
                    raise ValueError(f"unknown key {section}.{key} = {value!r}; allowed keys in [{section}]: {sorted(allowed)}")
                _check_type(f"{section}.{key}", value, type(allowed[key].default))
            built[section] = section_type(**values)
        return cls(name=name, **built)

    def to_dict(self):
        return {s: dataclasses.asdict(getattr(self, s)) for s in _sections(self)}

    def replace(self, **sections):
        """Copy with some keys changed: ``scene.replace(contact={"restitution": 0.8})``."""
        data = self.to_dict()
        for section, values in sections.items():
            if section not in data:
                raise ValueError(f"unknown scene section {section!r}; allowed sections: {sorted(data)}")
            data[section] = {**data[section], **values}
        return Scene.from_dict(data, name=self.name)

    @property
    def time_step(self):
        return self.contact.contact_time / self.integration.steps_per_contact


def _sections(scene):
    return {f.name: f.type for f in dataclasses.fields(scene) if f.name != "name"}


def _check_type(key, value, expected):
    if expected is bool:
        ok = isinstance(value, bool)
    elif expected is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif expected is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    else:
        ok = isinstance(value, expected)
    if not ok:
        raise ValueError(f"{key} = {value!r} has the wrong type; expected {expected.__name__}")


def load_scene(path):
    """Read and validate a TOML scene file."""
    data = require_toml(path)
    name = str(path).rsplit("/", 1)[-1].removesuffix(".toml")
    return Scene.from_dict(data, name=name)


def demo_scene():
    """The embedded default: thesis homogeneous cooling, N = 1000, nu = 0.076, r = 0.9 (ch 4)."""
    text = resources.files("granjax").joinpath("scenes/demo.toml").read_text()
    return Scene.from_dict(tomllib.loads(text), name="demo")
