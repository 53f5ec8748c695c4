"""A long-range method defined outside granjax, registered, and run from a TOML scene.

Nothing in granjax's own files names it: the method is a plain cut-off Coulomb sum (minimum
image, spherical cut-off r_c), its settings table one key, ``cutoff``.
"""

import math
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np
import pytest

from granjax.forces.term import LongRangeTerm
from granjax.registry import long_range_methods, register_long_range
from granjax.runner import run_scene
from granjax.scenes.files import load_scene


@dataclass(frozen=True)
class CutoffSettings:
    cutoff: float = 0.0  # r_c [m]; 0: a third of the smallest box edge

    def validate(self):
        if not (math.isfinite(self.cutoff) and self.cutoff >= 0.0):
            raise ValueError(f"long_range.cutoff = {self.cutoff!r} is out of range; allowed: [0, inf) m")

    def check(self, scene):
        if self.cutoff > 0.5 * min(scene.box):
            raise ValueError(f"long_range.cutoff = {self.cutoff!r} m exceeds half the box; allowed: <= {0.5 * min(scene.box):g} m")


@dataclass(frozen=True)
class CutoffCoulomb(LongRangeTerm):
    """phi_ij = -k c_i c_j / r for r < r_c (eq 2.1 truncated), nearest periodic images."""

    Settings = CutoffSettings

    box: tuple
    cutoff: float

    def __call__(self, positions, charges, strength, state=None):
        box = jnp.asarray(self.box)
        d = positions[:, None, :] - positions[None, :, :]
        d = d - box * jnp.round(d / box)
        r2 = jnp.sum(d**2, axis=-1)
        inside = (r2 > 0.0) & (r2 < self.cutoff**2)
        inverse = jnp.where(inside, 1.0 / jnp.sqrt(jnp.where(inside, r2, 1.0)), 0.0)
        pair = strength * charges[:, None] * charges[None, :]
        force = -jnp.sum((pair * inverse**3)[..., None] * d, axis=1)
        return force, -0.5 * jnp.sum(pair * inverse), jnp.zeros((), bool), state

    @classmethod
    def for_run(cls, settings, *, box, periodic, positions, charges, radius):
        return cls(tuple(box), settings.cutoff or min(box) / 3.0)


SCENE = """
[particles]
number = 64
volume_fraction = 0.05
temperature = 0.01
seed = 3

[long_range]
method = "cutoff"
thesis_c = 2e8
cutoff = {cutoff}

[integration]
duration = 0.02
equilibration = 0.0
record_every = 100
records_per_block = 5

[output]
snapshot_every = 5
"""


def numpy_energy(positions, box, cutoff, strength, charge):
    """The cut-off sum's energy [J] by plain numpy, over unordered pairs."""
    d = positions[:, None, :] - positions[None, :, :]
    d -= box * np.round(d / box)
    r = np.sqrt(np.sum(d**2, axis=-1))
    inside = (r > 0.0) & (r < cutoff)
    return -0.5 * strength * charge**2 * np.sum(1.0 / r[inside])


def test_a_method_registered_from_outside_runs_a_toml_scene(tmp_path):
    register_long_range("cutoff", CutoffCoulomb, replace=True)
    assert "cutoff" in long_range_methods()
    path = tmp_path / "cutoff.toml"
    path.write_text(SCENE.format(cutoff=0.0))
    scene = load_scene(path)
    assert scene.long_range.settings == CutoffSettings(0.0)
    result = run_scene(scene, str(tmp_path / "cutoff.h5"))
    box, cutoff = np.asarray(scene.box), min(scene.box) / 3.0
    strength, charge = scene.long_range.coupling, scene.particles.mass
    energies = result.records["potential_energy"][0]
    assert abs(energies[0]) > 0.0  # the method acted
    for k, (time, positions, _) in enumerate(result.snapshots):
        record = int(np.argmin(np.abs(result.records.time - time)))
        # the recorded energy is the method's own sum at the snapshot's positions, to rounding
        assert energies[record] == pytest.approx(numpy_energy(positions[0], box, cutoff, strength, charge), rel=1e-12)
    assert len(result.snapshots) >= 2


def test_an_outside_methods_keys_are_validated_by_it(tmp_path):
    register_long_range("cutoff", CutoffCoulomb, replace=True)
    path = tmp_path / "bad.toml"
    path.write_text(SCENE.format(cutoff=-1.0))
    with pytest.raises(ValueError, match=r"long_range.cutoff = -1.0 is out of range"):
        load_scene(path)
    path.write_text(SCENE.format(cutoff=1.0))
    with pytest.raises(ValueError, match=r"long_range.cutoff = 1.0 m exceeds half the box"):
        load_scene(path)
    path.write_text(SCENE.format(cutoff=0.0).replace("cutoff = 0.0", "levels = 2"))
    with pytest.raises(ValueError, match=r"unknown key long_range.levels = 2; allowed keys of method = 'cutoff' "
                                         r"in \[long_range\]: \['cutoff'\]"):
        load_scene(path)


def test_registering_refuses_a_taken_name_and_a_reserved_one():
    with pytest.raises(ValueError, match=r"long_range.method = 'p3m' is registered already"):
        register_long_range("p3m", CutoffCoulomb)
    with pytest.raises(ValueError, match=r"name = 'none' must be an identifier other than 'none'"):
        register_long_range("none", CutoffCoulomb)
