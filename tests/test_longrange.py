"""Long-range forces: direct sum, multipole terms and HLC against independent numpy sums."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from granjax import forces
from granjax.forces import multipole
from granjax.forces.hlc import HLC, hlc
from tests.reference import hard_sphere_gas, numpy_forces, rel_rms


def cell_image_separation(positions, box, levels, flat=False):
    """r_i - r_j through the image whose cell lies in the 3^H cube centred on i's cell."""
    cells = np.array([3**levels, 3**levels, 1 if flat else 3**levels])
    width = box / cells
    cell = np.clip(np.floor(positions / width).astype(int), 0, cells - 1)
    offset = cell[:, None] - cell[None]
    half = (cells - 1) // 2
    wrapped = np.mod(offset + half, cells) - half
    return positions[:, None] - positions[None] - (offset - wrapped) * width, offset


def awkward_configuration(seed, n, box, levels, flat=False):
    """Random gas plus a crowded cell, empty cells, particles on cell faces, mixed charges."""
    rng = np.random.default_rng(seed)
    cells = np.array([3**levels, 3**levels, 1 if flat else 3**levels])
    width = box / cells
    positions = rng.uniform(0, 1, (n, 3)) * box * np.array([0.6, 1.0, 1.0])  # the x > 0.6 L slab stays empty
    positions[:12] = width * (np.array([1, 1, 0]) + rng.uniform(0.2, 0.8, (12, 3)) * np.array([1, 1, 0.5]))  # crowded
    positions[12:20] = width * rng.integers(0, cells, (8, 3))  # exactly on cell corners and faces
    positions[12:20, 2] += np.arange(8) * 0.01 * width[2]  # ... but never two at one point
    charges = rng.uniform(0.5, 1.5, n) * np.where(rng.uniform(size=n) < 0.3, -1.0, 1.0)
    return np.minimum(positions, box * (1 - 1e-12)), charges


# --- direct sum ---------------------------------------------------------------------------------

def test_direct_open_and_periodic_against_numpy():
    rng = np.random.default_rng(0)
    positions = rng.uniform(0, 0.02, (300, 3))
    charges = rng.normal(size=300)
    d = positions[:, None] - positions[None]
    np.testing.assert_allclose(forces.direct(positions, charges, -2.0), numpy_forces(positions, charges, -2.0, d), rtol=1e-12, atol=0)
    image = d - 0.02 * np.round(d / 0.02)
    periodic = forces.direct(positions, charges, -2.0, box=0.02, periodic=True)
    assert rel_rms(periodic, numpy_forces(positions, charges, -2.0, image)) < 1e-13
    s2 = forces.direct(positions, charges, 0.5, exponent=2.0)
    assert rel_rms(s2, numpy_forces(positions, charges, 0.5, d, exponent=2.0)) < 1e-13


def test_direct_minimum_image_in_box_units_and_in_general_boxes():
    """A cube known at trace time is summed in box units (the box folded into the coupling as
    L^-s and into the forces as 1/L); a traced or a non-cubic box wraps by L round(d/L). Both
    give the numpy minimum image to rounding, for s = 1 and s = 2, forces and energies."""
    rng = np.random.default_rng(3)
    box = np.array([0.02, 0.02, 0.02])
    positions = rng.uniform(0, 0.02, (300, 3))
    charges = rng.normal(size=300)
    d = positions[:, None] - positions[None]
    traced = jax.jit(lambda p, c, b, s: forces.pair_sum(p, c, 0.7, box=b, images="minimum_image", exponent=s),
                     static_argnums=3)
    for exponent in (1.0, 2.0):
        reference = numpy_forces(positions, charges, 0.7, d - box * np.round(d / box), exponent=exponent)
        cube = forces.pair_sum(positions, charges, 0.7, box=tuple(box), images="minimum_image", exponent=exponent)
        general = traced(positions, charges, box, exponent)
        assert rel_rms(cube[0], reference) < 1e-13 and rel_rms(general[0], reference) < 1e-13
        assert rel_rms(cube[1], general[1]) < 1e-13
    slab = np.array([0.02, 0.03, 0.05])
    positions = positions * slab / 0.02
    d = positions[:, None] - positions[None]
    reference = numpy_forces(positions, charges, 0.7, d - slab * np.round(d / slab))
    assert rel_rms(forces.direct(positions, charges, 0.7, box=slab, periodic=True), reference) < 1e-13


