"""Elastic sweeps over the repulsion strength: the collision-rate correction against theory."""

import numpy as np
import pytest

import granjax
from granjax import sweep, theory


def test_sweep_member_grid():
    strength, temperature, replica = sweep.sweep_members([1.0, 2.0], [5.0, 6.0, 7.0], 2)
    assert strength.shape == temperature.shape == replica.shape == (12,)
    assert list(zip(strength[:3], temperature[:3])) == [(1.0, 5.0), (1.0, 6.0), (1.0, 7.0)]
    assert list(replica) == [0] * 6 + [1] * 6


@pytest.fixture(scope="module")
def dilute_sweep():
    """N = 216, nu = 0.010, repulsion x = E_b/(m T_g) in {0, 0.8, 1.6}, elastic, direct minimum image.

    T_g is set so that f0_E t_c = 0.015 (contacts last 1.5 % of a free flight, overlaps stay near
    10 % of a radius): collisions stay binary and the run stays short. ~250-600 collisions per member.
    """
    nu, radius, contact_time = 0.010, 5e-4, 1e-3
    scene = granjax.Scene().replace(
        particles={"number": 216, "volume_fraction": nu, "radius": radius, "seed": 3},
        contact={"contact_time": contact_time},
        long_range={"method": "direct", "strength": -1e-30},
        integration={"record_every": 200, "records_per_block": 25})
    p = scene.particles
    unit_frequency = float(theory.enskog_frequency(p.number / p.box_side**3, radius, 1.0, nu))
    temperature = (0.015 / contact_time / unit_frequency) ** 2
    scene = scene.replace(particles={"temperature": temperature})
    x = np.array([0.0, 0.8, 1.6])
    result = sweep.equilibrium_sweep(scene, -2.0 * radius * x * temperature / p.mass, production_blocks=4)
    return scene, sweep.collision_ratio(scene, result)


def test_collision_ratio_follows_the_screened_barrier(dilute_sweep):
    """f_E/f0_E against two-particle theory (A.18) and the Debye-Hueckel screened barrier.

    Tolerance: 2.5 standard errors of the Poisson count (sqrt(C)/C, 4-7 %). At nu = 0.010 the
    Debye length is 3-4 radii for x ~ 1, so screening lowers the effective barrier by 30-40 %: the
    two-particle factor exp(-x) must fail at x = 1.6 and the screened factor must hold; the
    effective alpha = -ln(f/f0)/x lands in the thesis's range for this density (Table 4.2: Fit 3
    0.66, Fit 4 delta 0.736, Fit 1 0.77) within the same errors.
    """
    scene, measured = dilute_sweep
    relative = measured.error / measured.ratio
    x = measured.order_parameter
    assert abs(np.log(measured.ratio[0])) < 2.5 * relative[0]  # no long range: Enskog (eq 4.12)
    screened = np.asarray(theory.screened_correction(x, scene.particles.volume_fraction))
    np.testing.assert_array_less(np.abs(np.log(measured.ratio / screened)), 2.5 * relative)
    two_particle = np.log(measured.ratio[2]) + x[2]
    assert two_particle > 3.0 * relative[2], (measured.ratio, np.exp(-x))
    alpha = -np.log(measured.ratio[2]) / x[2]
    assert 0.66 - 2.5 * relative[2] / x[2] < alpha < 0.77 + 2.5 * relative[2] / x[2], alpha
