"""The block loop: blocks of jitted steps, overflow recovery, the energy watchdog, finiteness checks.

The loop is the one jax-md documents for neighbour lists: a block of steps runs inside jit
(``lax.scan`` over records, ``fori_loop`` over the steps between records); after the block
the host looks at the overflow flag and, if any list ran out of room, reallocates it larger
from the block's *starting* state and runs the block again, so the result is as if the
capacity had always been enough. Non-finite states stop the run with the member and step.
"""

import dataclasses as dataclasses_std
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import PartitionSpec

from granjax.analysis.records import Records, observe
from granjax.dynamics.timestep import EnergyRunaway
from granjax.runtime import compiler
from granjax.runtime.sharding import member_mesh_of


@lru_cache(maxsize=32)
def _block_fn(integrator, record_every, records, mesh=None):
    """Jitted block of ``records`` records, ``record_every`` steps apart.

    With a ``mesh`` (members spread over devices, :func:`granjax.runtime.sharding.shard_members`) each
    device steps its own members as one local ensemble (``shard_map``): every gather and
    scatter stays on its device and only the record times are shared. Each device then takes
    its own rebuild decisions, which changes no force (a list holds every pair in reach)."""

    # a contact-only step is cheap enough for the loop's own cost per iteration to show (~25 %
    # of a step at N = 200, ~20 % at N = 1000, measured); four steps per iteration hide most of
    # it, at four times the compile time, which long-range terms would make costly. Under
    # shard_map the unrolled body ran ~15 % slower (measured), so spread ensembles keep one.
    forces = integrator.force_fn
    unroll = 4 if forces.long_range is None and forces.central is None and mesh is None else 1

    def one_record(carry, _):
        states, neighbors, params = carry
        states, neighbors = jax.lax.fori_loop(
            0, record_every, lambda _, c: integrator.step(c[0], c[1], params), (states, neighbors), unroll=unroll
        )
        return (states, neighbors, params), (jax.vmap(observe)(states), states.time[0], states.step[0])

    def block(states, neighbors, params):
        (states, neighbors, _), recorded = jax.lax.scan(one_record, (states, neighbors, params), None, length=records)
        return states, neighbors, recorded

    if mesh is None:
        return compiler.jit(block)
    members, shared = PartitionSpec("members"), PartitionSpec()
    return compiler.jit(jax.shard_map(block, mesh=mesh, in_specs=(members, members, members),
                                 out_specs=(members, members, (PartitionSpec(None, "members"), shared, shared)),
                                 check_vma=False))


@dataclass(frozen=True)
class EnergyWatchdog:
    """Stops a run whose total energy rises above its running minimum (thesis Fig 5.4).

    Contacts only dissipate and the long-range and central forces are conservative, so the total
    energy E_kin + E_pot + E_ext + elastic can only fall, up to the integrator's bounded O(dt^2)
    wobble. An under-resolved close encounter instead *creates* energy. The watchdog looks at
    every record of a block before it is accepted (and written) and raises
    :class:`EnergyRunaway` when the total has risen by more than ``max_gain`` times the initial
    kinetic energy above the lowest value seen so far.
    """

    max_gain: float = 0.01

    @staticmethod
    def total(values):
        """Total energy [J] from recorded values (arrays [M, T])."""
        return values["kinetic_energy"] + values["potential_energy"] + values["external_energy"] + values["elastic_energy"]

    def check(self, floor, scale, records):
        """New running minimum [M]; raises if a record of ``records`` exceeds ``floor + max_gain scale``."""
        total = self.total(records.values)
        running = np.minimum.accumulate(np.concatenate([floor[:, None], total], axis=1), axis=1)[:, :-1]
        gain = (total - running) / scale[:, None]
        if np.any(gain > self.max_gain):
            member, index = np.unravel_index(int(np.argmax(gain > self.max_gain)), gain.shape)
            raise EnergyRunaway(
                f"energy watchdog: the total energy of member {member} rose by {gain[member, index]:.3g} x its initial "
                f"kinetic energy (allowed {self.max_gain:g}) by step {int(records.step[index])} "
                f"(t = {records.time[index]:.6g} s): an encounter is under-resolved and the run would only produce "
                "garbage from here on; nothing of this block was kept. Check granjax.advise_time_step with the "
                "central body and self-gravity (eq 5.9, thesis Fig 5.4)"
            )
        return np.minimum(floor, np.min(total, axis=1))