def test_direct_pairs_outside_the_own_tile_are_unmasked_and_stay_exact():
    """Off each target tile's own sources the open and minimum-image sums mask nothing: the
    padded sources (zero charge, at the origin) and the tile's own zeroed charges are kept from
    0 x inf by a floor on r^2 alone. With a particle exactly at the origin, N = 131 (two full
    tiles of 64 and a padded one) and s = 1, 2, 3, forces and potentials equal numpy's to
    rounding (1e-13; float32: 1e-5) and are finite."""
    rng = np.random.default_rng(5)
    positions = rng.uniform(0, 0.02, (131, 3))
    positions[70] = 0.0  # in the second tile, where the third tile's padding sits
    charges = rng.normal(size=131)
    d = positions[:, None] - positions[None]
    for images, separation in (("open", d), ("minimum_image", d - 0.02 * np.round(d / 0.02))):
        box = None if images == "open" else (0.02,) * 3
        r = np.linalg.norm(separation, axis=-1)
        np.fill_diagonal(r, np.inf)
        for exponent in (1.0, 2.0, 3.0):
            force, potential = forces.pair_sum(positions, charges, 0.7, box=box, images=images, exponent=exponent)
            assert rel_rms(force, numpy_forces(positions, charges, 0.7, separation, exponent=exponent)) < 1e-13
            expected = -(0.7 * charges[:, None] * charges[None] / r**exponent).sum(axis=1)
            assert rel_rms(potential, expected) < 1e-13
        single = forces.pair_sum(positions.astype(np.float32), charges.astype(np.float32), np.float32(0.7), box=box,
                                 images=images)
        assert np.all(np.isfinite(single[0])) and np.all(np.isfinite(single[1]))
        assert rel_rms(single[0], numpy_forces(positions, charges, 0.7, separation)) < 1e-5


def test_float32_direct_and_hlc_add_less_than_the_smallest_tolerance():
    """precision = "float32" (scene ``long_range.precision``) for the direct sum and HLC: in the
    hard-sphere gas with mixed charges the force error it adds stays below 1e-5, the smallest
    tolerance a float32 far field is offered for (float32 rounds at 6e-8; summed over ~1e3 terms
    that largely cancel, we measure ~2e-6 at N = 5832), and forces come back in float64."""
    import dataclasses

    from granjax.forces.direct import DirectTerm

    positions, side = hard_sphere_gas(1000)
    charges = np.random.default_rng(3).choice([-1.0, 2.0], 1000)
    d = positions[:, None] - positions[None]
    reference = numpy_forces(positions, charges, -2.0, d - side * np.round(d / side))
    force, energy, _, _ = DirectTerm("minimum_image", (side,) * 3, "float32")(positions, charges, -2.0)
    assert force.dtype == jnp.float64
    assert rel_rms(force, reference) < 1e-5
    exact_energy = DirectTerm("minimum_image", (side,) * 3)(positions, charges, -2.0)[1]
    assert abs(float(energy / exact_energy) - 1.0) < 1e-5
    # H = 3 too: the block moments are summed about the box origin, and in float32 their
    # cancellation gave 1.8e-5 there (7.6e-7 at H = 2) until they were kept in float64
    for levels, near_field in itertools.product((2, 3), ("sphere", "cells")):
        structure = HLC((side,) * 3, levels, True, capacity=1, near_field=near_field)
        structure = dataclasses.replace(structure, capacity=int(structure.cell_table(jnp.asarray(positions))[1]))
        single = dataclasses.replace(structure, precision="float32")(positions, charges, -2.0)[0]
        assert single.dtype == jnp.float64
        assert rel_rms(single, structure(positions, charges, -2.0)[0]) < 1e-5


