"""Scenes: the complete, validated description of a run, read from TOML or built in Python.

A scene has sections; every key has a default, a unit and an allowed range (below). Unknown
sections or keys and bad values raise ValueError naming the key, the value and what is allowed.
"""

import dataclasses
import math
from dataclasses import dataclass, field

from granjax._validation import (
    require_choice,
    require_in_range,
    require_table,
    require_type,
)
from granjax.constants import strength_from_thesis
from granjax.registry import NoSettings, long_range_method, long_range_methods
from granjax.runtime.memory import contact_pairs_per_particle, require_memory, run_bytes

# contact candidates per particle in a settled ring (tau ~ 0.3, skin one diameter) are ~2-4;
# the memory estimate allows for a ring that clumps
RING_PAIRS_PER_PARTICLE = 10


@dataclass(frozen=True)
class ParticlesSection:
    number: int = 1000                 # N, particles per ensemble member
    radius: float = 5e-4               # a [m]
    density: float = 2000.0            # material density [kg/m^3]; m = 4/3 pi a^3 density
    particle_mass: float = 0.0         # m [kg], given directly (rings); 0: from radius and density
    volume_fraction: float = 0.076     # nu, in (0, 0.64); sets the cubic box side (unless boundary.box)
    placement: str = "random"          # "random" | "cubic" | "hcp" | "kepler_ring" (needs [central], see [ring])
    temperature: float = 1e-10 / 1.0471975511965976e-6  # T_g [m^2/s^2]; default m T_g = 1e-10 J
    seed: int = 0                      # member k uses seed + k

    def validate(self):
        require_in_range("particles.number", self.number, 2)
        require_in_range("particles.radius", self.radius, 0.0, low_open=True)
        require_in_range("particles.density", self.density, 0.0, low_open=True)
        require_in_range("particles.particle_mass", self.particle_mass, 0.0)
        require_in_range("particles.volume_fraction", self.volume_fraction, 0.0, 0.64, low_open=True, high_open=True)
        require_choice("particles.placement", self.placement, {"random", "cubic", "hcp", "kepler_ring"})
        require_in_range("particles.temperature", self.temperature, 0.0, low_open=True)

    @property
    def mass(self):
        """m [kg]: ``particle_mass``, or 4/3 pi a^3 density."""
        return self.particle_mass or 4.0 / 3.0 * math.pi * self.radius**3 * self.density

    @property
    def box_side(self):
        """Side [m] of the cube that holds N particles at the volume fraction nu."""
        return (self.number * 4.0 / 3.0 * math.pi * self.radius**3 / self.volume_fraction) ** (1.0 / 3.0)


@dataclass(frozen=True)
class BoundarySection:
    kind: str = "periodic"             # "periodic" | "walls" | "open"
    box: tuple = ()                    # edges [L_x, L_y, L_z] in [m]; empty: the cube of particles.volume_fraction

    def validate(self):
        require_choice("boundary.kind", self.kind, {"periodic", "walls", "open"})
        object.__setattr__(self, "box", tuple(float(x) for x in self.box))
        if self.box:
            if len(self.box) != 3:
                raise ValueError(f"boundary.box = {list(self.box)} must have 3 edges [L_x, L_y, L_z] (or be empty)")
            require_in_range("boundary.box", self.box, 0.0, low_open=True)


@dataclass(frozen=True)
class CentralSection:
    parameter: float = 0.0             # G M_c [m^3/s^2] of a fixed body at the box centre; 0: no body (ch 5)
    radius: float = 0.0                # a_c [m], the body's radius (particles collide with it)

    def validate(self):
        require_in_range("central.parameter", self.parameter, 0.0)
        require_in_range("central.radius", self.radius, 0.0)


