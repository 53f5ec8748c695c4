"""Elastic gas: total energy (kinetic + spring) and momentum are invariants of the dynamics."""

import numpy as np

import granjax

# N = 500 at nu = 0.076, r = 1. Velocity Verlet's energy error is bounded, O((w0 dt)^2) while
# contacts are open (2e-6 rms at z = 50, 5e-7 at z = 100, measured); the test takes z = 100,
# the top of the thesis's range, and fits the trend over 1e4 steps.
SCENE = granjax.demo_scene().replace(
    particles={"number": 500},
    contact={"restitution": 1.0},
    integration={"duration": 0.1, "equilibration": 0.0, "steps_per_contact": 100.0,
                 "record_every": 50, "records_per_block": 200},
)


def test_elastic_gas_conserves_energy_and_momentum():
    records = granjax.run(SCENE)
    assert int(records.step[-1]) == 10_000
    energy = records["kinetic_energy"][0] + records["elastic_energy"][0]
    relative = energy / energy[0] - 1.0
    trend = np.polyfit(records.time, relative, 1)[0] * records.time[-1]
    assert abs(trend) < 1e-6, trend
    assert np.max(np.abs(relative)) < 5e-6
    assert records["collisions"][0, -1] > 100  # the gas did collide
    # momentum: zero initially; round-off scale is eps * sum |m v|
    mass = SCENE.particles.mass
    scale = np.finfo(float).eps * SCENE.particles.number * mass * np.sqrt(3 * records["temperature"][0, 0])
    assert np.max(np.abs(records["momentum"][0])) < 100 * scale
