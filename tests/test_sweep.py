"""Elastic sweeps over the repulsion strength: the collision-rate correction against theory."""

import numpy as np
import pytest

import granjax
from granjax import theory
from granjax.studies import sweep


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


# both users of the expensive fixture run on one xdist worker (--dist loadgroup)
@pytest.mark.xdist_group("dilute_sweep")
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


def _metropolis_contact_ratio(nu, x, number, sweeps, seed=1):
    """g(2a)/g0(2a) from a Metropolis chain of hard spheres with the 1/r barrier x (thermal energy 1)."""
    import jax
    import jax.numpy as jnp

    from granjax import initial
    from granjax.analysis import observables
    from granjax.boundary import Boundary
    from granjax.studies import montecarlo

    radius = 5e-4
    side = (number * 4 / 3 * np.pi * radius**3 / nu) ** (1 / 3)
    start = initial.random_gas(jax.random.PRNGKey(seed), jnp.full((number,), radius), Boundary("periodic", (side,) * 3))
    chain = jax.jit(lambda key, x0: montecarlo.metropolis(
        key, x0, side, radius, strength=-2 * radius * x, charge=jnp.ones(number), thermal_energy=1.0,
        sweeps=sweeps, record_every=10, step=radius))
    snapshots, acceptance = chain(jax.random.PRNGKey(seed + 1), start)
    assert 0.3 < float(acceptance) < 1.0
    kept = snapshots[snapshots.shape[0] // 5:]  # the first fifth relaxes the random start
    return float(observables.contact_value(kept, side, radius)) / float(theory.g0_contact(nu))


def test_metropolis_hard_spheres_give_g0():
    """Hard spheres at nu = 0.076 (N = 500, 2000 sweeps): g(2a) within 3 % of eq 4.8's 1.219."""
    assert abs(_metropolis_contact_ratio(0.076, 0.0, 500, 2000) - 1.0) < 0.03


@pytest.mark.xdist_group("dilute_sweep")
def test_metropolis_agrees_with_molecular_dynamics(dilute_sweep):
    """The same nu = 0.010 gas at the x the MD sweep reached: MC g(2a)/g0 against MD f/f0 (eq 4.23).

    Errors: MD the Poisson count; MC ~4.5 % (about 2000 pairs in the fit range over 320 snapshots,
    intercept error ~2/sqrt(pairs)). Tolerance 3 combined standard errors; the two-particle value
    exp(-x) lies far outside it.
    """
    _, measured = dilute_sweep
    x = float(measured.order_parameter[2])
    mc = _metropolis_contact_ratio(0.010, x, 216, 4000)
    md, md_error = measured.ratio[2], measured.error[2]
    tolerance = 3.0 * np.hypot(md_error, 0.045 * mc)
    assert abs(mc - md) < tolerance, (mc, md, tolerance)
    assert mc - np.exp(-x) > tolerance


def test_thermalized_equilibration_holds_the_design_order_parameter():
    """A strong repulsion from a random start: NVE equilibration heats, thermalized does not.

    N = 125, nu = 0.152, design x = 6 at the initial temperature. The random start holds pair
    energy the repelling gas releases as it orders: in NVE the temperature rises by ~25 % (so x
    falls by as much); with ``thermalize`` the released energy is taken out during equilibration
    and the NVE production that follows stays at the initial temperature. Tolerance 8 %: the
    equilibrium criterion allows a residual release of 5 % of the kinetic energy per block, and
    the production-mean temperature of 125 particles fluctuates by ~2 % (sqrt(2/3N) = 7 % per
    record, over ~10 independent records).
    """
    scene = _dense_repelling_gas(125, records_per_block=10)
    p = scene.particles
    strength = [-2.0 * p.radius * 6.0 * p.temperature / p.mass]
    runs = {thermalize: sweep.equilibrium_sweep(scene, strength, production_blocks=1, thermalize=thermalize,
                                               drift_tolerance=0.05, max_equilibration_blocks=16)
            for thermalize in (False, True)}
    heated, held = (float(runs[t].records["temperature"].mean()) / p.temperature for t in (False, True))
    assert heated > 1.15, heated
    assert abs(held - 1.0) < 0.08, held
    # the criterion's history: the last equilibration block passed it, the first (the release) did not
    drift = runs[True].drift
    assert drift.shape[1] == 1 and runs[True].equilibrated(0.05).all() and drift[0, 0] > 0.05, drift


def test_production_window_moves_on_until_the_rate_is_stationary():
    """The stationarity loop (the rate trend itself is checked against Haff's law in
    test_haff.py): asked for a bound no rate can meet (0 standard errors), the sweep drops the
    oldest block and runs another, ``max_dropped_blocks`` times, keeping a window of
    ``production_blocks`` whose records start that many blocks later; ``strict`` refuses such a
    window with the member named; an infinite bound drops nothing, and a bound per member holds
    production back only for the members whose bound their trend exceeds."""
    scene = _dense_repelling_gas(216, records_per_block=5)
    p = scene.particles
    strength = [-2.0 * p.radius * x * p.temperature / p.mass for x in (2.0, 1.0)]
    run = lambda sigma, strict=False: sweep.equilibrium_sweep(
        scene, strength, production_blocks=2, drift_tolerance=1.0, max_equilibration_blocks=2, strict=strict,
        stationary_sigma=sigma, max_dropped_blocks=2)
    kept = run(np.inf)
    assert kept.blocks_dropped == 0 and np.isfinite(kept.rate_trend).all()
    moved = run([np.inf, 0.0])
    assert moved.blocks_dropped == 2 and moved.snapshots.shape[0] == 2
    assert moved.records["collisions"].shape == kept.records["collisions"].shape
    np.testing.assert_allclose(moved.records.time - kept.records.time, 2 * 5 * 200 * scene.time_step, rtol=1e-9)
    with pytest.raises(RuntimeError, match="member 1 .*2 more blocks.*allowed: 0"):
        run([np.inf, 0.0], strict=True)


def _dense_repelling_gas(number, records_per_block):
    """N spheres at nu = 0.152 with a direct-sum repulsion (strength set per member) kicked every 10
    steps, at the sweeps' f0_E t_c = 0.015."""
    nu, radius = 0.152, 5e-4
    scene = granjax.Scene().replace(
        particles={"number": number, "volume_fraction": nu, "radius": radius, "seed": 5},
        contact={"contact_time": 1e-3},
        long_range={"method": "direct", "strength": -1e-30, "every": 10},
        integration={"record_every": 200, "records_per_block": records_per_block})
    p = scene.particles
    temperature = (0.015 / 1e-3 / float(theory.enskog_frequency(p.number / p.box_side**3, radius, 1.0, nu))) ** 2
    return scene.replace(particles={"temperature": temperature})


def test_thermostatted_production_holds_a_gas_that_hlc_heats():
    """HLC feeds energy into a strongly repelling gas (benchmarks/elastic_heating.py); with
    ``thermostat`` the production is rescaled like the thermalized equilibration and stays at the
    design temperature. N = 125, nu = 0.152, x = 9, HLC monopoles at H = 1 (the only level whose
    cells hold a sphere here), after the same thermalized equilibration: over four production
    blocks (~2.4 Enskog times) the NVE gas's last-block mean temperature rises by more than 10 %
    (measured: 22 %), the rescaled one's stays within 5 % (2.1 %; each record is taken one record
    interval after a rescaling, and a block-mean of 125 particles fluctuates by ~2 %, as in the
    test above)."""
    scene = _dense_repelling_gas(125, records_per_block=10).replace(
        long_range={"method": "hlc", "levels": 1, "order": "m", "strength": -1e-30, "every": 10})
    p = scene.particles
    strength = [-2.0 * p.radius * 9.0 * p.temperature / p.mass]
    runs = {thermostat: sweep.equilibrium_sweep(scene, strength, production_blocks=4, thermalize=True,
                                                thermostat=thermostat, drift_tolerance=0.05,
                                                max_equilibration_blocks=8, strict=False)
            for thermostat in (False, True)}
    heated, held = (float(runs[t].records["temperature"][:, -10:].mean()) / p.temperature for t in (False, True))
    assert heated > 1.10, heated
    assert abs(held - 1.0) < 0.05, held