@dataclass(frozen=True)
class RingSection:
    radius: float = 0.09               # R_0 [m], where the Gaussian optical depth peaks (placement = "kepler_ring")
    optical_depth: float = 0.3         # tau_0, the peak; with N it fixes the width (eq 5.5)
    thickness: float = 3.93e-4         # standard deviation of the heights [m]
    dispersion: float = 0.0            # random velocity per component [m/s]; 0: Omega(R_0) * thickness (settled)

    def validate(self):
        require_in_range("ring.radius", self.radius, 0.0, low_open=True)
        require_in_range("ring.optical_depth", self.optical_depth, 0.0, low_open=True)
        require_in_range("ring.thickness", self.thickness, 0.0)
        require_in_range("ring.dispersion", self.dispersion, 0.0)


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
    """The ``[long_range]`` table: five keys every method shares, and the named method's own
    keys in ``settings`` (its settings class from :mod:`granjax.registry`; in TOML they sit in
    the same table, e.g. ``method = "hlc"`` with ``levels = 3``)."""

    method: str = "none"               # "none" | "auto" | "direct" | "pme" (periodic) | "hlc" | "p3m" | a registered one
    strength: float = 0.0              # k of eq 2.1 [m^3 kg^-1 s^-2]; k > 0 attracts (c_i = m_i)
    thesis_c: float = 0.0              # alternative: k = -c G (c_b > 0 repulsive, c_e < 0 attractive)
    every: int = 1                     # steps between long-range kicks (impulse multiple time stepping); 0: chosen
    during_equilibration: bool = False # thesis ch 4: long-range forces start with dissipation
    chosen: str = ""                   # filled in by granjax: what it chose for method = "auto" or every = 0
    settings: object = None            # the method's own keys (built by from_values)

    @classmethod
    def from_values(cls, values):
        """The section from a flat table: the shared keys, the rest the method's own."""
        common = {k: v for k, v in values.items() if k in _SHARED_LONG_RANGE_KEYS}
        method = common.get("method", cls.method)
        require_type("long_range.method", method, str)
        own = {k: v for k, v in values.items() if k not in _SHARED_LONG_RANGE_KEYS}
        if method == "none":
            require_table("long_range", NoSettings, own, what="keys of method = 'none'")
            return cls(**common, settings=NoSettings())
        return cls(**common, settings=long_range_method(method).settings_from(own, method))

    def to_values(self):
        """The flat table (shared keys and the method's own) that :meth:`from_values` reads."""
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "settings"}
        return {**values, **dataclasses.asdict(self.settings or NoSettings())}

    def validate(self):
        require_choice("long_range.method", self.method, set(long_range_methods()))
        if self.settings is None:  # LongRangeSection(method=...) built directly: the method's defaults
            object.__setattr__(self, "settings", long_range_method(self.method).settings()
                               if self.method != "none" else NoSettings())
        require_in_range("long_range.strength", self.strength)
        require_in_range("long_range.thesis_c", self.thesis_c)
        if self.strength != 0.0 and self.thesis_c != 0.0:
            raise ValueError("long_range: give strength or thesis_c, not both "
                             f"(strength = {self.strength!r}, thesis_c = {self.thesis_c!r})")
        require_in_range("long_range.every", self.every, 0)
        require_type("long_range.chosen", self.chosen, str)

    @property
    def coupling(self):
        """k [m^3 kg^-1 s^-2] with the thesis's k = -c G when thesis_c is given."""
        return strength_from_thesis(self.thesis_c) if self.thesis_c != 0.0 else self.strength


