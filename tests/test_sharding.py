"""The member axis sharded over two forced CPU devices gives the same numbers as one device."""

import jax
import numpy as np
import pytest

import granjax
from granjax import sharding, sweep


def test_sharded_sweep_equals_unsharded():
    assert len(jax.devices()) == 2  # conftest forces two host devices
    scene = granjax.Scene().replace(
        particles={"number": 64, "volume_fraction": 0.05, "temperature": 0.05, "seed": 1},
        long_range={"method": "direct", "strength": -1e-30},
        integration={"record_every": 50, "records_per_block": 4})
    strengths = [-1e-9, -4e-9]
    args = dict(replicas=1, production_blocks=2, min_equilibration_blocks=1, drift_tolerance=1.0)
    plain = sweep.equilibrium_sweep(scene, strengths, shard=False, **args)
    sharded = sweep.equilibrium_sweep(scene, strengths, shard=True, **args)
    assert len(plain.final_states.position.sharding.device_set) == 1
    assert len(sharded.final_states.position.sharding.device_set) == 2
    # XLA may reassociate a member's sums differently in the one- and two-member programs (fast
    # math, docs/methods/long_range_performance.md): last-bit differences, grown through the collisions to 7e-13 in
    # the positions (measured); a sharding error would show at the size of the forces
    for name in ("kinetic_energy", "potential_energy", "collisions"):
        np.testing.assert_allclose(sharded.records[name], plain.records[name], rtol=1e-10, atol=0)
    np.testing.assert_allclose(sharded.final_states.position, plain.final_states.position, rtol=1e-10)
    assert np.any(plain.records["collisions"][:, -1] > 0)  # the comparison covers contacts too


def test_uneven_member_count_is_refused():
    with pytest.raises(ValueError, match="3 ensemble members do not divide over 2 devices"):
        sharding.shard_members(np.zeros((3, 4)))
