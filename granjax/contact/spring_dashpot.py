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

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from granjax._jax_md import dataclasses
from granjax._validation import require_in_range
from granjax.boundary import dot, length, squared_length
from granjax.contact.cell_list import running_sum
from granjax.runtime import compiler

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


@functools.partial(compiler.jit, static_argnums=2)
def _law(restitution, contact_time, clamp_calibrated):
    """(w0 [1/s], zeta) of :meth:`SpringDashpot.from_restitution`, compiled as one program (a
    scene's set-up would otherwise run its bisection and formulas op by op)."""
    if clamp_calibrated:
        zeta = damping_ratio(restitution)
        return _scaled_contact_duration(zeta) / contact_time, zeta
    mu = -jnp.log(restitution) / contact_time
    omega0 = jnp.sqrt((jnp.pi / contact_time) ** 2 + mu**2)
    return omega0, mu / omega0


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
        omega0, zeta = _law(jnp.asarray(restitution, dtype=float), jnp.asarray(contact_time, dtype=float),
                            clamp_calibrated)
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
    """What one contact evaluation of an ensemble returns.

    force: [M, N, 3] contact force on each particle [N].
    onsets: [M] number of pairs that came into contact since the last evaluation (collisions, eq 4.13).
    elastic_energy: [M] sum of 1/2 k overlap^2 over overlapping pairs [J].
    touching: [M, P] which candidates touched at the last pass over all of them, the near
      pairs' flags left out (they are in ``near_touching``).
    near: [M, C] the candidates within reach of contact (P pads).
    near_touching: [M, C] True where a near pair overlaps now.
    reach_left: [M] how much closer than at the last pass over all candidates two spheres
      outside ``near`` may still come before one could touch [m].
    near_overflow: [M] True where more than C candidates were within reach.
    """

    force: jax.Array
    onsets: jax.Array
    elastic_energy: jax.Array
    touching: jax.Array
    near: jax.Array
    near_touching: jax.Array
    reach_left: jax.Array
    near_overflow: jax.Array


def _candidate_geometry(displacement_fn, position, radius, pairs):
    """Flat particle indices [M P] of both ends of every candidate pair (padding -> particle 0),
    validity [M, P], squared distance [M, P] in [m^2] and contact distance a_i + a_j [M, P] in [m]."""
    members, n = position.shape[:2]
    i, j = pairs[:, 0], pairs[:, 1]
    valid = (i < n) & (j < n)
    first = (n * jnp.arange(members, dtype=i.dtype))[:, None]
    i = jnp.where(valid, i + first, 0).ravel()
    j = jnp.where(valid, j + first, 0).ravel()
    # one row per particle, so that each end of a pair is one gather
    rows = jnp.concatenate([position, radius[..., None]], axis=-1).reshape(-1, 4)
    end_i, end_j = rows[i], rows[j]
    squared = squared_length(displacement_fn(end_i[:, :3], end_j[:, :3])).reshape(valid.shape)
    return i, j, valid, squared, (end_i[:, 3] + end_j[:, 3]).reshape(valid.shape), rows


def touching(displacement_fn, position, radius, pairs):
    """[M, P] True where candidate ``pairs`` [M, 2, P] of an ensemble at ``position`` [M, N, 3]
    overlap, |r_ij| < a_i + a_j (radii [M, N] in [m])."""
    _, _, valid, squared, contact_distance, _ = _candidate_geometry(displacement_fn, position, radius, pairs)
    return valid & (squared < contact_distance**2)


# Steps of today's fastest approach a pass over all candidates looks ahead: the near pairs are
# then the ones within that many steps of contact, and the next pass comes about that many
# steps later (measured best at 8-16 in the demo gas, see docs/performance.md).
NEAR_STEPS = 12