@dataclass(frozen=True)
class IntegrationSection:
    steps_per_contact: float = 50.0    # z = t_c/dt, at least 50 (sec 5.2.2)
    time_step: float = 0.0             # dt [s]; 0: contact_time / steps_per_contact (checked by the advisor)
    duration: float = 1.0              # production time after equilibration [s]
    equilibration: float = 0.2         # elastic phase before dissipation starts [s] (ch 4, footnote 4)
    record_every: int = 100            # steps between records
    records_per_block: int = 50        # records per jitted block (= checkpoint interval)
    skin: float = 0.5                  # neighbour-list skin in particle diameters
    contact_search: str = "cells"      # "cells" (jax-md cell list) | "all_pairs" (cheaper below a few hundred)
    watchdog: float = 0.0              # stop when the total energy rises by this x the initial E_kin (Fig 5.4); 0: off

    def validate(self):
        require_in_range("integration.steps_per_contact", self.steps_per_contact, 50.0)
        require_in_range("integration.duration", self.duration, 0.0, low_open=True)
        require_in_range("integration.equilibration", self.equilibration, 0.0)
        require_in_range("integration.record_every", self.record_every, 1)
        require_in_range("integration.records_per_block", self.records_per_block, 1)
        require_in_range("integration.skin", self.skin, 0.0, low_open=True)
        require_in_range("integration.time_step", self.time_step, 0.0)
        require_choice("integration.contact_search", self.contact_search, {"cells", "all_pairs"})
        require_in_range("integration.watchdog", self.watchdog, 0.0)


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
    central: CentralSection = field(default_factory=CentralSection)
    ring: RingSection = field(default_factory=RingSection)
    integration: IntegrationSection = field(default_factory=IntegrationSection)
    output: OutputSection = field(default_factory=OutputSection)
    ensemble: EnsembleSection = field(default_factory=EnsembleSection)
    name: str = "scene"

    def __post_init__(self):
        for section in _sections(self):
            getattr(self, section).validate()
        p, lr = self.particles, self.long_range
        getattr(lr.settings, "check", lambda scene: None)(self)
        if lr.every and self.integration.record_every % lr.every:
            raise ValueError(f"integration.record_every = {self.integration.record_every} must be a multiple of "
                             f"long_range.every = {lr.every} (records fall on outer steps)")
        for key in ("record_every", "records_per_block"):
            value = getattr(self.integration, key)
            if int(value) != value:
                raise ValueError(f"integration.{key} = {value!r} must be a whole number")
        self._check_ring()
        pairs = (RING_PAIRS_PER_PARTICLE if p.placement == "kepler_ring" else
                 contact_pairs_per_particle(self.volume_fraction, 1.0 + self.integration.skin))
        require_memory(f"particles.number = {p.number} x ensemble.members = {self.ensemble.members}",
                       run_bytes(p.number, self.ensemble.members, pairs),
                       "lower particles.number, or run the members in several scenes (ensemble.members)")

    def _check_ring(self):
        """A Keplerian ring needs its body, and must fit in its box (to 6 widths, 3 thicknesses)."""
        ring, default = self.ring, RingSection()
        if self.particles.placement != "kepler_ring":
            changed = [k for k in dataclasses.asdict(ring) if getattr(ring, k) != getattr(default, k)]
            if changed:
                raise ValueError(f"ring.{changed[0]} is set but particles.placement = {self.particles.placement!r}; "
                                 "allowed: [ring] keys only with placement = 'kepler_ring'")
            return
        if self.central.parameter <= 0.0:
            raise ValueError(f"particles.placement = 'kepler_ring' needs a central body: central.parameter = "
                             f"{self.central.parameter!r}; allowed: central.parameter > 0 (G M_c [m^3/s^2])")
        require_in_range("central.radius", self.central.radius, 0.0, 0.5 * ring.radius)
        outer = ring.radius + 6.0 * self.ring_width
        if min(self.box[:2]) < 2.0 * outer:
            raise ValueError(f"boundary.box = {list(self.box)} is too narrow for the ring: R_0 + 6 widths = {outer:.4g} m "
                             f"from the centre; allowed: L_x, L_y >= {2.0 * outer:.4g} m")
        require_in_range("boundary.box[2] (the ring's height)", self.box[2],
                         2.0 * (3.0 * ring.thickness + self.particles.radius))

    @property
    def box(self):
        """Box edges (L_x, L_y, L_z) [m]: ``boundary.box``, or the cube of the volume fraction."""
        return self.boundary.box or (self.particles.box_side,) * 3

    @property
    def volume_fraction(self):
        """nu = N (4/3) pi a^3 / V of the box (``particles.volume_fraction`` unless boundary.box)."""
        if not self.boundary.box:
            return self.particles.volume_fraction
        p = self.particles
        return p.number * 4.0 / 3.0 * math.pi * p.radius**3 / math.prod(self.box)

    @property
    def number_density(self):
        """n = N / V [m^-3]."""
        return self.particles.number / math.prod(self.box)

    @property
    def ring_width(self):
        """Standard deviation w of the Gaussian tau(R) [m] from N and tau_0 (N pi a^2 = tau_0 2 pi R_0 sqrt(2 pi) w)."""
        p, ring = self.particles, self.ring
        return p.number * p.radius**2 / (2.0 * ring.optical_depth * ring.radius * math.sqrt(2.0 * math.pi))

    @property
    def kepler_period(self):
        """T_Kep at the ring's R_0 [s] (needs a central body)."""
        return 2.0 * math.pi * math.sqrt(self.ring.radius**3 / self.central.parameter)

    @property
    def central_body(self):
        """The :class:`~granjax.forces.central.CentralBody` at the box centre, or None."""
        if self.central.parameter <= 0.0:
            return None
        from granjax.forces.central import CentralBody

        return CentralBody(self.central.parameter, self.central.radius, tuple(0.5 * x for x in self.box))

    def advise(self):
        """The time step [s], checked against contacts (z >= 50), self-gravity at contact and the
        central body (eq 5.9, :func:`granjax.advise_time_step`), and, around a central body, the
        long-range outer step K dt against a quarter contact and eq 5.9 at contact."""
        from granjax.contact.spring_dashpot import SpringDashpot
        from granjax.dynamics.timestep import advise_time_step

        p, c, lr = self.particles, self.contact, self.long_range
        encounters = {}
        if lr.method != "none" and lr.coupling:
            encounters = dict(particle_mass=p.mass, radius=p.radius, strength=lr.coupling)
        central = self.central_body
        if central is not None:
            law = SpringDashpot.from_restitution(c.restitution, c.contact_time, clamp_calibrated=c.clamp_calibrated)
            start = self.ring.radius if p.placement == "kepler_ring" else 0.5 * min(self.box)
            encounters.update(radius=p.radius, central=central, natural_frequency=float(law.natural_frequency),
                              start_distance=start)
        time_step = advise_time_step(c.contact_time, self.time_step, **encounters)
        if lr.every > 1 and "strength" in encounters and central is not None:
            limit = self.outer_step_limit()
            if lr.every * time_step > limit * (1.0 + 1e-9):
                raise ValueError(
                    f"long_range.every = {lr.every} makes the long-range step {lr.every * time_step:g} s, longer "
                    f"than {limit:g} s (a quarter contact time and eq 5.9 at contact); allowed: long_range.every "
                    f"<= {max(1, int(limit / time_step))}")
        return time_step

    def outer_step_limit(self):
        """The longest long-range outer step K dt [s] around a central body: a quarter contact
        time and eq 5.9 at contact. In a ring, where gravity holds grains in contact, the
        contact's spring must not resonate with the kicks (half period = t_c); a gas without a
        body has no such state."""
        from granjax.dynamics.timestep import time_step_limits

        p, c = self.particles, self.contact
        limits = time_step_limits(c.contact_time, particle_mass=p.mass, radius=p.radius,
                                  strength=self.long_range.coupling)
        return min(0.25 * c.contact_time, limits["self_gravity"])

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
            built[section] = (section_type.from_values(values) if hasattr(section_type, "from_values")
                              else require_table(section, section_type, values))
        return cls(name=name, **built)

    def to_dict(self):
        """The scene as TOML-like sections of plain values (what the H5MD file stores)."""
        data = {s: dataclasses.asdict(getattr(self, s)) for s in _sections(self) if s != "long_range"}
        data["long_range"] = self.long_range.to_values()
        data["boundary"]["box"] = list(data["boundary"]["box"])
        return data

    def replace(self, **sections):
        """Copy with some keys changed: ``scene.replace(contact={"restitution": 0.8})``."""
        data = self.to_dict()
        for section, values in sections.items():
            if section not in data:
                raise ValueError(f"unknown scene section {section!r}; allowed sections: {sorted(data)}")
            if section == "long_range" and values.get("method", self.long_range.method) != self.long_range.method:
                # another method: the old one's keys go, the shared ones stay
                data[section] = {k: v for k, v in data[section].items() if k in _SHARED_LONG_RANGE_KEYS}
            data[section] = {**data[section], **values}
        return Scene.from_dict(data, name=self.name)

    @property
    def time_step(self):
        """dt [s]: ``integration.time_step``, or t_c / steps_per_contact."""
        return self.integration.time_step or self.contact.contact_time / self.integration.steps_per_contact


_SHARED_LONG_RANGE_KEYS = {f.name for f in dataclasses.fields(LongRangeSection)} - {"settings"}


def _sections(scene):
    return {f.name: f.type for f in dataclasses.fields(scene) if f.name != "name"}
