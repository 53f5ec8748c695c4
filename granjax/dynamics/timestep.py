"""Time-step advisor: contacts and long-range close encounters must both be resolved (sec 5.2.2).

A contact of duration t_c needs z = t_c/dt >= 50 steps. The thesis carries the same rule over to
gravity (eqs 5.7-5.9): the curvature of ``phi = -k m_i m_j / r`` acts as a spring
``K = 2 k m_i m_j / r^3``, whose half period

    t_lr(r) = pi / sqrt(2 k (m_i + m_j) / r^3)                                (eq 5.9)

must span z_lr = 100 steps at the closest distance a pair reaches (k = G M_c / m_c for the
central body, whose mass dominates m_i + m_j). The thesis takes that distance at contact,
``a_i + a_c``, and finds dt = 0.08 safe for a_c = 0.001, yet that run fails (Fig 5.4). What eq 5.9
at contact misses is that a soft contact spring does not stop a particle falling onto the body
at the surface: it sinks in by ``delta = v_impact / w0`` (w0 the contact law's natural
frequency), and where ``delta >= a_i + a_c`` it passes through the body's centre, where the
point-mass force is singular. :func:`central_closest_approach` computes that distance and
:func:`advise_time_step` refuses a scene whose body can be passed through.
"""

import numpy as np

from granjax._validation import require_in_range


class EnergyRunaway(RuntimeError):
    """Raised by :class:`granjax.dynamics.simulation.EnergyWatchdog` when a run gains energy it cannot
    have: an encounter this advisor would have refused was under-resolved (Fig 5.4)."""


MIN_STEPS_PER_CONTACT = 50
MIN_STEPS_PER_ENCOUNTER = 100


def encounter_time(coupling, total_mass, distance):
    """Long-range "collision time" of eq 5.9 [s]: pi / sqrt(2 k (m_i + m_j) / r^3).

    Args:
      coupling: k of eq 2.1 [m^3 kg^-1 s^-2] (its magnitude; G for the central body).
      total_mass: m_i + m_j [kg] (M_c for the central body).
      distance: closest separation r [m].
    """
    curvature = 2.0 * abs(coupling) * total_mass / np.asarray(distance, dtype=float) ** 3
    return np.pi / np.sqrt(curvature) if np.all(curvature > 0) else np.full(np.shape(distance), np.inf)


def central_closest_approach(central, natural_frequency, radius, start_distance):
    """Closest distance [m] to the body's centre of a particle falling onto it from ``start_distance``.

    The particle reaches the surface s = a + a_c with the free-fall speed from ``start_distance``
    and sinks into the contact spring (per unit mass ``w0^2``, the dashpot left out, which only
    makes it shallower) while gravity keeps pulling: the turning point is the largest r < s with
    ``w0^2 (s - r)^2 / 2 - G M_c / r = v_s^2 / 2 - G M_c / s``. Returns 0 when there is none, i.e.
    when gravity inside the body outgrows the spring and the particle reaches the point mass.
    """
    surface = radius + central.radius
    start = max(float(start_distance), surface)
    mu = central.gravitational_parameter
    energy = mu * (1.0 / surface - 1.0 / start) - mu / surface  # v_s^2/2 - mu/s per unit mass
    r = surface * np.geomspace(1.0, 1e-6, 20001)[1:]
    balance = 0.5 * float(natural_frequency) ** 2 * (surface - r) ** 2 - mu / r - energy
    turning = np.flatnonzero(balance >= 0.0)
    return float(r[turning[0]]) if len(turning) else 0.0


def time_step_limits(contact_time, *, min_steps_per_contact=MIN_STEPS_PER_CONTACT,
                     min_steps_per_encounter=MIN_STEPS_PER_ENCOUNTER, particle_mass=None, radius=None,
                     strength=0.0, central=None, natural_frequency=None, start_distance=None):
    """Every limit on dt [s] that applies, by name (the advisor takes their minimum).

    ``contact``: t_c / z. ``self_gravity``: eq 5.9 for two particles at contact, 2a (needs
    ``particle_mass``, ``radius``, ``strength`` = k). ``central``: eq 5.9 for the body at the
    closest approach of :func:`central_closest_approach` (needs ``central``, the contact law's
    ``natural_frequency`` and the ``start_distance`` particles fall from; 0 means the body can be
    passed through and no time step is safe).
    """
    limits = {"contact": contact_time / min_steps_per_contact}
    if strength and particle_mass is not None and radius is not None:
        limits["self_gravity"] = float(encounter_time(strength, 2.0 * particle_mass, 2.0 * radius)) / min_steps_per_encounter
    if central is not None and central.gravitational_parameter > 0.0:
        if natural_frequency is None or radius is None or start_distance is None:
            closest = (radius or 0.0) + central.radius
        else:
            closest = central_closest_approach(central, natural_frequency, radius, start_distance)
        limits["central"] = (float(encounter_time(central.gravitational_parameter, 1.0, closest)) / min_steps_per_encounter
                             if closest > 0.0 else 0.0)
    return limits


def advise_time_step(contact_time, time_step=None, *, min_steps_per_contact=MIN_STEPS_PER_CONTACT, **encounters):
    """Return a safe time step [s], or check a requested one and refuse it with the reason.

    Args:
      contact_time: contact duration t_c [s].
      time_step: requested dt [s]; ``None`` returns the largest safe one.
      min_steps_per_contact: the smallest z accepted (thesis: z = 50...100). At z = 50 the
        head-on restitution is within 0.2 % of the requested value (tests/test_contact.py).
      encounters: the long-range limits of :func:`time_step_limits` (self-gravity, central body).
    """
    require_in_range("contact_time", contact_time, 0.0, low_open=True)
    limits = time_step_limits(contact_time, min_steps_per_contact=min_steps_per_contact, **encounters)
    if limits.get("central", 1.0) == 0.0:
        c = encounters["central"]
        raise ValueError(
            f"central.radius = {c.radius:g} m is unsafe: a particle falling onto the central body from "
            f"{encounters['start_distance']:g} m hits its surface (a + a_c = {encounters['radius'] + c.radius:g} m) so "
            "fast that the soft contact spring cannot turn it round against the growing gravity, and it reaches the "
            "point mass at the centre, where no time step resolves eq 5.9 (the failure of thesis Fig 5.4); allowed: "
            "a larger central.radius or a stiffer contact (shorter contact_time)"
        )
    limit = min(limits.values())
    if time_step is None:
        return limit
    require_in_range("time_step", time_step, 0.0, low_open=True)
    if time_step > limit * (1.0 + 1e-9):
        binding = min(limits, key=limits.get)
        reason = (f"a contact of t_c = {contact_time:g} s would be resolved by only z = t_c/dt = "
                  f"{contact_time / time_step:.3g} steps (at least {min_steps_per_contact} needed, thesis sec 5.2.2)"
                  if binding == "contact" else
                  f"the closest {binding.replace('_', ' ')} encounter (eq 5.9) needs dt <= {limits[binding]:g} s")
        raise ValueError(f"time_step = {time_step:g} s is unsafe: {reason}; allowed: time_step <= {limit:g} s")
    return float(time_step)