def test_reciprocal_sqrt_is_float64_accurate_over_its_range():
    """The pair kernels' 1/sqrt (an integer bit seed and two series steps, vectorised where
    XLA's float64 rsqrt is not) agrees with numpy to 4 ulp from 1e-307 to 1e308, on a mantissa
    grid fine enough to meet the seed's worst offsets (it is periodic in two octaves)."""
    from granjax.forces.kernel import reciprocal_sqrt

    mantissas = np.linspace(1.0, 4.0, 20001)
    r2 = np.concatenate([mantissas * scale for scale in (1e-307, 1e-36, 1e-12, 1.0, 1e36, 2.5e307)]
                        + [np.logspace(-307, 308, 20001)])
    exact = 1.0 / np.sqrt(r2)
    assert np.max(np.abs(np.asarray(reciprocal_sqrt(jnp.asarray(r2))) / exact - 1.0)) < 4 * np.finfo(float).eps


def test_screened_pair_fast_path_within_the_erfc_bound_of_the_exact_one():
    """The pair loops' screened kernel (A&S 7.1.26 erfc) against JAX's erfc: |d erfc| < 1.5e-7
    (A&S's bound) gives |d phi| < 1.5e-7 |k c c| / r and |d g| < 1.5e-7 |k c c| / r^3."""
    from scipy.special import erfc

    from granjax.forces.kernel import screened_pair

    r = np.geomspace(1e-4, 5e-2, 400)
    alpha, coupling = 60.0, -2.5
    g_fast, phi_fast = screened_pair(jnp.asarray(r**2), coupling, alpha)
    g_exact, phi_exact = screened_pair(jnp.asarray(r**2), coupling, alpha, exact=True)
    x = alpha * r
    np.testing.assert_allclose(np.asarray(phi_exact), -coupling * erfc(x) / r, rtol=1e-13, atol=1e-300)
    force = -coupling * (erfc(x) / r + 2 * alpha / np.sqrt(np.pi) * np.exp(-x * x)) / r**2
    np.testing.assert_allclose(np.asarray(g_exact), force, rtol=1e-13)
    assert np.all(np.abs(np.asarray(phi_fast - phi_exact)) * r / abs(coupling) < 1.5e-7)
    assert np.all(np.abs(np.asarray(g_fast - g_exact)) * r**3 / abs(coupling) < 1.5e-7)


def test_gaussian_is_accurate_and_stays_finite_far_out():
    """The screened pairs' exp(-x^2) (a degree-8 series times 2^n set in the exponent bits)
    agrees with numpy to 1e-9 relative wherever the value is above 1e-300 -- the series'
    remainder (ln 2 / 2)^9 / 9! is 2e-10 -- and far out is tiny, finite and not negative."""
    from granjax.forces.kernel import gaussian

    x = np.concatenate([np.linspace(0.0, 26.2, 200001), [1e-300, 1e-8]])
    exact = np.exp(-x * x)
    assert np.max(np.abs(np.asarray(gaussian(jnp.asarray(x))) / exact - 1.0)) < 1e-9
    far = np.asarray(gaussian(jnp.asarray([27.0, 1e3, 1e200, np.inf])))
    assert np.all(np.isfinite(far)) and np.all(far >= 0.0) and np.all(far < 1e-300)


