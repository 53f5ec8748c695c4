"""Spreading an ensemble over devices: the member axis sharded with jax.sharding.

Every array of an ensemble (states, neighbour lists, parameters) has the member axis first;
placing that axis on a one-dimensional device mesh lets the same jitted step run each device's
members locally (XLA's SPMD partitioner inserts the one cross-member reduction, the shared
neighbour-list rebuild flag). On several hosts, start each process with
``jax.distributed.initialize()`` first: ``jax.devices()`` then lists every host's devices and the
same code shards across all of them.
"""

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def member_mesh(devices=None):
    """A 1-D mesh named "members" over ``devices`` (default: all of ``jax.devices()``)."""
    return Mesh(np.asarray(jax.devices() if devices is None else devices), ("members",))


def member_mesh_of(states):
    """The mesh an ensemble's members are spread over, or None when they sit on one device."""
    sharding = getattr(states.position, "sharding", None)
    if isinstance(sharding, NamedSharding) and sharding.mesh.devices.size > 1 and "members" in sharding.mesh.axis_names:
        return sharding.mesh
    return None


def spread_members(tree, members):
    """``tree`` with its member axis spread over all devices when ``members`` divides over them
    (several devices: see granjax's XLA flags), else unchanged."""
    devices = len(jax.devices())
    if devices > 1 and members % devices == 0:
        return shard_members(tree)
    return tree


def shard_members(tree, mesh=None):
    """Place every array leaf of ``tree`` with its leading (member) axis split over ``mesh``.

    Raises ValueError when the member count does not divide evenly over the devices.
    """
    mesh = member_mesh() if mesh is None else mesh
    devices = mesh.devices.size
    sharding = NamedSharding(mesh, PartitionSpec("members"))

    def place(leaf):
        if not hasattr(leaf, "shape") or leaf.ndim == 0:
            return leaf
        if leaf.shape[0] % devices:
            raise ValueError(f"shard_members: {leaf.shape[0]} ensemble members do not divide over {devices} devices; "
                             f"use a multiple of {devices} members")
        return jax.device_put(leaf, sharding)

    return jax.tree_util.tree_map(place, tree)


def member_by_member(fn, *trees):
    """``fn`` of one member mapped over the leading (member) axis of ``trees`` one member after
    another (``lax.map``). For the long-range terms: under ``vmap`` even one member's pair sum
    gains a batch axis and loses its vectorised reduction (direct sum at N = 5832: 78 ms a
    step vmapped, 34 ms mapped); a long-range term has nothing to gain from batching members."""
    return jax.lax.map(lambda args: fn(*args), trees)


__all__ = ["member_by_member", "member_mesh", "member_mesh_of", "shard_members", "spread_members"]
