"""The long-range methods a scene may name: each one's term class and its own settings table.

A scene's ``[long_range]`` table has five keys every method shares (``method``, ``strength``,
``thesis_c``, ``every``, ``during_equilibration``, see :class:`granjax.scenes.scene.LongRangeSection`);
its other keys belong to the method named and are validated by that method's settings class:
a frozen dataclass whose fields are the keys (with their defaults) and whose ``validate()``
and ``check(scene)`` (both optional) raise ValueError naming the key, the value and what is
allowed. ``check(scene)`` raises :class:`MethodRefused` (a ValueError) when valid settings do not
fit the scene at hand, so that a sweep over scenes can skip that method and name it.

Registering a method from outside granjax::

    from granjax.registry import register_long_range
    register_long_range("cutoff", CutoffTerm)        # CutoffTerm.Settings holds its keys

after which a scene may say ``method = "cutoff"`` with the keys of ``CutoffTerm.Settings``
(:class:`granjax.forces.term.LongRangeTerm` says what a term implements). An installed
package can do the same without an import in the user's script: an entry point in the group
``granjax.long_range`` whose name is the method and whose object is the term class.

This module imports no JAX: the command line validates a scene (the built-in methods'
settings included) before it loads anything heavy.
"""

import dataclasses
import importlib
import math
from dataclasses import dataclass
from importlib import metadata

from granjax._validation import require_choice, require_in_range, require_table
from granjax.constants import P3M_REACHABLE_TOLERANCE, PRECISIONS

ENTRY_POINTS = "granjax.long_range"


class MethodRefused(ValueError):
    """Settings valid on their own that this scene cannot use: HLC cells narrower than a
    particle in the box, PME without a periodic box. The message names the key, the value and
    what this scene allows."""


@dataclass(frozen=True)
class NoSettings:
    """A method without keys of its own."""

    def validate(self):
        pass

    def check(self, scene):
        """Checks that need the whole scene (its box, particles, boundary); none here."""


@dataclass(frozen=True)
class DirectSettings(NoSettings):
    images: str = "minimum_image"      # periodic boxes: "minimum_image" | "sphere" | "shifted"
    precision: str = "float64"         # "float64" | "float32" for the pair sum

    def validate(self):
        require_choice("long_range.images", self.images, {"minimum_image", "sphere", "shifted"})
        require_choice("long_range.precision", self.precision, set(PRECISIONS))


@dataclass(frozen=True)
class HLCSettings(NoSettings):
    levels: int = 0                    # H (3^H cells per axis); 0 chooses <= 10 particles per cell
    order: str = "m+q"                 # "m" | "m+q" | "exact"
    near_field: str = "sphere"         # "sphere" (inner cut-off) | "cells"
    background: bool = True            # periodic: neutralising background correction
    cover: str = "full"                # walls/open: "full" | "thesis"
    flat: bool = False                 # 3^H x 3^H x 1 cells, for thin boxes (rings)
    precision: str = "float64"         # "float64" | "float32"

    def validate(self):
        require_in_range("long_range.levels", self.levels, 0, 8)
        require_choice("long_range.order", self.order, {"m", "m+q", "exact"})
        require_choice("long_range.near_field", self.near_field, {"sphere", "cells"})
        require_choice("long_range.cover", self.cover, {"full", "thesis"})
        require_choice("long_range.precision", self.precision, set(PRECISIONS))

    def check(self, scene):
        if not self.levels:
            return
        width = min(scene.box[:2] if self.flat else scene.box) / 3**self.levels
        diameter = 2.0 * scene.particles.radius
        if width < diameter:
            raise MethodRefused(f"long_range.levels = {self.levels} makes linked cells {width:.3g} m wide, smaller than a "
                             f"particle diameter {diameter:.3g} m; allowed: levels <= "
                             f"{int(math.log(width * 3**self.levels / diameter, 3))}")


@dataclass(frozen=True)
class P3MSettings(NoSettings):
    tolerance: float = 1e-3            # relative RMS force error to meet (periodic: against Ewald)
    precision: str = "float64"         # "float64" | "float32" (the tolerance is checked as such)
    skin: float = 0.1                  # short-range pair-list skin in cut-offs r_c; 0: the cells each step

    def validate(self):
        require_in_range("long_range.tolerance", self.tolerance, P3M_REACHABLE_TOLERANCE, 1.0)
        require_choice("long_range.precision", self.precision, set(PRECISIONS))
        require_in_range("long_range.skin", self.skin, 0.0, 1.0)


