"""Elastic equilibrium sweeps: one vmapped ensemble over interaction strength and temperature.

The thesis measures its many-body corrections in elastic simulations that relax to a constant
temperature T_g(inf) (sec 4.3.5, footnote 8). Here every member of one ensemble gets its own
strength k and initial temperature (and, over replicas, its own seed), all members step together
in one jitted program, and equilibration is checked rather than assumed: the production phase
starts only when the temperature of every member has stopped drifting.
"""

import logging
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from granjax import runner, theory
from granjax.analysis import observables
from granjax.dynamics.simulation import Progress, simulate
from granjax.forces.model import Parameters
from granjax.runtime.sharding import shard_members, spread_members

log = logging.getLogger(__name__)


@dataclass
class SweepResult:
    """Per-member results; arrays have the member axis first.

    Attributes:
      strength: [M] k; temperature_start: [M] initial T_g; replica: [M] replica index.
      records: the production :class:`~granjax.analysis.records.Records` (t = 0 where the NVE
        blocks began: later by the blocks dropped, see ``blocks_dropped``).
      equilibration_time: elastic time spent before production [s].
      final_states: the states at the end (for g(r) snapshots use ``snapshots``).
      snapshots: [S, M, N, 3] positions at the end of each production block.
      drift: [B, M] the equilibrium criterion's drift of every member after each equilibration
        block from the second on (relative temperature change, or pair-energy change over
        kinetic energy with ``thermalize``); production started when the last row fell below
        the tolerance, or, with ``strict=False``, after the last allowed block regardless.
      rate_trend: [M] the collision rate's trend over production, in standard errors
        (:func:`rate_trend`; NaN where the test was not asked for).
      blocks_dropped: NVE blocks run after equilibration and left out of production because the
        rate still moved there (``stationary_sigma``).
    """

    strength: np.ndarray
    temperature_start: np.ndarray
    replica: np.ndarray
    records: object
    equilibration_time: float
    final_states: object
    snapshots: np.ndarray
    drift: np.ndarray
    rate_trend: np.ndarray
    blocks_dropped: int = 0

    def equilibrated(self, tolerance):
        """[M] whether each member's last equilibration drift was below ``tolerance``."""
        return self.drift[-1] < tolerance if len(self.drift) else np.zeros(self.strength.shape, bool)


def sweep_members(strengths, temperatures, replicas):
    """The member grid: every (strength, temperature) pair, ``replicas`` times (outermost)."""
    strength, temperature = np.meshgrid(np.asarray(strengths, float), np.asarray(temperatures, float), indexing="ij")
    strength, temperature = strength.ravel(), temperature.ravel()
    return (np.tile(strength, replicas), np.tile(temperature, replicas),
            np.repeat(np.arange(replicas), strength.size))


def rate_trend(collisions):
    """[M] the collision rate's trend over a production window, in standard errors: the counts of
    its second half minus its first, C2 - C1, over sqrt(C1 + C2), from the cumulative counts
    ``collisions`` [M, R] of R records at equal intervals (each half spans (R - 1) // 2 of them;
    with R even the middle interval is left out). Under a stationary rate the two halves are
    independent Poisson counts of the same mean, so the trend is standard normal (0 where neither
    half counted a collision)."""
    collisions = np.asarray(collisions, float)
    middle = (collisions.shape[1] - 1) // 2
    first = collisions[:, middle] - collisions[:, 0]
    second = collisions[:, -1] - collisions[:, -1 - middle]
    return (second - first) / np.sqrt(np.maximum(first + second, 1.0))


def stationary_bound(members, false_alarm=0.01):
    """The largest abs(:func:`rate_trend`) of ``members`` stationary members that a family-wise
    ``false_alarm`` rate allows: the two-sided normal quantile at false_alarm / members
    (Bonferroni), 3.66 for 39 members at 1 %."""
    from scipy.stats import norm

    return float(norm.isf(false_alarm / (2.0 * members)))