def test_pair_kernel_arithmetic_differentiates():
    """Gradients pass through the bit seeds (constants to JAX): 1/sqrt by its own rule, exp by the
    series, so forces stay differentiable: d/dx and d^2/dx^2 of 1/sqrt(x) to 1e-14 (the rule
    -y^3/2 carries three times the value's 8e-16) and d/dx of exp(-x^2) to 1e-8 against their
    analytic derivatives (the series' derivative is of degree 7: its remainder is
    (ln 2 / 2)^8 / 8! = 5.7e-9)."""
    from granjax.forces.kernel import gaussian, reciprocal_sqrt

    r2 = jnp.asarray(np.logspace(-12, 4, 33))
    slope = jax.vmap(jax.grad(reciprocal_sqrt))(r2)
    assert np.max(np.abs(np.asarray(slope) / (-0.5 * np.asarray(r2) ** -1.5) - 1.0)) < 1e-14
    curvature = jax.vmap(jax.grad(jax.grad(reciprocal_sqrt)))(r2)
    assert np.max(np.abs(np.asarray(curvature) / (0.75 * np.asarray(r2) ** -2.5) - 1.0)) < 1e-14
    x = jnp.linspace(0.05, 5.0, 100)
    slope = jax.vmap(jax.grad(gaussian))(x)
    exact = -2.0 * np.asarray(x) * np.exp(-np.asarray(x) ** 2)
    assert np.max(np.abs(np.asarray(slope) / exact - 1.0)) < 1e-8


def test_direct_cutoffs():
    rng = np.random.default_rng(1)
    box = 0.02
    positions = rng.uniform(0, box, (200, 3))
    charges = np.ones(200)
    d = positions[:, None] - positions[None]
    image = d - box * np.round(d / box)
    inside = np.linalg.norm(image, axis=-1) < box / 2
    sphere = forces.direct(positions, charges, 1.0, box=box, periodic=True, images="sphere")
    assert rel_rms(sphere, numpy_forces(positions, charges, 1.0, image, mask=inside)) < 1e-13
    # shifted force (eq 3.18): continuous, zero at r_oco, and minus the gradient of its potential
    pair = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    values = []
    for r in (0.0099, 0.01 - 1e-12):
        pair[1, 0] = r
        values.append(float(forces.direct(pair + 0.005, np.ones(2), 1.0, box=box, periodic=True, images="shifted")[0, 0]))
    assert abs(values[1]) < 1e-7 * abs(values[0])  # F(r_oco - eps) ~ eps dF/dr
    grad = jax.grad(lambda p: forces.direct_energy(p, charges, 1.0, box=box, periodic=True, images="shifted"))
    assert rel_rms(-grad(jnp.asarray(positions)), forces.direct(positions, charges, 1.0, box=box, periodic=True, images="shifted")) < 1e-12


def test_direct_gradient_of_potential_is_minus_force():
    rng = np.random.default_rng(2)
    positions = jnp.asarray(rng.uniform(0, 1, (150, 3)))
    charges = jnp.asarray(rng.normal(size=150))
    force = forces.direct(positions, charges, 0.3)
    grad = jax.grad(lambda p: forces.pair_sum(p, charges, 0.3)[1].sum() * 0.5)(positions)
    assert rel_rms(-grad, force) < 1e-13
    # and the energy is differentiable in the strength: dE/dk = E/k
    energy = lambda k: forces.direct_energy(positions, charges, k)
    np.testing.assert_allclose(jax.grad(energy)(0.3), energy(0.3) / 0.3, rtol=1e-12)


def test_direct_rejects_bad_input():
    with pytest.raises(ValueError, match=r"charges has a non-finite entry nan at index \(1,\)"):
        forces.direct(np.zeros((2, 3)), [1.0, float("nan")], 1.0)
    with pytest.raises(ValueError, match=r"positions\[1\] = \[0.5, 0.5, 1.5\] lies outside the box"):
        forces.direct(np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 1.5]]), [1.0, 1.0], 1.0, box=1.0, periodic=True)


# --- multipoles ------------------------------------------------------------------------------