@dataclass
class Progress:
    """Callbacks a driver passes to :func:`simulate` (all optional)."""

    on_block: Callable | None = None
    bar: object | None = field(default=None, repr=False)


def simulate(integrator, states, neighbors, params, *, records, record_every, records_per_block, progress=None,
             watchdog=None):
    """Run ``records * record_every`` steps of an ensemble; returns (states, neighbors, Records).

    ``progress.on_block(states, neighbors, block_records, integrator)`` is called after each accepted block
    (the place to write output and checkpoints). A block whose neighbour lists or long-range
    cells overflowed is redone with larger capacities. An :class:`EnergyWatchdog` checks every
    block before it is accepted.
    """
    every = integrator.force_fn.multiple_time_step
    if record_every % every or int(states.step[0]) % every:
        raise ValueError(
            f"record_every = {record_every} and the starting step {int(states.step[0])} must be multiples of "
            f"long_range_every = {every}: records and checkpoints are taken where the velocities are synchronous")
    progress = progress or Progress()
    while bool(jnp.any(states.overflow)):  # the forces we start from were computed without room
        integrator = dataclasses_std.replace(integrator, force_fn=integrator.force_fn.grown())
        neighbors = neighbors.set(long_range=None)
        states = integrator.initialize(states.set(overflow=jnp.zeros_like(states.overflow)), neighbors, params)
    if neighbors.long_range is None:
        neighbors = neighbors.set(long_range=integrator.force_fn.long_range_states(states.position))
    if watchdog is not None:
        start = Records.from_states(states).values
        floor, scale = watchdog.total(start)[:, 0], start["kinetic_energy"][:, 0]
    collected = None
    done = 0
    while done < records:
        count = min(records_per_block, records - done)
        block = _block_fn(integrator, record_every, count, member_mesh_of(states))
        new_states, new_neighbors, (values, time, step) = block(states, neighbors, params)
        redo = regrown(integrator, states, neighbors, new_states, new_neighbors)
        if redo is not None:
            integrator, neighbors = redo
            continue
        block_records = Records(
            np.asarray(time), np.asarray(step),
            {k: np.swapaxes(np.asarray(v), 0, 1) for k, v in values.items()}, int(states.position.shape[1]),
        )
        if watchdog is not None:
            floor = watchdog.check(floor, scale, block_records)
        check_finite(new_states)
        states, neighbors = new_states, new_neighbors
        collected = block_records if collected is None else collected.concatenate(block_records)
        done += count
        if progress.on_block is not None:
            progress.on_block(states, neighbors, block_records, integrator)
        if progress.bar is not None:
            progress.bar.update(count * record_every)
            progress.bar.set_postfix(T_g=f"{float(np.mean(block_records['temperature'][:, -1])):.3e}")
    return states, neighbors, collected


def regrown(integrator, states, neighbors, new_states, new_neighbors):
    """(integrator, neighbors) to redo a block from ``states`` and ``neighbors`` with more room
    where the block (ending at ``new_states``, ``new_neighbors``) ran out of it: the contact
    lists, or the long-range term's cells and pair lists; None when nothing overflowed."""
    if integrator.search.overflowed(new_neighbors):
        grown = integrator.search.grown(new_neighbors, states.position, states.radius)
        return integrator, grown.set(long_range=neighbors.long_range)
    if bool(jnp.any(new_states.overflow)):
        # a cell or a long-range pair list ran out of room: more of both, from the block's start
        integrator = dataclasses_std.replace(integrator, force_fn=integrator.force_fn.grown())
        return integrator, neighbors.set(long_range=integrator.force_fn.long_range_states(states.position,
                                                                                   new_neighbors.long_range))
    return None


def check_finite(states):
    """Raise FloatingPointError naming the first member with a non-finite position or velocity."""
    bad = ~(jnp.all(jnp.isfinite(states.position), axis=(1, 2)) & jnp.all(jnp.isfinite(states.velocity), axis=(1, 2)))
    if bool(jnp.any(bad)):
        member = int(np.argmax(np.asarray(bad)))
        raise FloatingPointError(
            f"non-finite position or velocity in ensemble member {member} by step {int(states.step[member])} "
            f"(t = {float(states.time[member]):.6g} s); the time step is too large for the forces acting "
            "(check granjax.advise_time_step) or the input was not finite"
        )