def equilibrium_sweep(scene, strengths, temperatures=None, *, replicas=1, production_blocks=8,
                      block_time=None, drift_tolerance=0.02, min_equilibration_blocks=2,
                      max_equilibration_blocks=20, thermalize=False, thermostat=False, strict=True, shard=None,
                      stationary_sigma=None, max_dropped_blocks=20):
    """Run an elastic ensemble over ``strengths`` x ``temperatures`` x ``replicas`` members.

    Args:
      scene: particles, boundary, contact duration, long-range method and integration settings
        (its restitution is ignored: the sweep is elastic; its ensemble size is replaced).
      strengths: k values [m^3 kg^-1 s^-2] (k < 0 repels); temperatures: initial T_g values
        (default: the scene's).
      production_blocks: blocks of ``block_time`` recorded after equilibrium; block_time
        defaults to the scene's ``record_every * records_per_block`` steps.
      drift_tolerance: equilibrium is declared when, for every member, the mean temperature of
        the last block differs from the block before by less than this fraction, and at
        least ``min_equilibration_blocks`` blocks have run (the structure, g(r), relaxes in a
        few collision times even where the temperature does not move).
      thermalize: during equilibration rescale every member's velocities back to its initial
        temperature (momentum stays zero) after every record, and declare equilibrium when the
        block-mean pair energy of every member moves by less than ``drift_tolerance`` of its
        kinetic energy from one block to the next (what it would still release per block). A random
        start holds more pair energy than the equilibrium of a strong repulsion; released, it
        heats the gas in NVE so much that x = E/(m T_g(inf)) saturates (at nu = 0.152 a design
        x = 25 ends at x ~ 10); rescaling removes that heat, so T_g(inf) stays at the initial
        temperature and x at its design value. Production is NVE unless ``thermostat``.
      thermostat: rescale after every record in production too, for a long-range method that
        feeds energy into the gas (HLC heats a strongly repelling gas by ~8 % of T_g per
        collision time, ``benchmarks/elastic_heating.py``): the collisions are then counted at
        the design temperature rather than in a gas that heats without end.
      strict: raise if equilibrium is not reached within ``max_equilibration_blocks``; with
        False go on to production and leave the verdict per member to ``SweepResult.drift``.
      shard: spread the members over all devices (:func:`granjax.runtime.sharding.shard_members`); the
        member count must divide over them. None (default): spread them when it does
        (granjax makes every CPU core a device), keep them on one device otherwise.
      stationary_sigma: also require the collision rate itself to be stationary: production is
        the last ``production_blocks`` NVE blocks, and while some member's :func:`rate_trend`
        over them exceeds this many standard errors (e.g. :func:`stationary_bound`), the oldest
        block is dropped and one more is run, at most ``max_dropped_blocks`` times (then the
        trend is reported as it stands, or with ``strict`` an error is raised). A scalar, or one
        bound per member [M] in the member order of :func:`sweep_members` (``inf``: the member's
        trend is reported but does not hold production back, e.g. a gas that may cluster, whose
        rate never stops rising). None: production is the first ``production_blocks`` blocks
        after equilibration, untested.
    Raises:
      RuntimeError if ``strict`` and equilibrium is not reached within ``max_equilibration_blocks``
      (naming the member that drifts most).
    """
    temperatures = [scene.particles.temperature] if temperatures is None else temperatures
    strength, temperature, replica = sweep_members(strengths, temperatures, replicas)
    scene = scene.replace(contact={"restitution": 1.0})
    integrator, states, neighbors, params = prepare_ensemble(scene, strength, temperature, shard=shard)
    per_record = scene.integration.record_every
    records_per_block = scene.integration.records_per_block
    if block_time is not None:
        records_per_block = max(1, round(block_time / integrator.time_step / per_record))

    # the integrator as the last call left it: one whose long-range term grew after an overflow
    # is kept, or every later call would overflow and redo its first block again
    latest = [integrator]

    def advance(states, neighbors, records):
        keep = Progress(on_block=lambda states, neighbors, block_records, grown: latest.__setitem__(0, grown))
        return simulate(latest[0], states, neighbors, params, records=records, record_every=per_record,
                        records_per_block=records, progress=keep)

    def block(states, neighbors):
        return advance(states, neighbors, records_per_block)

    target = jnp.asarray(temperature, float)

    def rescaled(states):
        now = jax.vmap(observables.granular_temperature)(states.velocity, states.mass)
        return states.set(velocity=states.velocity * jnp.sqrt(target / now)[:, None, None])

    def rescaled_block(states, neighbors):
        # one record per call, each followed by the rescaling: the records see the gas before it
        records = []
        for _ in range(records_per_block):
            states, neighbors, rec = advance(states, neighbors, 1)
            states = rescaled(states)
            records.append(rec)
        return states, neighbors, _joined(records)

    previous, drifts = None, []
    for done in range(1, max_equilibration_blocks + 1):
        if thermalize:
            states, neighbors, rec = rescaled_block(states, neighbors)
            # at fixed T_g, equilibrium is when the pair energy stops drifting: what it would still
            # release per block is below drift_tolerance of the kinetic energy
            current, scale = rec["potential_energy"].mean(axis=1), rec["kinetic_energy"].mean(axis=1)
        else:
            states, neighbors, rec = block(states, neighbors)
            current, scale = rec["temperature"].mean(axis=1), None
        if previous is not None:
            drifts.append(np.abs(current - previous) / (scale if thermalize else previous))
            log.info("equilibration block %d: largest drift %.3g (member %d)", done, drifts[-1].max(), drifts[-1].argmax())
            if done >= min_equilibration_blocks and np.all(drifts[-1] < drift_tolerance):
                break
        previous = current
    else:
        if strict:
            worst = int(np.argmax(drifts[-1])) if drifts else 0
            detail = f" (member {worst}, strength {strength[worst]:.3g}: {drifts[-1][worst]:.1%})" if drifts else ""
            raise RuntimeError(
                f"equilibrium_sweep: {'pair energies' if thermalize else 'temperatures'} still drift by more than "
                f"{drift_tolerance:.0%} per block after {max_equilibration_blocks} blocks{detail}; raise "
                f"max_equilibration_blocks or block_time")
    equilibration_time = float(states.time[0])
    states = runner.reset_clocks(states)
    production = rescaled_block if thermostat else block
    blocks, snapshots, dropped = [], [], 0
    for _ in range(production_blocks):
        states, neighbors, rec = production(states, neighbors)
        blocks.append(rec)
        snapshots.append(np.asarray(states.position))
    trend = np.full(strength.shape, np.nan)
    bound = None if stationary_sigma is None else np.broadcast_to(np.asarray(stationary_sigma, float), strength.shape)
    while bound is not None:
        trend = rate_trend(_joined(blocks)["collisions"])
        excess = np.abs(trend) - bound
        if np.all(excess <= 0):
            break
        worst = int(np.argmax(excess))
        if dropped == max_dropped_blocks:
            if strict:
                raise RuntimeError(
                    f"equilibrium_sweep: the collision rate of member {worst} (strength {strength[worst]:.3g}) still "
                    f"moves by {trend[worst]:.2f} standard errors between the halves of production after "
                    f"{dropped} more blocks (allowed: {bound[worst]:g}); raise max_dropped_blocks")
            break
        log.info("production: rate trend %.2f sigma (member %d); one more block", trend[worst], worst)
        states, neighbors, rec = production(states, neighbors)
        blocks, snapshots, dropped = blocks[1:] + [rec], snapshots[1:] + [np.asarray(states.position)], dropped + 1
    return SweepResult(strength, temperature, replica, _joined(blocks), equilibration_time, states, np.stack(snapshots),
                       np.asarray(drifts).reshape(len(drifts), strength.size), trend, dropped)


