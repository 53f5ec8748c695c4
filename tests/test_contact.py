"""Two-sphere collisions through the real integrator, against the law's analytic solution."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from granjax.boundary import Boundary
from granjax.contact import SpringDashpot
from granjax.contact.neighbors import ContactSearch
from granjax.dynamics.integrator import VelocityVerlet
from granjax.forces.model import ForceModel, Parameters
from granjax.state import ParticleState

RADIUS = 5e-4
MASS = 1.0472e-6
CONTACT_TIME = 1e-3
SPEED = 0.01  # each sphere, towards the other


def head_on(restitution, steps_per_contact, phase, law=None):
    """Run a head-on collision; returns (restitution, contact duration, min force, per-step arrays)."""
    dt = CONTACT_TIME / steps_per_contact
    law = law or SpringDashpot.from_restitution(restitution, CONTACT_TIME)
    boundary = Boundary("open", (0.01,) * 3)
    search = ContactSearch(boundary, cutoff=2 * RADIUS, skin=RADIUS, brute_force=True)
    integrator = VelocityVerlet(boundary, search, ForceModel(boundary), dt)
    gap = 2 * SPEED * dt * (2.0 + phase)  # onset falls at a chosen fraction of a step
    x = 0.005 + 0.5 * (2 * RADIUS + gap)
    position = jnp.array([[x, 0.005, 0.005], [0.01 - x, 0.005, 0.005]])
    velocity = jnp.array([[-SPEED, 0.0, 0.0], [SPEED, 0.0, 0.0]])
    states = jax.tree_util.tree_map(lambda a: a[None], ParticleState.create(position, velocity, RADIUS, MASS))
    neighbors = search.allocate_ensemble(states.position, states.radius)
    params = jax.tree_util.tree_map(lambda a: a[None], Parameters(contact=law, strength=jnp.zeros(())))
    states = integrator.initialize(states, neighbors, params)
    steps = int(4 * steps_per_contact)

    def body(carry, _):
        s, n = integrator.step(*carry, params)
        return (s, n), (s.position[0, 0, 0] - s.position[0, 1, 0], s.velocity[0, 0, 0] - s.velocity[0, 1, 0], s.force[0, 0, 0])

    _, (separation, rel_velocity, force) = jax.lax.scan(body, (states, neighbors), None, length=steps)
    separation, rel_velocity, force = map(np.asarray, (separation, rel_velocity, force))
    measured = rel_velocity[-1] / (2 * SPEED)
    return measured, contact_duration(separation, rel_velocity, force, law, dt), force.min()


def contact_duration(separation, rel_velocity, force, law, dt):
    """Time with non-zero force, onset and release interpolated within their steps."""
    overlap = 2 * RADIUS - separation
    acting = np.flatnonzero(force > 0)
    first, last = acting[0], acting[-1]
    # onset: the overlap crosses zero, linearly between the two samples around it
    onset = (first - 1) + (-overlap[first - 1]) / (overlap[first] - overlap[first - 1])
    # release: the unclamped force k d + gamma d' crosses zero
    m_red = MASS / 2
    free = law.stiffness(m_red) * overlap + law.damping(m_red) * (-rel_velocity)
    free = np.asarray(free)
    release = last + free[last] / (free[last] - free[last + 1])
    return (release - onset) * dt


@pytest.mark.parametrize("restitution", [0.1, 0.5, 0.85, 1.0])
def test_head_on_restitution_and_duration(restitution):
    for phase in (0.0, 0.3, 0.7):
        measured, duration, min_force = head_on(restitution, 50, phase)
        assert abs(measured / restitution - 1) < 5e-3, (phase, measured)
        assert abs(duration / CONTACT_TIME - 1) < 2e-2, (phase, duration)
        assert min_force >= 0.0  # the force on the right-hand sphere pushes it right or vanishes: never attractive


def test_restitution_error_converges_at_second_order():
    z = np.array([25.0, 50.0, 100.0, 200.0])
    errors = np.array([abs(head_on(0.5, zi, 0.3)[0] / 0.5 - 1) for zi in z])
    slope = np.polyfit(np.log(z), np.log(errors), 1)[0]
    assert -2.4 < slope < -1.6, (errors, slope)


def test_clamped_closed_form_matches_fine_integration():
    """The textbook law under the clamp: closed form of contact.py vs a z = 2000 integration."""
    law = SpringDashpot.from_restitution(0.9, CONTACT_TIME, clamp_calibrated=False)
    measured, duration, _ = head_on(0.9, 2000, 0.0, law=law)
    assert abs(float(law.restitution()) - measured) < 1e-5
    assert abs(float(law.contact_time()) - duration) < 1e-3 * CONTACT_TIME
    # what the issue measured for the uncalibrated law: r = 0.902, t = 0.979 t_c
    assert abs(measured - 0.902) < 5e-4 and abs(duration / CONTACT_TIME - 0.979) < 1e-3


@pytest.mark.parametrize("restitution", [0.05, 0.1, np.exp(-2.0), 0.3, 0.9, 0.999, 1.0])
def test_inverse_mapping_round_trip(restitution):
    law = SpringDashpot.from_restitution(restitution, CONTACT_TIME)
    assert abs(float(law.restitution()) - restitution) < 1e-6
    assert abs(float(law.contact_time()) / CONTACT_TIME - 1) < 1e-6
    m_red = MASS / 2
    again = SpringDashpot.from_coefficients(law.stiffness(m_red), law.damping(m_red), m_red)
    np.testing.assert_allclose([float(again.natural_frequency), float(again.damping_ratio)],
                               [float(law.natural_frequency), float(law.damping_ratio)], rtol=1e-12)


def test_restitution_gradient_matches_finite_difference():
    def damping(r):
        return SpringDashpot.from_restitution(r, CONTACT_TIME).damping_ratio

    grad = jax.grad(damping)(0.7)
    h = 1e-6
    fd = (damping(0.7 + h) - damping(0.7 - h)) / (2 * h)
    assert abs(grad / fd - 1) < 1e-6


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.01, float("nan")])
def test_bad_restitution_is_rejected(bad):
    with pytest.raises(ValueError, match="restitution"):
        SpringDashpot.from_restitution(bad, CONTACT_TIME)
