"""Pair distribution g(r) and its contact value g(2a) against an ideal gas and eq 4.8."""

import numpy as np

import granjax
from granjax import theory
from granjax.analysis import observables
from granjax.studies import sweep


def test_ideal_gas_pair_distribution_is_one():
    """Uniform points: g = 1 in every bin within 4 Poisson standard errors of the bin's count."""
    points = np.random.default_rng(0).uniform(0.0, 2.0, (3, 1500, 3))
    edges = np.linspace(0.05, 0.8, 16)
    _, g = observables.pair_distribution(points, 2.0, edges, block=100)
    ideal = 3 * 0.5 * 1500 * 1499 * 4 / 3 * np.pi * np.diff(edges**3) / 8.0
    np.testing.assert_array_less(np.abs(np.asarray(g) - 1.0), 4.0 / np.sqrt(ideal))


def test_contact_value_of_an_elastic_gas_is_g0():
    """g(2a) at nu = 0.076 from equilibrated elastic MD near eq 4.8 (1.219) by both routes.

    N = 1000, contacts only, T_g set so that f0_E t_c = 0.03 (overlaps ~3 % of a radius); four
    replicas, eight records of 2000 steps after 5 blocks (~6 collisions per particle) of
    equilibration, 16 snapshots each, pooled. Measured over 14 single-member runs (seeds 5-11,
    two XLA flag settings): g(2a)/g0 - 1 = -0.9 % on average with a 2.2 % scatter from seed to
    seed, and the rate route -1.5 % (soft spheres meet a little less than hard ones); four
    replicas halve the scatter, so the snapshot route's bound is the mean offset plus 3 sigma
    (4.5 %); the rate route, with ~0.5 % Poisson error over four members, keeps 3 %.
    """
    nu, radius, contact_time = 0.076, 5e-4, 1e-3
    scene = granjax.Scene().replace(particles={"number": 1000, "volume_fraction": nu, "seed": 5},
                                    contact={"contact_time": contact_time},
                                    integration={"record_every": 1000, "records_per_block": 2})
    p = scene.particles
    unit = float(theory.enskog_frequency(p.number / p.box_side**3, radius, 1.0, nu))
    scene = scene.replace(particles={"temperature": (0.03 / contact_time / unit) ** 2})
    result = sweep.equilibrium_sweep(scene, [0.0], replicas=4, production_blocks=16, min_equilibration_blocks=5)
    g0 = float(theory.g0_contact(nu))
    value = float(observables.contact_value(result.snapshots, p.box_side, radius))
    assert abs(value / g0 - 1.0) < 0.045, value
    # eq 4.23's other route: the collision rate over Enskog's (its Poisson error is ~1 % a member)
    rate = sweep.collision_ratio(scene, result)
    assert abs(np.mean(rate.ratio) - 1.0) < 0.03, rate.ratio
