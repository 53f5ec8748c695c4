"""The true periodic sum: Ewald splitting with a particle-mesh reciprocal part (jax-md's PME).

For a periodic system of charges with a uniform neutralising background (the k = 0 term left
out, "tinfoil" boundary), the potential energy splits into a real-space sum of
``-k c_i c_j erfc(alpha r)/r`` over minimum images (our tiled pair sum) and a reciprocal-space
sum, which jax-md evaluates by smooth PME (order-4 B-splines on a ``grid_points^3`` mesh):
``jax_md.energy.coulomb_recip_pme``. Its forces are the exact negative gradient, by jax.grad.
The defaults put the real-space error at erfc(3.5) ~ 7e-7 at r = L/2 (alpha = 7/L_min) and the
reciprocal cut at exp(-pi^2 m^2/alpha^2) with 32 points per axis; tests/test_pme.py measures
the force error against an independent numpy Ewald sum. Exponent s = 1 only.
"""

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from granjax._jax_md import electrostatics
from granjax.forces.direct import _check, pair_sum
from granjax.forces.term import LongRangeTerm


def pme_sum(positions, charges, strength, *, box, alpha=None, grid_points=32):
    """(forces [N, 3], total potential energy) of the neutralised periodic sum (jittable)."""
    box = np.broadcast_to(np.asarray(box, dtype=float), (3,))
    if not np.allclose(box, box[0]):
        raise ValueError(f"pme: box = {box.tolist()} must be cubic (jax-md's PME takes one side length)")
    alpha = 7.0 / float(box[0]) if alpha is None else float(alpha)
    positions = jnp.asarray(positions, dtype=float)
    charges = jnp.asarray(charges, dtype=float)
    real_force, real_potentials = pair_sum(positions, charges, strength, box=tuple(box), images="minimum_image",
                                           screening=alpha)
    # jax-md works in Gaussian units (E = sum q_i q_j / r, like charges repel): ours is -k times it
    reciprocal = electrostatics.coulomb_recip_pme(charges, float(box[0]), grid_points, alpha=alpha)
    recip_energy, recip_grad = jax.value_and_grad(lambda r: -strength * reciprocal(r))(positions)
    self_energy = strength * alpha / jnp.sqrt(jnp.pi) * jnp.sum(charges**2)
    background = strength * jnp.pi * jnp.sum(charges) ** 2 / (2.0 * float(np.prod(box)) * alpha**2)
    energy = 0.5 * jnp.sum(real_potentials) + recip_energy + self_energy + background
    return real_force - recip_grad, energy


def pme(positions, charges, strength, *, box, alpha=None, grid_points=32):
    """Forces [N, 3] of the neutralised periodic 1/r sum (Ewald/PME); positions in [0, box)."""
    _check(positions, charges, box, True)
    return pme_sum(positions, charges, strength, box=box, alpha=alpha, grid_points=grid_points)[0]


@dataclass(frozen=True)
class PMETerm(LongRangeTerm):
    """The neutralised periodic sum as a run's long-range term (scene ``method = "pme"``).

    Attributes:
      box: the periodic box's edges [m] (cubic).
    """

    box: tuple

    def __call__(self, positions, charges, strength):
        force, energy = pme_sum(positions, charges, strength, box=self.box)
        return force, energy, jnp.zeros((), bool)

    @classmethod
    def for_run(cls, settings, *, box, periodic, positions, charges, radius):
        if not periodic:
            raise ValueError("long_range.method = 'pme' needs a periodic boundary")
        return cls(tuple(box))