def contact_forces(law, displacement_fn, position, velocity, mass, radius, contacts, time_step):
    """Spring-dashpot forces of an ensemble over its :class:`~granjax.contact.neighbors.ContactList`.

    Every array has the member axis first; the members are stepped as one system of M N
    particles (each member's pair indices offset by its first particle), so a pair costs one
    gather and one scatter whatever the ensemble size, where ``vmap`` would make every gather
    and scatter a batched one, slower per element on a CPU.

    Two levels. Now and then, a pass over all P candidates: their squared distances, and which
    are *near*, ``|r_ij| < a_i + a_j + margin`` with ``margin = NEAR_STEPS x 2 v_max dt`` (v_max
    the largest speed in the member, 2 v_max dt the most a gap can close in a step), compacted
    into C slots. At every step the law, the velocity gathers and the force scatter act on the
    near pairs only. The window-averaged force of :meth:`SpringDashpot.normal_force` acts from
    ``overlap > -|rate| dt / 2`` with ``|rate| <= 2 v_max``; each step takes the closing it
    allows, 2 v_max dt at the step's own v_max, from ``reach_left``, and a new pass over all
    candidates comes when less than twice that is left, so no pair outside the near ones can
    reach a force (a factor 2 to spare). A gas with ~1 candidate and ~0.01 contacts per
    particle thus pays for most steps only a few percent of its pairs. Collisions are counted
    exactly: the onsets are the near pairs touching now that did not at the last step. Each
    particle's force is summed in the order of its member's candidate list, exactly as a
    member stepped alone; more than C near pairs sets ``near_overflow`` (the driver grows the
    room and redoes the block).

    Args:
      law: a :class:`SpringDashpot` with leaves [M] (one law per member).
      displacement_fn: ``displacement_fn(Ra, Rb) -> Ra - Rb`` under the boundary's metric.
      position, velocity: [M, N, 3] at the time the force acts [m, m/s].
      mass, radius: [M, N] in [kg, m].
      contacts: the ensemble's :class:`~granjax.contact.neighbors.ContactList` (its flags are
        the previous evaluation's).
      time_step: the integrator's dt [s] (see :meth:`SpringDashpot.normal_force`).
    """
    members, n = position.shape[:2]
    capacity, room = contacts.idx.shape[-1], contacts.near.shape[-1]
    if capacity == 0:  # a lone particle: no pair to gather from
        nothing = jnp.zeros(members)
        return ContactResult(jnp.zeros_like(position), nothing.astype(int), nothing, contacts.touching,
                             contacts.near, contacts.near_touching, contacts.reach_left, contacts.near_overflow)
    member = jnp.arange(members, dtype=jnp.int32)[:, None]
    closing = 2.0 * time_step * jax.lax.stop_gradient(jnp.sqrt(jnp.max(squared_length(velocity), axis=1)))

    def over_all_candidates(contacts):
        """(touching [M, P], near [M, C], whether each touched at the last step, reach left,
        near overflow) from a pass over every candidate."""
        # the flags as of the last step: the near pairs' are the current ones
        touched = contacts.touching.at[member, contacts.near].set(contacts.near_touching, mode="drop")
        # the scopes name the phases in a profile (benchmarks/profile_step.py)
        with jax.named_scope("candidates"):
            _, _, valid, squared, contact_distance, _ = _candidate_geometry(displacement_fn, position, radius,
                                                                           contacts.idx)
            margin = NEAR_STEPS * closing
            within = valid & (squared < (contact_distance + margin[:, None]) ** 2)
        with jax.named_scope("compaction"):
            # the k-th near candidate of member m goes to slot m C + k - 1
            count = running_sum(within)
            target = jnp.where(within & (count <= room), member * room + count - 1, members * room).ravel()
            listed = jnp.broadcast_to(jnp.arange(capacity, dtype=jnp.int32), (members, capacity)).ravel()
            near = jnp.full(members * room, capacity, jnp.int32).at[target].set(listed, mode="drop").reshape(members, room)
        before = jnp.take_along_axis(touched, jnp.minimum(near, capacity - 1), axis=1) & (near < capacity)
        return touched, near, before, margin, count[:, -1] > room

    def near_ones(contacts):
        return contacts.touching, contacts.near, contacts.near_touching, contacts.reach_left, jnp.zeros(members, bool)

    touching_list, near, before, reach_left, overflow = jax.lax.cond(
        jnp.any(contacts.reach_left < 2.0 * closing), over_all_candidates, near_ones, contacts)
    occupied = (near < capacity).ravel()
    slot = jnp.where(occupied, (member * capacity + near).ravel(), 0)
    with jax.named_scope("law"):
        # only C rows are gathered here: separate gathers beat packing all N rows first
        i, j = contacts.idx[:, 0], contacts.idx[:, 1]
        first = n * member
        a, b = (i + first).ravel()[slot], (j + first).ravel()[slot]
        a, b = jnp.where(occupied, a, 0), jnp.where(occupied, b, 0)
        position, radius = position.reshape(-1, 3), radius.ravel()
        velocity, mass = velocity.reshape(-1, 3), mass.ravel()
        per_slot = jax.tree_util.tree_map(lambda x: jnp.repeat(x, room, total_repeat_length=occupied.size), law)
        separation = displacement_fn(position[a], position[b])
        distance = length(separation)
        safe_distance = jnp.where(occupied & (distance > 0.0), distance, 1.0)
        normal = separation / safe_distance[:, None]
        overlap = jnp.where(occupied, radius[a] + radius[b] - distance, -1.0)
        overlap_rate = -dot(velocity[a] - velocity[b], normal)
        reduced_mass = mass[a] * mass[b] / (mass[a] + mass[b])
        magnitude = per_slot.normal_force(overlap, overlap_rate, reduced_mass, time_step)
        pair_force = magnitude[:, None] * normal
        elastic = jnp.where(overlap > 0.0, per_slot.stiffness(reduced_mass) * overlap**2, 0.0)
        now = (overlap > 0.0).reshape(members, room)
    with jax.named_scope("scatter"):
        # one scatter for both ends: each particle's i-role terms in list order, then its j-role terms
        force = jax.ops.segment_sum(jnp.concatenate([pair_force, -pair_force]), jnp.concatenate([a, b]), members * n)
    return ContactResult(
        force=force.reshape(members, n, 3),
        onsets=jnp.sum(now & ~before, axis=1),
        elastic_energy=0.5 * jnp.sum(elastic.reshape(members, room), axis=1),
        touching=touching_list,
        near=near,
        near_touching=now,
        reach_left=reach_left - closing,
        near_overflow=overflow,
    )