@dataclass(frozen=True)
class AutoSettings(NoSettings):
    """``method = "auto"``: granjax picks the method for the box (:mod:`granjax.scenes.choice`)."""

    tolerance: float = 1e-3            # relative RMS force error the chosen method must meet
    precision: str = "float64"         # "float64" | "float32"

    def validate(self):
        require_in_range("long_range.tolerance", self.tolerance, P3M_REACHABLE_TOLERANCE, 1.0)
        require_choice("long_range.precision", self.precision, set(PRECISIONS))


@dataclass(frozen=True)
class PMESettings(NoSettings):
    skin: float = 0.1                  # real-space pair-list skin in cut-offs r_c; 0: the cells each step

    def validate(self):
        require_in_range("long_range.skin", self.skin, 0.0, 1.0)

    def check(self, scene):
        if scene.boundary.kind != "periodic":
            raise MethodRefused(f"long_range.method = 'pme' needs boundary.kind = 'periodic', got {scene.boundary.kind!r}")


@dataclass(frozen=True)
class LongRangeMethod:
    """A registered method: its term (a class, or ``"module:Class"`` imported on first use) and
    its settings class."""

    term: object
    settings: type = NoSettings

    def term_class(self):
        """The :class:`~granjax.forces.term.LongRangeTerm` subclass (imported if named)."""
        if self.term is None:
            raise ValueError("long_range.method = 'auto' has no term of its own: a run first resolves it "
                             "(granjax.scenes.choice.resolved)")
        if isinstance(self.term, str):
            module, name = self.term.split(":")
            return getattr(importlib.import_module(module), name)
        return self.term

    def settings_from(self, values, name):
        """The validated settings of the method registered as ``name`` from a scene's method keys
        ``values`` (a dict)."""
        settings = require_table("long_range", self.settings, values, what=f"keys of method = {name!r}")
        getattr(settings, "validate", lambda: None)()
        return settings


_METHODS = {
    "auto": LongRangeMethod(None, AutoSettings),  # resolved to one of the others before a run
    "direct": LongRangeMethod("granjax.forces.direct:DirectTerm", DirectSettings),
    "pme": LongRangeMethod("granjax.forces.pme:PMETerm", PMESettings),
    "hlc": LongRangeMethod("granjax.forces.hlc:HLCTerm", HLCSettings),
    "p3m": LongRangeMethod("granjax.forces.p3m:P3MTerm", P3MSettings),
}
_ENTRY_POINTS_READ = []


def register_long_range(name, term, settings=None, *, replace=False):
    """Make ``name`` a long-range method a scene may name.

    ``term``: a :class:`~granjax.forces.term.LongRangeTerm` subclass, or ``"module:Class"``
    (imported when a run first builds it). ``settings``: its settings class (see the module
    doc); default ``term.Settings``, else :class:`NoSettings`. A name already registered is
    refused unless ``replace``; ``"none"`` is reserved (no long-range forces).
    """
    if not isinstance(name, str) or not name.isidentifier() or name == "none":
        raise ValueError(f"register_long_range: name = {name!r} must be an identifier other than 'none'")
    if name in _METHODS and not replace:
        raise ValueError(f"register_long_range: long_range.method = {name!r} is registered already "
                         f"({_METHODS[name].term!r}); pass replace=True to replace it")
    if settings is None:
        settings = NoSettings if isinstance(term, str) else getattr(term, "Settings", NoSettings)
    if not (dataclasses.is_dataclass(settings) and isinstance(settings, type)):
        raise ValueError(f"register_long_range: settings = {settings!r} must be a dataclass type")
    _METHODS[name] = LongRangeMethod(term, settings)


def _read_entry_points():
    """Methods installed packages declare (entry point group ``granjax.long_range``), once."""
    if _ENTRY_POINTS_READ:
        return
    _ENTRY_POINTS_READ.append(True)
    for entry in metadata.entry_points(group=ENTRY_POINTS):
        if entry.name not in _METHODS:
            register_long_range(entry.name, entry.load())


def long_range_methods():
    """The names a scene's ``long_range.method`` may take (``"none"`` included)."""
    _read_entry_points()
    return ["none", *sorted(_METHODS)]


def long_range_method(name):
    """The :class:`LongRangeMethod` registered as ``name``."""
    _read_entry_points()
    if name not in _METHODS:
        raise ValueError(f"long_range.method = {name!r} is not a registered method; allowed: {long_range_methods()}")
    return _METHODS[name]


__all__ = ["AutoSettings", "DirectSettings", "HLCSettings", "LongRangeMethod", "NoSettings", "P3MSettings", "PMESettings",
           "long_range_method", "long_range_methods", "register_long_range"]
