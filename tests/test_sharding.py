"""The member axis sharded over two forced CPU devices gives the same numbers as one device."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from granjax.runtime import sharding

SHARDED_SWEEP = """
import json, sys
import jax
jax.config.update("jax_num_cpu_devices", 2)
import granjax
import numpy as np
from granjax.studies import sweep
scene = granjax.Scene().replace(
    particles={"number": 64, "volume_fraction": 0.05, "temperature": 0.05, "seed": 1},
    long_range={"method": "direct", "strength": -1e-30},
    integration={"record_every": 50, "records_per_block": 4})
args = dict(replicas=1, production_blocks=2, min_equilibration_blocks=1, drift_tolerance=1.0)
out = {"devices": len(jax.devices())}
for shard in (False, True):
    result = sweep.equilibrium_sweep(scene, [-1e-9, -4e-9], shard=shard, **args)
    out[str(shard)] = {"devices_used": len(result.final_states.position.sharding.device_set),
                       "position": np.asarray(result.final_states.position).tolist(),
                       **{k: np.asarray(result.records[k]).tolist()
                          for k in ("kinetic_energy", "potential_energy", "collisions")}}
print(json.dumps(out))
"""


def test_sharded_sweep_equals_unsharded():
    """In its own interpreter, as a user's script that asked for two CPU devices."""
    env = {**os.environ, "JAX_ENABLE_X64": "True"}
    done = subprocess.run([sys.executable, "-c", SHARDED_SWEEP], capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["devices"] == 2
    plain, sharded = out["False"], out["True"]
    assert plain["devices_used"] == 1 and sharded["devices_used"] == 2
    # the one- and two-member programs may add a member's sums in different orders (granjax's
    # fast math, granjax.runtime.compiler): last-bit differences, grown through the collisions to
    # ~1e-14 of the coordinates' scale (measured); a sharding error would show at the size of the
    # forces. A coordinate's rounding is relative to the box it wraps in, not to its own value
    # (one near the origin is as uncertain as one near the far wall), so positions are compared
    # on the box's scale
    for name in ("kinetic_energy", "potential_energy", "collisions"):
        np.testing.assert_allclose(sharded[name], plain[name], rtol=1e-13, atol=0)
    scale = np.max(np.abs(plain["position"]))
    np.testing.assert_allclose(sharded["position"], plain["position"], rtol=0, atol=1e-13 * scale)
    assert np.any(np.asarray(plain["collisions"])[:, -1] > 0)  # the comparison covers contacts too


def test_uneven_member_count_is_refused():
    with pytest.raises(ValueError, match="3 ensemble members do not divide over 2 devices"):
        sharding.shard_members(np.zeros((3, 4)))
