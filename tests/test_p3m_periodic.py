"""Periodic P3M: tolerances met against the independent numpy Ewald sum, Ewald's constants, energy."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import granjax
from granjax import forces
from granjax.forces.p3m import P3M, compiled, for_tolerance
from tests.reference import clustered_gas, hard_sphere_gas, numpy_ewald, rel_rms

# the Madelung energy of a simple cubic lattice of charges in a neutralising background (one per
# cube of side L): E = -2.837297 q^2 / (2 L) (Nijboer & De Wette 1957; the Wigner crystal value)
SIMPLE_CUBIC = -2.837297479


@pytest.mark.parametrize("configuration", ["gas", "clustered"])
@pytest.mark.parametrize("tolerance", [1e-2, 1e-3, 1e-4])
def test_periodic_p3m_meets_the_tolerance_against_the_ewald_sum(configuration, tolerance):
    """Relative RMS force error over all N particles within the tolerance, against numpy Ewald.

    The method checks itself on 1024 sampled targets against granjax's own Ewald sum; this test
    uses every target and the independent numpy sum (converged to 1e-8, alpha L = 10).
    """
    if configuration == "gas":
        positions, side = hard_sphere_gas(1000)
        charges = np.ones(1000)  # like charges: the net force is a small residue of the neutralised sum
    else:
        positions, charges, side = clustered_gas()
    reference, _ = numpy_ewald(positions, charges, -2.0, side, alpha=10.0 / side, n_max=14)
    force = forces.p3m(positions, charges, -2.0, box=side, tolerance=tolerance, periodic=True)
    assert rel_rms(force, reference) <= tolerance


# the errors docs/methods/long_range_performance.md quotes at the thesis's size (N = 5832, like
# charges, 1024 sampled targets against the Ewald sum), held to 10 % of each figure
THESIS_SIZE_ERRORS = {1e-2: 2.9e-3, 1e-3: 4.1e-4, 1e-4: 5.8e-5}


def test_the_quoted_errors_at_the_thesis_size():
    """At N = 5832 the chosen structures give the quoted errors against the Ewald sum (granjax's
    ewald_on, itself within 3e-10 of the numpy Ewald sum): each below its tolerance, as the
    contract says, and at the figure the docs give."""
    from granjax.boundary import Boundary
    from granjax.forces.ewald import ewald_on
    from granjax.initial import box_side, random_gas

    number = 5832
    side = box_side(number, 5e-4, 0.076)
    positions = np.asarray(random_gas(jax.random.PRNGKey(0), jnp.full(number, 5e-4), Boundary("periodic", (side,) * 3)))
    charges = np.ones(number)
    targets = np.sort(np.random.default_rng(1).choice(number, 1024, replace=False))
    exact = np.asarray(ewald_on(jnp.asarray(targets), positions, charges, 1.0, box=side))
    for tolerance, quoted in THESIS_SIZE_ERRORS.items():
        structure, _ = for_tolerance(positions, charges, 1.0, box=side, tolerance=tolerance, periodic=True)
        force = np.asarray(compiled(structure)(jnp.asarray(positions), jnp.asarray(charges), 1.0)[0])
        error = float(np.sqrt(np.mean(np.sum((force[targets] - exact) ** 2, axis=1)) / np.mean(np.sum(force**2, axis=1))))
        assert error < tolerance
        assert error == pytest.approx(quoted, rel=0.1)


def test_a_lone_charge_has_the_madelung_energy_and_no_force():
    """One charge per periodic cube: Ewald's self and background terms give the simple cubic
    lattice's Madelung energy, which the mesh (its own cloud removed) must not change. The cut-off
    is far out (erfc(6.25) ~ 1e-18): the shift at r_c gives a lone charge its background's share."""
    side = 0.02
    for order in (3, 5, 7):
        structure = P3M((side,) * 3, side / 40, side / 40, side / 3.2, capacity=2, periodic=True, order=order)
        force, potentials, _ = compiled(structure)(jnp.asarray([[0.0071, 0.0123, 0.0157]]), jnp.asarray([1.5]), -1.0)
        # our sign: E = -k (Gaussian energy), with k = -1 (repulsive)
        assert abs(0.5 * float(potentials[0]) / (SIMPLE_CUBIC * 1.5**2 / (2 * side)) - 1.0) < 1e-9
        assert float(jnp.max(jnp.abs(force))) < 1e-9 * 1.5**2 / side**2


