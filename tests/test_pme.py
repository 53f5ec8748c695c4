"""Ewald/PME against an independent numpy Ewald sum; how far the cheaper periodic sums are."""

import importlib

import jax
import jax.numpy as jnp
import numpy as np

from granjax import forces
from tests.reference import numpy_ewald, rel_rms


def test_pme_matches_numpy_ewald():
    rng = np.random.default_rng(0)
    box = 0.0127  # N = 300 spheres of a = 0.5 mm at nu = 0.076
    positions = rng.uniform(0, box, (300, 3))
    for charges in (np.ones(300), rng.choice([-1.0, 1.0], 300)):
        reference, reference_energy = numpy_ewald(positions, charges, -1.0, box, alpha=7.0 / box)
        force, energy = forces.pme_sum(positions, charges, -1.0, box=box)
        # the Python guide quotes 5.2e-5 by default and 6.4e-6 at refinement 2 (same-sign charges;
        # mixed: 5.4e-5 and 6.5e-6): each figure held as a bound 20 % above it. The energy: 1.0e-4
        # and 4.0e-5 at 3 cells, 60 mesh points
        assert rel_rms(force, reference) < 1.2 * 5.2e-5
        assert abs(float(energy) / reference_energy - 1) < 5e-4
        fine, fine_energy = forces.pme_sum(positions, charges, -1.0, box=box, refinement=2)
        assert rel_rms(fine, reference) < 1.2 * 6.4e-6
        assert rel_rms(fine, reference) < rel_rms(force, reference) / 4  # the mesh error converges (8x measured)


def test_pme_with_more_cells_than_the_minimum_image_needs():
    """8 cells per axis: 1/19 of the pairs in real space and a 160-point mesh (not a power of two,
    where jax's in-graph frequencies under fast math once gave the k = 0 term a 5e26 weight).
    The mesh carries more of the force there, and its error grows (measured 2.9e-4; 3.4e-5 at
    refinement 2), still well below the minimum image's 4-8 %."""
    rng = np.random.default_rng(0)
    box = 0.0127
    positions = rng.uniform(0, box, (300, 3))
    charges = np.ones(300)
    reference, _ = numpy_ewald(positions, charges, -1.0, box, alpha=7.0 / box)
    force = forces.pme(positions, charges, -1.0, box=box, cells=8)
    assert rel_rms(force, reference) < 1.2 * 2.9e-4  # the figure the Python guide quotes, 20 % margin
    fine = forces.pme(positions, charges, -1.0, box=box, cells=8, refinement=2)
    assert rel_rms(fine, reference) < rel_rms(force, reference) / 4


def test_periodic_shortcuts_against_the_true_periodic_sum():
    """The minimum image is not the periodic sum: measured 3.9 % and 7.7 % RMS from Ewald for two
    uniform random gases of N = 300 (SPEC quotes ~16 % for a hard-sphere gas at nu = 0.076)."""
    rng = np.random.default_rng(1)
    box = 0.0127
    positions = rng.uniform(0, box, (300, 3))
    charges = np.ones(300)
    ewald = np.asarray(forces.pme(positions, charges, -1.0, box=box))
    minimum_image = np.asarray(forces.direct(positions, charges, -1.0, box=box, periodic=True))
    error = rel_rms(minimum_image, ewald)
    assert error > 100 * 2e-4, error  # far beyond PME's own error


def test_the_mesh_energy_gradient_is_autodiff_of_the_full_transform():
    """The one-inverse-FFT gradient of ``sum w |rfftn(Q)|^2`` against jax's autodiff of the same
    energy written over the full fftn, with w(m) = w(-m), on even and odd meshes (rounding: 1e-12)."""
    pme_module = importlib.import_module("granjax.forces.pme")  # granjax.forces.pme is the function
    rng = np.random.default_rng(3)
    for points in (8, 9):
        mesh = jnp.asarray(rng.normal(size=(points,) * 3))
        mirror = np.ix_(*[(-np.arange(points)) % points] * 3)
        full = rng.uniform(size=(points,) * 3)
        full = full + full[mirror]
        half = full[..., : points // 2 + 1].copy()
        half[..., 1:(points + 1) // 2] *= 2.0  # the rfft half space stands for m and -m
        reference = jax.grad(lambda q: jnp.sum(jnp.asarray(full) * jnp.abs(jnp.fft.fftn(q)) ** 2))(mesh)
        ours = jax.jit(jax.grad(pme_module._mesh_energy))(mesh, jnp.asarray(half))
        assert float(jnp.max(jnp.abs(ours - reference)) / jnp.max(jnp.abs(reference))) < 1e-12
