"""Normal contact law: the linear spring-dashpot of thesis eqs 3.4-3.11 with the clamp of eq 3.10.

A contact acts only while two spheres overlap, ``overlap = a_i + a_j - |r_ij| > 0``, along
``n_ij = r_ij/|r_ij|`` (from j to i). The normal force on i is

    F_i = max(0, k overlap + gamma d(overlap)/dt) n_ij,     d(overlap)/dt = -v_ij . n_ij,

i.e. eq 3.10: zero instead of attraction when the dashpot outweighs the spring. With the pair's
reduced mass m_red the overlap obeys eq 3.7, ``overlap'' + 2 zeta w0 overlap' + w0^2 overlap = 0``
with ``w0^2 = k/m_red`` and damping ratio ``zeta = gamma/(2 sqrt(k m_red))``.

Calibration. The textbook mapping (eqs 3.8, 3.11) ``t_c = pi/w``, ``r = exp(-pi mu/w)`` describes
the *unclamped* oscillator. With the clamp the force reaches zero before the overlap does and the
spheres leave with the velocity they have at that moment. Solving eq 3.7 to that instant gives
closed forms (derived here, not in the thesis): with ``phi = asin(zeta)`` for zeta < 1,

    r = exp(-tan(phi) (pi - 2 phi)),      w0 t_c = (pi - 2 phi)/cos(phi),

and for an overdamped contact (zeta > 1, ``u = sqrt(1 - 1/zeta^2)``)

    r = exp(-2 artanh(u)/u),               w0 t_c = 2 artanh(u)/sqrt(zeta^2 - 1),

where ``t_c`` is the time the contact force is non-zero. Both branches meet at zeta = 1 with
r = e^-2, and restitutions below e^-2 ~ 0.135 need an overdamped dashpot: the unclamped mapping
cannot reach them at all. :class:`SpringDashpot` inverts these relations, so that the clamped
collision gives exactly the restitution and contact duration the user asked for.
``zeta`` and ``w0`` do not depend on the masses, so one law serves a polydisperse gas: each pair
gets ``k = m_red w0^2`` and ``gamma = 2 m_red zeta w0``.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from granjax._jax_md import dataclasses, space
from granjax._validation import require_in_range

# Within |zeta - 1| < _EDGE both branches lose precision (0/0); there the first-order expansions
# r: -ln r = 2 + (4/3)(zeta - 1) and w0 t_c = 2 - (2/3)(zeta - 1) are exact to ~1e-8.
_EDGE = 1e-4


def _restitution_exponent(damping_ratio):
    """``-ln r`` of a clamped spring-dashpot collision as a function of the damping ratio."""
    zeta = jnp.asarray(damping_ratio)
    under = jnp.clip(zeta, 0.0, 1.0 - _EDGE)
    over = jnp.maximum(zeta, 1.0 + _EDGE)
    phi = jnp.arcsin(under)
    exponent_under = jnp.tan(phi) * (jnp.pi - 2.0 * phi)
    u = jnp.sqrt(1.0 - 1.0 / over**2)
    exponent_over = 2.0 * jnp.arctanh(u) / u
    near = 2.0 + 4.0 / 3.0 * (zeta - 1.0)
    return jnp.where(jnp.abs(zeta - 1.0) < _EDGE, near, jnp.where(zeta < 1.0, exponent_under, exponent_over))


def _scaled_contact_duration(damping_ratio):
    """``w0 t_c``: clamped contact duration in units of 1/w0."""
    zeta = jnp.asarray(damping_ratio)
    under = jnp.clip(zeta, 0.0, 1.0 - _EDGE)
    over = jnp.maximum(zeta, 1.0 + _EDGE)
    phi = jnp.arcsin(under)
    duration_under = (jnp.pi - 2.0 * phi) / jnp.cos(phi)
    u = jnp.sqrt(1.0 - 1.0 / over**2)
    duration_over = 2.0 * jnp.arctanh(u) / jnp.sqrt(over**2 - 1.0)
    near = 2.0 - 2.0 / 3.0 * (zeta - 1.0)
    return jnp.where(jnp.abs(zeta - 1.0) < _EDGE, near, jnp.where(zeta < 1.0, duration_under, duration_over))


def damping_ratio(restitution):
    """Damping ratio zeta whose clamped collision has the given restitution (inverse of r(zeta)).

    Bisection on ``zeta/(1+zeta)`` in [0, 1) brackets the root; one Newton step taken from the
    stop-gradient bisection result then carries the exact implicit derivative
    ``d zeta/d r = 1/(dr/d zeta)``, so the law can be differentiated with respect to restitution.
    """
    exponent = -jnp.log(jnp.asarray(restitution, dtype=float))

    def bisect(_, bounds):
        low, high = bounds
        mid = 0.5 * (low + high)
        too_damped = _restitution_exponent(mid / (1.0 - mid)) > exponent
        return jnp.where(too_damped, low, mid), jnp.where(too_damped, mid, high)

    low, high = jax.lax.fori_loop(0, 80, bisect, (jnp.zeros_like(exponent), jnp.full_like(exponent, 1.0 - 1e-15)))
    zeta = jax.lax.stop_gradient(0.5 * (low + high) / (1.0 - 0.5 * (low + high)))
    residual, slope = jax.jvp(_restitution_exponent, (zeta,), (jnp.ones_like(zeta),))
    return zeta - (residual - exponent) / slope


@dataclasses.dataclass
class SpringDashpot:
    """Linear spring-dashpot normal contact, per unit reduced mass (array leaves: vmap/grad work).

    Attributes:
      natural_frequency: w0 = sqrt(k/m_red) of the undamped contact oscillator [1/s].
      damping_ratio: zeta = gamma/(2 sqrt(k m_red)) [dimensionless]; 0 is elastic.
    """

    natural_frequency: jax.Array
    damping_ratio: jax.Array

    @classmethod
    def from_restitution(cls, restitution, contact_time, *, clamp_calibrated=True):
        """Law whose collisions have normal restitution ``restitution`` and last ``contact_time`` [s].

        With ``clamp_calibrated=False`` the textbook mapping of eqs 3.8 and 3.11 is used instead
        (what the thesis did): the clamped collision then ends slightly more elastic and shorter
        than requested, e.g. r = 0.9 -> 0.902 and t_c -> 0.979 t_c.
        """
        require_in_range("restitution", restitution, 0.0, 1.0, low_open=True)
        require_in_range("contact_time", contact_time, 0.0, low_open=True)
        restitution = jnp.asarray(restitution, dtype=float)
        contact_time = jnp.asarray(contact_time, dtype=float)
        if clamp_calibrated:
            zeta = damping_ratio(restitution)
            omega0 = _scaled_contact_duration(zeta) / contact_time
        else:
            mu = -jnp.log(restitution) / contact_time
            omega = jnp.pi / contact_time
            omega0 = jnp.sqrt(omega**2 + mu**2)
            zeta = mu / omega0
        return cls(natural_frequency=omega0, damping_ratio=zeta)

    @classmethod
    def from_coefficients(cls, stiffness, damping, reduced_mass):
        """Law with spring constant k [N/m] and dashpot gamma [kg/s] for a pair of reduced mass [kg]."""
        omega0 = jnp.sqrt(stiffness / reduced_mass)
        return cls(natural_frequency=omega0, damping_ratio=damping / (2.0 * reduced_mass * omega0))

    def stiffness(self, reduced_mass):
        """Spring constant k = m_red w0^2 [N/m]."""
        return reduced_mass * self.natural_frequency**2

    def damping(self, reduced_mass):
        """Dashpot coefficient gamma = 2 m_red zeta w0 [kg/s]."""
        return 2.0 * reduced_mass * self.damping_ratio * self.natural_frequency

    def restitution(self):
        """Normal restitution of the clamped collision (velocity independent for this law)."""
        return jnp.exp(-_restitution_exponent(self.damping_ratio))

    def contact_time(self):
        """Duration of non-zero contact force in the clamped collision [s]."""
        return _scaled_contact_duration(self.damping_ratio) / self.natural_frequency

    def normal_force(self, overlap, overlap_rate, reduced_mass, time_step):
        """Magnitude of the clamped normal force [N] (eq 3.10) as velocity Verlet should see it.

        Velocity Verlet applies the force sampled at t_n over the kick window
        [t_n - dt/2, t_n + dt/2]. Where a contact opens or closes inside that window the exact
        force has a kink (spring) or a jump (dashpot), and sampling it at t_n makes the
        restitution error first order in dt (4 % at r = 0.1, dt = t_c/50). We use instead the
        window average of the force with the overlap extrapolated linearly, ``w`` being the
        fraction of the window in contact, ``w = clip(overlap/(|rate| dt) + 1/2, 0, 1)``:

            spring:  k <max(overlap, 0)> = k |rate| dt w^2 / 2   (= k overlap once w = 1)
            dashpot: gamma rate w while approaching, gamma rate once separating,

        the spring part symmetric in time so that elastic contacts stay reversible. The
        restitution error is then O(dt^2) for r < 1 (0.2 % at r = 0.1, z = 50) and O(dt^4) for
        r = 1 (7e-7 at z = 50); see tests/test_contact.py.
        """
        omega0 = self.natural_frequency
        speed = jnp.abs(overlap_rate)
        safe_speed = jnp.where(speed > 0.0, speed, 1.0)
        window = jnp.where(speed > 0.0, jnp.clip(overlap / (safe_speed * time_step) + 0.5, 0.0, 1.0), (overlap > 0.0) * 1.0)
        partial = window < 1.0
        mean_overlap = jnp.where(partial, 0.5 * speed * time_step * window**2, overlap)
        dashpot_window = jnp.where(overlap_rate > 0.0, window, 1.0)
        per_mass = omega0**2 * mean_overlap + 2.0 * self.damping_ratio * omega0 * overlap_rate * dashpot_window
        return jnp.where(window > 0.0, reduced_mass * jnp.maximum(per_mass, 0.0), 0.0)


class ContactResult(NamedTuple):
    """What one contact evaluation returns.

    force: [N, 3] contact force on each particle [N].
    onsets: number of pairs that came into contact during the last step (collisions, eq 4.13).
    elastic_energy: sum of 1/2 k overlap^2 over overlapping pairs [J].
    """

    force: jax.Array
    onsets: jax.Array
    elastic_energy: jax.Array


def contact_forces(law, displacement_fn, position, velocity, mass, radius, pairs, step_displacement, time_step):
    """Spring-dashpot forces over candidate ``pairs`` and the number of new contacts.

    Args:
      law: a :class:`SpringDashpot`.
      displacement_fn: ``displacement_fn(Ra, Rb) -> Ra - Rb`` under the boundary's metric.
      position, velocity: [N, 3] at the time the force acts [m, m/s].
      mass, radius: [N] [kg, m].
      pairs: [2, P] candidate pairs, each unordered pair at most once; entries equal to N pad.
      step_displacement: [N, 3] displacement of each particle over the step that led here [m];
        a pair whose centres were at least a_i + a_j apart before it and are closer now is an
        onset, so collisions are counted exactly, not inferred from the overlap.
      time_step: the integrator's dt [s] (see :meth:`SpringDashpot.normal_force`).
    """
    n = position.shape[0]
    i, j = pairs
    valid = (i < n) & (j < n)
    i = jnp.where(valid, i, 0)
    j = jnp.where(valid, j, 0)
    separation = space.map_bond(displacement_fn)(position[i], position[j])
    distance = space.distance(separation)
    safe_distance = jnp.where(valid & (distance > 0.0), distance, 1.0)
    normal = separation / safe_distance[:, None]
    contact_distance = radius[i] + radius[j]
    overlap = jnp.where(valid, contact_distance - distance, -1.0)
    overlap_rate = -jnp.sum((velocity[i] - velocity[j]) * normal, axis=1)
    reduced_mass = mass[i] * mass[j] / (mass[i] + mass[j])
    magnitude = law.normal_force(overlap, overlap_rate, reduced_mass, time_step)
    pair_force = magnitude[:, None] * normal
    force = jax.ops.segment_sum(pair_force, i, n) - jax.ops.segment_sum(pair_force, j, n)

    previous_distance = space.distance(separation - (step_displacement[i] - step_displacement[j]))
    onsets = jnp.sum(valid & (overlap > 0.0) & (previous_distance >= contact_distance))
    elastic_energy = 0.5 * jnp.sum(jnp.where(overlap > 0.0, law.stiffness(reduced_mass) * overlap**2, 0.0))
    return ContactResult(force, onsets, elastic_energy)