def test_two_charges_half_a_box_apart_feel_no_force_and_the_energy_is_ewalds():
    side = 0.02
    positions = np.array([[0.003, 0.007, 0.011], [0.013, 0.007, 0.011]])  # L/2 along x
    charges = np.array([1.0, 1.0])
    structure = P3M((side,) * 3, side / 24, side / 24, side / 3.2, capacity=2, periodic=True, order=7)
    force, potentials, _ = compiled(structure)(jnp.asarray(positions), jnp.asarray(charges), -1.0)
    _, energy = numpy_ewald(positions, charges, -1.0, side, alpha=10.0 / side, n_max=14)
    # zero by the lattice's symmetry; the mesh breaks it at the method's accuracy (order 7, a = 1:
    # 5e-5 of the pair force 1/(L/2)^2)
    assert float(jnp.max(jnp.abs(force))) < 1e-4 / (side / 2) ** 2
    assert abs(0.5 * float(jnp.sum(potentials)) / energy - 1.0) < 1e-4


def test_periodic_p3m_is_conservative_and_differentiable_in_the_strength():
    positions, charges, side = clustered_gas(seed=4)
    structure = P3M((side,) * 3, side / 24, side / 24, side / 4, capacity=400, periodic=True, order=5)
    x, c = jnp.asarray(positions), jnp.asarray(charges)
    force, potentials, overflow = compiled(structure)(x, c, 0.7)
    assert not bool(overflow)
    energy = jax.jit(lambda x, k: 0.5 * jnp.sum(structure(x, c, k)[1]))
    # forces are the exact negative gradient of the method's energy (A&S erfc: 1.5e-7 absolute)
    assert rel_rms(-jax.grad(energy)(x, 0.7), np.asarray(force)) < 1e-5
    # the energy is linear in k: dE/dk = E/k, through jax.grad
    assert abs(float(jax.grad(energy, argnums=1)(x, 0.7)) * 0.7 / float(energy(x, 0.7)) - 1.0) < 1e-12
    _, exact = numpy_ewald(positions, charges, 0.7, side, alpha=10.0 / side, n_max=14)
    assert abs(float(energy(x, 0.7)) / exact - 1.0) < 1e-3


def test_elastic_periodic_gas_with_p3m_conserves_energy():
    scene = granjax.demo_scene().replace(
        particles={"number": 300}, contact={"restitution": 1.0},
        long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-3, "during_equilibration": True},
        integration={"duration": 0.01, "equilibration": 0.0, "record_every": 50, "records_per_block": 10},
    )
    assert scene.boundary.kind == "periodic"
    records = granjax.run(scene)
    energy = records["kinetic_energy"][0] + records["elastic_energy"][0] + records["potential_energy"][0]
    # as for the walled gas (test_p3m): the forces are the gradient of the method's energy, so the
    # Verlet bound of the direct sum (2e-5 over 5000 steps) holds up to the force jump at r_c
    assert np.max(np.abs(energy / energy[0] - 1)) < 2e-5


@pytest.mark.parametrize("periodic", [True, False])
def test_float32_p3m_meets_the_tolerance_and_returns_the_callers_precision(periodic):
    """precision = "float32" runs the whole evaluation in float32 and is checked as such: the
    error against the float64 reference (numpy Ewald, or the open direct sum) stays within the
    tolerance, and forces come back in float64 for the float64 integrator."""
    positions, side = hard_sphere_gas(1000)
    charges = np.ones(1000)
    if periodic:
        reference, _ = numpy_ewald(positions, charges, -2.0, side, alpha=10.0 / side, n_max=14)
    else:
        reference = np.asarray(forces.direct(positions, charges, -2.0))
    for tolerance in (1e-2, 1e-3):
        force = forces.p3m(positions, charges, -2.0, box=side, tolerance=tolerance, periodic=periodic,
                           precision="float32")
        assert force.dtype == jnp.float64
        assert rel_rms(force, reference) <= tolerance
