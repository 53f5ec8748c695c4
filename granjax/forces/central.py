"""A fixed central body: its point-mass gravity on every particle and contacts with it (sec 5.2.1 iii).

The body sits at ``centre`` (the box centre in the thesis), does not move and has mass M_c;
only ``G M_c`` enters, as ``gravitational_parameter`` [m^3/s^2]. On particle i at
``r_ic = r_i - r_c`` it exerts

    F_i = -G M_c m_i n_ic / r_ic^2,        E_pot = -G M_c sum_i m_i / r_ic

(the thesis's volume force), and, while particle i overlaps it (``a_i + a_c > r_ic``), the
contact law's spring-dashpot force against a fixed sphere: the pair's reduced mass is m_i,
because the body's mass is infinite as far as contacts go.
"""

from dataclasses import dataclass
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from granjax._validation import require_finite, require_in_range


class CentralResult(NamedTuple):
    """force [N, 3] on the particles [N]; potential_energy: gravitational E_pot [J]; elastic_energy:
    spring energy of the overlaps with the body [J]; contacts: particles touching it."""

    force: object
    potential_energy: object
    elastic_energy: object
    contacts: object


@dataclass(frozen=True)
class CentralBody:
    """Static description of the central body (hashable: it fixes compiled code).

    Attributes:
      gravitational_parameter: G M_c [m^3 s^-2]; ring scene of ch. 5: ~1.14e-10 (derived, see
        :func:`granjax.rings.thesis_ring`).
      radius: a_c [m] (thesis: 0.02; 0.001 gives the failure of Fig 5.4).
      centre: position r_c [m] (x, y, z).
    """

    gravitational_parameter: float
    radius: float
    centre: tuple

    def __post_init__(self):
        require_in_range("central.gravitational_parameter", self.gravitational_parameter, 0.0)
        require_in_range("central.radius", self.radius, 0.0)
        centre = tuple(float(x) for x in np.broadcast_to(np.asarray(self.centre, dtype=float), (3,)))
        require_finite("central.centre", centre)
        object.__setattr__(self, "centre", centre)

    def offset(self, position):
        """r_ic = r_i - r_c [N, 3] (the body does not see periodic images)."""
        return position - jnp.asarray(self.centre)

    def __call__(self, law, position, velocity, mass, radius, time_step):
        """Gravity plus contact on every particle; ``law`` is the :class:`~granjax.contact.SpringDashpot`."""
        offset = self.offset(position)
        distance = jnp.linalg.norm(offset, axis=1)
        safe = jnp.where(distance > 0.0, distance, 1.0)
        normal = offset / safe[:, None]
        gravity = -(self.gravitational_parameter * mass / safe**2)[:, None] * normal
        overlap = radius + self.radius - distance
        overlap_rate = -jnp.sum(velocity * normal, axis=1)
        push = law.normal_force(overlap, overlap_rate, mass, time_step)
        force = gravity + push[:, None] * normal
        energy = -self.gravitational_parameter * jnp.sum(mass / safe)
        elastic = 0.5 * jnp.sum(jnp.where(overlap > 0.0, law.stiffness(mass) * overlap**2, 0.0))
        return CentralResult(force, energy, elastic, jnp.sum(overlap > 0.0))

    def escape_speed(self, distance):
        """sqrt(2 G M_c / r) [m/s] at distance r [m] from the centre."""
        return np.sqrt(2.0 * self.gravitational_parameter / np.asarray(distance, dtype=float))

    def kepler_speed(self, distance):
        """Circular-orbit speed v_phi = sqrt(G M_c / R) [m/s] of eq 5.1."""
        return np.sqrt(self.gravitational_parameter / np.asarray(distance, dtype=float))

    def kepler_period(self, distance):
        """Orbital period T_Kep = 2 pi sqrt(R^3 / (G M_c)) [s] (Kepler's third law)."""
        return 2.0 * np.pi * np.sqrt(np.asarray(distance, dtype=float) ** 3 / self.gravitational_parameter)


__all__ = ["CentralBody", "CentralResult"]
