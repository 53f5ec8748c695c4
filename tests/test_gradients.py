"""Gradients through the simulator: d g(2a)/d k through a short run against finite differences (SPEC sec 7)."""

import jax
import jax.numpy as jnp
import numpy as np

import granjax
from granjax import runner
from granjax.analysis.observables import smooth_contact_value


def test_contact_value_gradient_through_a_simulation_matches_finite_differences():
    """64 grains at nu = 0.076 with minimum-image repulsion, 300 steps (a few collisions happen):
    reverse-mode jax.grad of the smooth contact value after the run with respect to k, against
    forward mode (the same derivative, to rounding) and a central difference. The difference needs
    a relative step of 1e-2: the run changes g by only ~5e-9 per unit ln k, so smaller steps drown
    in rounding (measured: 1.4e-4 off at 1e-2, 1.3e-3 at 1e-3, 1e-2 at 1e-4); its truncation error
    at 1e-2 is O(h^2) ~ 1e-4."""
    scene = granjax.demo_scene().replace(
        particles={"number": 64, "seed": 3, "temperature": 1e-4},
        long_range={"method": "direct", "strength": -1e-6},
        integration={"equilibration": 0.0})
    p = scene.particles
    states = runner.initial_states(scene)
    integrator = runner.build(scene, states.position)
    neighbors = integrator.search.allocate_ensemble(states.position, states.radius, extra_capacity=8)
    base = runner.parameters(scene)

    @jax.jit
    def after_run(strength):
        params = base.set(strength=jnp.full((1,), strength))
        start = integrator.initialize(states, neighbors, params)
        final, lists = jax.lax.fori_loop(0, 300, lambda _, c: integrator.step(c[0], c[1], params), (start, neighbors))
        return smooth_contact_value(final.position[0], p.box_side, p.radius, width=0.2), final.collisions[0], lists

    k = -1e-6
    value, collisions, lists = after_run(k)
    assert not integrator.search.overflowed(lists)
    assert int(collisions) > 0  # the run did pass through contacts
    gradient = float(jax.grad(lambda s: after_run(s)[0])(k))
    forward = float(jax.jvp(lambda s: after_run(s)[0], (k,), (1.0,))[1])
    step = 1e-2 * abs(k)
    difference = float((after_run(k + step)[0] - after_run(k - step)[0]) / (2 * step))
    assert np.isfinite(gradient) and abs(gradient) > 0
    assert abs(forward / gradient - 1.0) < 1e-10
    assert abs(gradient / difference - 1.0) < 1e-3
