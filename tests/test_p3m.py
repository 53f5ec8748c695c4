"""P3M, the accuracy-controlled long-range method: tolerances met against an independent numpy sum."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import granjax
from granjax import forces
from granjax.forces.p3m import P3M, cheapest, compiled, p3m
from tests.reference import numpy_forces, rel_rms


def open_cube(n, seed=0, mixed=False):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(0.0, 0.03, (n, 3))
    charges = rng.uniform(0.5, 1.5, n) * (np.where(rng.uniform(size=n) < 0.3, -1.0, 1.0) if mixed else 1.0)
    return positions, charges, np.full(3, 0.03)


def thin_ring(n, seed=0):
    """A Gaussian ring in a flat walled box, as in the ring scenes (R = 0.09 m, width 0.01 m)."""
    rng = np.random.default_rng(seed)
    box = np.array([0.2, 0.2, 0.004])
    radius = 0.09 + 0.01 * rng.standard_normal(n)
    angle = rng.uniform(0, 2 * np.pi, n)
    z = 0.002 + 0.0005 * rng.uniform(-1, 1, n)
    positions = np.stack([0.1 + radius * np.cos(angle), 0.1 + radius * np.sin(angle), z], axis=1)
    return np.clip(positions, 0, box * (1 - 1e-12)), np.ones(n), box


@pytest.mark.parametrize("geometry", ["open", "ring"])
@pytest.mark.parametrize("tolerance", [1e-2, 1e-3])
def test_p3m_meets_the_tolerance_against_the_full_direct_sum(geometry, tolerance):
    """The relative RMS force error over every particle stays within the requested tolerance.

    The method checks itself on 1024 sampled targets; here all N targets are checked against an
    independent numpy sum, with mixed charges in the cube.
    """
    positions, charges, box = open_cube(1000, mixed=True) if geometry == "open" else thin_ring(1000)
    strength = 2.0
    force = p3m(positions, charges, strength, box=box, tolerance=tolerance)
    reference = numpy_forces(positions, charges, strength, positions[:, None] - positions[None])
    assert rel_rms(force, reference) <= tolerance


def test_p3m_forces_are_minus_the_gradient_of_its_energy_and_the_energy_is_close_to_exact():
    positions, charges, box = open_cube(400, seed=1, mixed=True)
    structure = cheapest(positions, tuple(box), 1.5, 4.5)
    call = compiled(structure)
    force, potentials, overflow = call(jnp.asarray(positions), jnp.asarray(charges), 1.0)
    assert not bool(overflow)
    grad = jax.jit(jax.grad(lambda x: 0.5 * jnp.sum(structure(x, jnp.asarray(charges), 1.0)[1])))(jnp.asarray(positions))
    # exact up to the erfc approximation (absolute error 1.5e-7, A&S 7.1.26) of the short part
    assert rel_rms(-grad, np.asarray(force)) < 1e-5
    exact = forces.direct_energy(positions, charges, 1.0)
    # the mesh self term and the shift at r_c leave the energy off by about the force error
    assert abs(0.5 * float(jnp.sum(potentials)) / float(exact) - 1.0) < 1e-2


def test_p3m_reports_a_full_cell_instead_of_dropping_pairs():
    positions, charges, box = open_cube(400, seed=2)
    roomy = cheapest(positions, tuple(box), 1.0, 4.0)
    tight = P3M(roomy.box, roomy.spacing, roomy.split, roomy.cutoff, capacity=roomy.capacity - 1)
    assert not bool(compiled(roomy)(jnp.asarray(positions), jnp.asarray(charges), 1.0)[2])
    assert bool(compiled(tight)(jnp.asarray(positions), jnp.asarray(charges), 1.0)[2])


def test_p3m_rejects_what_it_cannot_do():
    positions, charges, box = open_cube(50)
    with pytest.raises(ValueError, match=r"tolerance = 1e-05 is out of range; allowed: \[0.0001, 1\]"):
        p3m(positions, charges, 1.0, box=box, tolerance=1e-5)
    with pytest.raises(ValueError, match=r"cutoff = 0.012 m is out of range .* allowed: \(0, 0.01\] m"):
        P3M(tuple(box), 0.002, 0.003, 0.012, capacity=4, periodic=True)
    with pytest.raises(ValueError, match=r"order = 4 is not allowed; allowed: \[3, 5, 7\]"):
        P3M(tuple(box), 0.002, 0.003, 0.009, capacity=4, order=4)
    with pytest.raises(ValueError, match="lies outside the box"):
        p3m(positions + 0.03, charges, 1.0, box=box, tolerance=1e-3)


def test_elastic_walled_gas_with_p3m_conserves_energy():
    scene = granjax.demo_scene().replace(
        particles={"number": 300}, contact={"restitution": 1.0}, boundary={"kind": "walls"},
        long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-2, "during_equilibration": True},
        integration={"duration": 0.01, "equilibration": 0.0, "record_every": 50, "records_per_block": 10},
    )
    records = granjax.run(scene)
    energy = records["kinetic_energy"][0] + records["elastic_energy"][0] + records["potential_energy"][0]
    assert records["potential_energy"][0, 0] > 0  # repulsive
    # the direct sum holds 2e-5 over 5000 steps on this scene (test_longrange_simulation); P3M's
    # forces are the gradient of its energy, so the same Verlet bound applies up to the force jump
    # at r_c (measured: 1.5e-6 over these 500 steps)
    assert np.max(np.abs(energy / energy[0] - 1)) < 2e-5


@pytest.mark.parametrize("periodic", [True, False])
def test_a_mesh_past_the_caches_takes_the_particles_in_mesh_order_with_the_same_forces(periodic):
    """On a mesh of 2^20 nodes or more the clouds go in mesh order (a sort and its inverse):
    the forces and potentials equal the run-order evaluation to summation round-off."""
    from granjax.forces.p3m import _SORTED_MESH_POINTS

    rng = np.random.default_rng(3)
    box = 1.0
    positions = jnp.asarray(rng.uniform(0.05, 0.95, (300, 3)))
    charges = jnp.asarray(rng.choice([-1.0, 1.0], 300))
    spacing = box / (128 if periodic else 64)
    structure = P3M((box,) * 3, spacing, spacing, 0.1, capacity=40, periodic=periodic, order=5)
    assert np.prod(structure.fft_shape) >= _SORTED_MESH_POINTS
    force, potential = jax.jit(lambda x, c: structure._mesh(x, c, 1.0))(positions, charges)
    in_order, potential_in_order = jax.jit(lambda x, c: structure._mesh_in_order(x, c, 1.0))(positions, charges)
    scale = float(jnp.max(jnp.abs(in_order)))
    assert float(jnp.max(jnp.abs(force - in_order))) < 1e-12 * scale
    assert float(jnp.max(jnp.abs(potential - potential_in_order))) < 1e-12 * float(jnp.max(jnp.abs(potential_in_order)))