def test_multipole_terms_hand_derived():
    a, distance = 0.1, 2.0
    target = np.array([0.0, 0.0, distance])
    # same sign (Table 2.1, case 1 in spirit): +1 at z = +-a; centre of |c| at the origin, no dipole
    same = multipole.terms(target, 1.0, np.array([[0, 0, a], [0, 0, -a]]), np.array([1.0, 1.0]), 1.0)
    np.testing.assert_allclose(same["monopole"], [0, 0, -2 / distance**2], atol=1e-15)
    np.testing.assert_allclose(same["dipole"], 0.0, atol=1e-15)
    np.testing.assert_allclose(same["quadrupole"], [0, 0, -6 * a**2 / distance**4], atol=1e-15)
    # mixed sign (case 2): +1 at +a, -1 at -a: no monopole, dipole p = 2a along z, no zz quadrupole
    mixed = multipole.terms(target, 1.0, np.array([[0, 0, a], [0, 0, -a]]), np.array([1.0, -1.0]), 1.0)
    np.testing.assert_allclose(mixed["monopole"], 0.0, atol=1e-15)
    np.testing.assert_allclose(mixed["dipole"], [0, 0, -4 * a / distance**3], atol=1e-15)
    np.testing.assert_allclose(mixed["quadrupole"], 0.0, atol=1e-15)
    # expanded about a member (case B of Table 2.1): the dipole no longer vanishes for equal signs
    shifted = multipole.terms(target, 1.0, np.array([[0, 0, a], [0, 0, -a]]), np.array([1.0, 1.0]), 1.0, center=[0, 0, a])
    exact = -1 / (distance - a) ** 2 - 1 / (distance + a) ** 2
    error_member = abs(float(shifted["total"][2]) / exact - 1)
    error_centre = abs(float(same["total"][2]) / exact - 1)
    assert abs(float(shifted["dipole"][2])) > 0
    # leading remainders: 5 (a/D)^4 about the centre, 2 (2a/D)^3 about a member (from the series of 1/r^2)
    x = a / distance
    assert 4 * x**4 < error_centre < 6 * x**4
    assert 2 * (2 * x) ** 3 < error_member < 3 * (2 * x) ** 3


def test_multipole_error_falls_with_the_expected_power():
    rng = np.random.default_rng(3)
    group = rng.uniform(-0.5, 0.5, (20, 3))
    charges = rng.uniform(0.2, 1.0, 20) * np.where(np.arange(20) < 7, -1.0, 1.0)  # mixed, net charge != 0
    direction = np.array([0.48, 0.6, 0.64])
    distances = np.geomspace(8, 64, 6)
    errors = {"m": [], "m+q": []}
    for distance in distances:
        target = distance * direction
        d = target - group
        exact = -(charges[:, None] * d / np.linalg.norm(d, axis=1)[:, None] ** 3).sum(0)
        out = multipole.terms(target, 1.0, group, charges, 1.0)
        errors["m"].append(np.linalg.norm(np.asarray(out["monopole"]) - exact) / np.linalg.norm(exact))
        errors["m+q"].append(np.linalg.norm(np.asarray(out["total"]) - exact) / np.linalg.norm(exact))
    slope_m = np.polyfit(np.log(distances), np.log(errors["m"]), 1)[0]
    slope_q = np.polyfit(np.log(distances), np.log(errors["m+q"]), 1)[0]
    assert abs(slope_m + 1) < 0.15, slope_m  # (size/distance)^(p+1), p = 0
    assert abs(slope_q + 3) < 0.15, slope_q  # p = 2


# --- cell tables ---------------------------------------------------------------------------