def _joined(blocks):
    joined = blocks[0]
    for rec in blocks[1:]:
        joined = joined.concatenate(rec)
    return joined


def prepare_ensemble(scene, strength, temperature, *, shard=None):
    """Integrator, initial states, neighbour lists and parameters of one member per strength.

    Member k has strength ``strength[k]`` (k of eq 2.1), initial temperature ``temperature[k]``
    (velocities of the seed ``seed + k`` rescaled, so momentum stays zero and T_g exact) and the
    scene's contact law. The forces of the initial positions are filled in. ``shard``: as in
    :func:`equilibrium_sweep`.
    """
    strength = np.asarray(strength, float)
    scene = scene.replace(ensemble={"members": int(strength.size)})
    states = runner.initial_states(scene)
    scale = jnp.sqrt(jnp.asarray(temperature, float) / scene.particles.temperature)
    states = states.set(velocity=states.velocity * jnp.broadcast_to(scale, strength.shape)[:, None, None])
    integrator = runner.build(scene, states.position)
    params = Parameters(contact=runner.parameters(scene).contact, strength=jnp.asarray(strength))
    neighbors = integrator.allocate(states)
    if shard:
        states, neighbors, params = shard_members((states, neighbors, params))
    elif shard is None:
        states, neighbors, params = spread_members((states, neighbors, params), strength.size)
    return integrator, integrator.initialize(states, neighbors, params), neighbors, params


@dataclass
class CollisionRatio:
    """Measured f_E/f0_E per member with its Poisson error, against x = E/(m T_g)."""

    order_parameter: np.ndarray  #: x = E_b/(m T_g(inf)) per member
    ratio: np.ndarray  #: f_E / f0_E(T_g(inf)) (Enskog at the measured temperature)
    error: np.ndarray  #: one standard error, from the Poisson count sqrt(C)
    collisions: np.ndarray  #: collisions counted in production


def collision_ratio(scene, result):
    """f_E/f0_E of each member of a sweep (eq 4.23, right): counts over the production time.

    The temperature is the time average of T_g over production; ``x = E/(m T_g)`` uses the
    pair energy at contact of :func:`granjax.theory.contact_energy` with c = m.
    """
    p = scene.particles
    records = result.records
    duration = records.time[-1] - records.time[0]
    counted = records["collisions"][:, -1] - records["collisions"][:, 0]
    temperature = records["temperature"].mean(axis=1)
    frequency = 2.0 * counted / (p.number * duration)
    enskog = np.asarray(theory.enskog_frequency(scene.number_density, p.radius, temperature, scene.volume_fraction))
    energy = np.asarray(theory.contact_energy(result.strength, p.mass, p.radius))
    return CollisionRatio(energy / (p.mass * temperature), frequency / enskog,
                          frequency / enskog / np.sqrt(np.maximum(counted, 1)), counted)


__all__ = ["CollisionRatio", "SweepResult", "collision_ratio", "equilibrium_sweep", "prepare_ensemble", "rate_trend",
           "stationary_bound", "sweep_members"]
