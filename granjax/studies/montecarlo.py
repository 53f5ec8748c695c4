"""Metropolis sampling of equilibrium configurations: g(2a) without molecular dynamics (SPEC sec 7).

The elastic sweeps of secs 4.3.5 and 4.4.4 only need equilibrium configurations of hard spheres
with the 1/r pair potential, at the thermal energy m T_g. A Metropolis chain samples exactly that
distribution, with no contact time to resolve: its cost per sweep is N single-particle moves of O(N)
each. Chains are vmapped, one per (strength, temperature) point, like the MD ensembles.
"""

import jax
import jax.numpy as jnp


def _pair_energy(delta, strength, charge_i, charges, radius, box):
    delta = delta - box * jnp.round(delta / box)  # minimum image
    distance = jnp.sqrt(jnp.sum(delta**2, axis=-1))
    overlap = distance < 2.0 * radius
    safe = jnp.where(distance > 0, distance, 1.0)
    return jnp.where(distance > 0, -strength * charge_i * charges / safe, 0.0), overlap & (distance > 0)


def metropolis(key, positions, box, radius, *, strength, charge, thermal_energy, sweeps, record_every, step):
    """Run one Metropolis chain of hard spheres with the minimum-image 1/r pair potential.

    Args:
      key: PRNG key; positions: [N, 3] a non-overlapping start in the periodic box (edges ``box``).
      radius: a [m] (equal spheres); strength: k of eq 2.1 (k < 0 repels); charge: [N] c_i;
      thermal_energy: m T_g [J] (the Boltzmann weight is exp(-U/(m T_g))).
      sweeps: N-move sweeps in total; record_every: sweeps between snapshots; step: maximal
        displacement per move and axis [m].
    Returns:
      (snapshots [sweeps // record_every, N, 3], acceptance fraction).
    """
    positions = jnp.asarray(positions, float)
    number = positions.shape[0]
    box = jnp.broadcast_to(jnp.asarray(box, float), (3,))
    charge = jnp.asarray(charge, float)

    def move(i, carry):
        x, key, accepted = carry
        key, propose, draw = jax.random.split(key, 3)
        particle = i % number
        old = x[particle]
        new = jnp.mod(old + step * jax.random.uniform(propose, (3,), minval=-1.0, maxval=1.0), box)
        others = jnp.arange(number) != particle
        before, _ = _pair_energy(x - old, strength, charge[particle], charge, radius, box)
        after, overlap = _pair_energy(x - new, strength, charge[particle], charge, radius, box)
        change = jnp.sum(jnp.where(others, after - before, 0.0))
        hard = jnp.any(overlap & others)
        accept = (~hard) & (jax.random.uniform(draw) < jnp.exp(-change / thermal_energy))
        x = jnp.where(accept, x.at[particle].set(new), x)
        return x, key, accepted + accept

    def record(carry, _):
        carry = jax.lax.fori_loop(0, record_every * number, move, carry)
        return carry, carry[0]

    (_, _, accepted), snapshots = jax.lax.scan(record, (positions, key, 0), None, length=sweeps // record_every)
    return snapshots, accepted / (number * record_every * (sweeps // record_every))


__all__ = ["metropolis"]