@pytest.mark.parametrize("cells", [7, 10**9])  # int32 keys, and int64 ones (cells x N >= 2^31)
def test_cell_order_is_numpys_stable_argsort(cells):
    from granjax.forces.cells import cell_order, cell_table

    rng = np.random.default_rng(3)
    ids = rng.integers(0, min(cells, 7), 500) * (cells // 7)  # many ties, ids up to the top of the range
    order, sorted_ids = cell_order(jnp.asarray(ids), cells)
    expected = np.argsort(ids, kind="stable")
    np.testing.assert_array_equal(np.asarray(order), expected)
    np.testing.assert_array_equal(np.asarray(sorted_ids), ids[expected])
    if cells == 7:  # every cell lists its members in index order
        table, fullest = cell_table(jnp.asarray(ids), cells, 100)
        for cell in range(cells):
            members = np.asarray(table[cell])
            np.testing.assert_array_equal(members[members < len(ids)], np.flatnonzero(ids == cell))
        assert int(fullest) == np.bincount(ids).max()


# --- HLC -------------------------------------------------------------------------------------

@pytest.mark.parametrize("levels, flat", [(1, False), (2, False), (2, True), (3, True)])
def test_hierarchy_tiles_the_cube_once(levels, flat):
    for periodic in (True, False):
        structure = HLC((1.0, 1.0, 1.0), levels, periodic, capacity=1, flat=flat)
        covered = structure.covered_offsets
        assert len(np.unique(covered, axis=0)) == len(covered)
        reach = (3 ** structure.far_levels - 1) // 2
        assert np.all(np.abs(covered[:, :2]) <= reach) and len(covered) == (2 * reach + 1) ** (2 if flat else 3)


@pytest.mark.parametrize("levels", [1, 2])
def test_hlc_exact_equals_cell_image_sum_periodic(levels):
    box = 0.05
    positions, charges = awkward_configuration(4, 377, box, levels)
    d, _ = cell_image_separation(positions, box, levels)
    reference = numpy_forces(positions, charges, -1.5, d)
    got = hlc(positions, charges, -1.5, box=box, periodic=True, levels=levels, order="exact", background=False)
    assert rel_rms(got, reference) < 1e-12


@pytest.mark.parametrize("flat", [False, True])
def test_hlc_exact_with_walls_is_the_open_sum(flat):
    box = np.array([0.05, 0.05, 0.004 if flat else 0.05])
    positions, charges = awkward_configuration(5, 301, box, 2, flat)
    reference = numpy_forces(positions, charges, 0.8, positions[:, None] - positions[None])
    got = hlc(positions, charges, 0.8, box=box, periodic=False, levels=2, order="exact", flat=flat)
    assert rel_rms(got, reference) < 1e-12
    # the thesis's literal cover misses part of the box near walls
    _, offset = cell_image_separation(positions, box, 2, flat)
    inside = np.all(np.abs(offset) <= 4, axis=-1)
    thesis = hlc(positions, charges, 0.8, box=box, periodic=False, levels=2, order="exact", flat=flat, cover="thesis")
    assert rel_rms(thesis, numpy_forces(positions, charges, 0.8, positions[:, None] - positions[None], mask=inside)) < 1e-12


def test_hlc_exact_flat_periodic():
    box = np.array([0.05, 0.05, 0.003])
    positions, charges = awkward_configuration(6, 250, box, 2, flat=True)
    d, _ = cell_image_separation(positions, box, 2, flat=True)
    d[..., 2] = positions[:, None, 2] - positions[None, :, 2]  # z is not periodic in the flat geometry
    got = hlc(positions, charges, 1.0, box=box, periodic=True, levels=2, order="exact", flat=True, background=False)
    assert rel_rms(got, numpy_forces(positions, charges, 1.0, d)) < 1e-12


def test_hlc_orders_improve_and_single_members_are_exact():
    rng = np.random.default_rng(7)
    box = 0.03
    positions = rng.uniform(0, box, (600, 3))
    charges = np.ones(600)
    exact = hlc(positions, charges, 1.0, box=box, periodic=False, levels=2, order="exact")
    m = hlc(positions, charges, 1.0, box=box, periodic=False, levels=2, order="m")
    mq = hlc(positions, charges, 1.0, box=box, periodic=False, levels=2, order="m+q")
    assert rel_rms(mq, exact) < rel_rms(m, exact) < 0.2
    # three particles far apart: every pseudo particle holds one member, so "m" is exact
    sparse = np.array([[0.001, 0.001, 0.001], [0.029, 0.015, 0.002], [0.012, 0.027, 0.028]])
    np.testing.assert_allclose(
        hlc(sparse, np.array([1.0, -2.0, 0.5]), 1.0, box=box, periodic=False, levels=2, order="m"),
        numpy_forces(sparse, np.array([1.0, -2.0, 0.5]), 1.0, sparse[:, None] - sparse[None]), rtol=1e-12)


def test_hlc_background_correction_removes_the_spurious_cube_field():
    """The cell-centred cube of images carries the field of its mean density around the cell
    centre; the neutralising background removes it. Reference: the minimum-image direct sum,
    which has no such field. Measured (N = 1500, H = 2): 13 % RMS apart without, 2.2 % with."""
    rng = np.random.default_rng(8)
    box = 0.04
    positions = rng.uniform(0, box, (1500, 3))
    charges = np.ones(1500)
    minimum_image = np.asarray(forces.direct(positions, charges, 1.0, box=box, periodic=True))
    cube = hlc(positions, charges, 1.0, box=box, periodic=True, levels=2, order="exact", background=False)
    neutralised = hlc(positions, charges, 1.0, box=box, periodic=True, levels=2, order="exact", background=True)
    assert rel_rms(neutralised, minimum_image) < rel_rms(cube, minimum_image) / 3
    m = hlc(positions, charges, 1.0, box=box, periodic=True, levels=2, order="m", background=True)
    mq = hlc(positions, charges, 1.0, box=box, periodic=True, levels=2, order="m+q", background=True)
    assert rel_rms(mq, neutralised) < rel_rms(m, neutralised) < 0.1


def test_hlc_gradient_with_respect_to_strength_flows():
    from granjax.forces.hlc import compiled

    rng = np.random.default_rng(9)
    positions = jnp.asarray(rng.uniform(0, 0.02, (200, 3)))
    structure = HLC((0.02,) * 3, 1, True, capacity=40)
    energy = lambda k: 0.5 * jnp.sum(compiled(structure)(positions, jnp.ones(200), k)[1])
    np.testing.assert_allclose(jax.grad(energy)(2.0), energy(2.0) / 2.0, rtol=1e-12)


@pytest.mark.parametrize("near_field", ["cells", "sphere"])
def test_hlc_particle_at_the_box_origin_stays_finite(near_field):
    """Empty cell slots read a zero row at the origin: a particle within 1e-110 m of it must
    not meet them as 0 x inf, and its forces must be those of a particle 1e-12 m away."""
    rng = np.random.default_rng(5)
    positions = rng.uniform(0.05, 0.95, (300, 3))
    charges = rng.uniform(0.5, 1.5, 300)
    structure = HLC((1.0, 1.0, 1.0), 2, True, capacity=12, near_field=near_field)
    forces = []
    for offset in (1e-110, 1e-12):
        positions[0] = offset
        force, potential, overflow = structure(jnp.asarray(positions), jnp.asarray(charges), 1.0)
        assert not bool(overflow) and np.all(np.isfinite(force)) and np.all(np.isfinite(potential))
        forces.append(np.asarray(force))
    assert rel_rms(forces[0], forces[1]) < 1e-9


def test_hlc_rejects_bad_input():
    with pytest.raises(ValueError, match="lies outside the box"):
        hlc(np.array([[0.1, 0.1, 1.0]]), [1.0], 1.0, box=1.0, periodic=True)
    with pytest.raises(ValueError, match="charges has a non-finite entry"):
        hlc(np.array([[0.1, 0.1, 0.1]]), [float("inf")], 1.0, box=1.0, periodic=True)
    with pytest.raises(ValueError, match="order = 'q' is not allowed"):
        hlc(np.array([[0.1, 0.1, 0.1]]), [1.0], 1.0, box=1.0, periodic=True, order="q")
