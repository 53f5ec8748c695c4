"""The classic Ewald sum on chosen targets: the exact periodic reference for sampled error checks.

For charges c_j in a periodic box with a uniform neutralising background (k = 0 left out,
"tinfoil" boundary), the force on particle i splits (Ewald 1921; Frenkel & Smit ch. 12) into

* a real-space sum over nearest images, ``k c_i c_j (erfc(alpha r)/r^2 + 2 alpha/sqrt(pi)
  exp(-alpha^2 r^2)/r)`` along the separation, cut at L_min/2 where erfc(alpha L/2) is negligible;
* a reciprocal sum ``(4 pi/V) k c_i sum_k (k/|k|^2) exp(-|k|^2/4 alpha^2) Im(exp(i k.r_i) S*(k))``
  over wave vectors up to the cut where the Gaussian is negligible, with the structure factor
  ``S(k) = sum_j c_j exp(i k.r_j)``.

Cost O(M N) for M targets plus O(N K) for the K wave vectors, with no mesh and no assignment:
independent of :mod:`granjax.forces.p3m` and :mod:`granjax.forces.pme`, which it checks.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np

from granjax.forces.direct import direct_on

# alpha L_min/2 = 4.5: the real-space terms past L/2 are below erfc(4.5) ~ 2e-10 of a pair at L/2,
# and the reciprocal sum stops where exp(-k^2/4 alpha^2) < exp(-4.5^2)
REACH = 4.5


def ewald_on(targets, positions, charges, strength, *, box, tile=64):
    """Periodic forces [M, 3] on the particles ``targets`` [M] (indices) from all N particles and
    their images, neutralised (sign convention of eq 2.1: k = ``strength`` > 0 attracts)."""
    box = np.broadcast_to(np.asarray(box, dtype=float), (3,))
    positions = jnp.asarray(positions, dtype=float)
    charges = jnp.asarray(charges, dtype=float)
    targets = jnp.asarray(targets)
    alpha = 2.0 * REACH / float(np.min(box))
    real = direct_on(targets, positions, charges, strength, tile=tile, box=box, screening=alpha)
    return real + _reciprocal(targets, positions, charges, strength, box, alpha)


def _wave_vectors(box, alpha):
    """Wave vectors [K, 3] of the half space (k and -k give conjugate terms) up to the cut."""
    cut = 2.0 * alpha * REACH
    reach = [int(math.ceil(cut * b / (2 * math.pi))) for b in box]
    grid = np.stack(np.meshgrid(*[np.arange(-r, r + 1) for r in reach], indexing="ij"), -1).reshape(-1, 3)
    half = (grid[:, 0] > 0) | ((grid[:, 0] == 0) & ((grid[:, 1] > 0) | ((grid[:, 1] == 0) & (grid[:, 2] > 0))))
    k = 2 * np.pi * grid[half] / box
    return k[np.sum(k**2, axis=1) <= cut**2]


def _reciprocal(targets, positions, charges, strength, box, alpha, chunk=512):
    k = _wave_vectors(box, alpha)
    k2 = np.sum(k**2, axis=1)
    # each half-space vector stands for k and -k: weight 2 x 4 pi/V exp(-k^2/4a^2)/k^2
    weight = 8.0 * np.pi / float(np.prod(box)) * np.exp(-k2 / (4 * alpha**2)) / k2
    padded = -(-len(k) // chunk) * chunk
    k = np.concatenate([k, np.zeros((padded - len(k), 3))]).reshape(-1, chunk, 3)
    weight = np.concatenate([weight, np.zeros(padded - len(weight))]).reshape(-1, chunk)
    target_positions, target_charges = positions[targets], charges[targets]

    def block(carry, kw):
        vectors, w = kw
        phase = positions @ vectors.T  # [N, chunk]
        cos_sum, sin_sum = charges @ jnp.cos(phase), charges @ jnp.sin(phase)
        target_phase = target_positions @ vectors.T  # [M, chunk]
        # Im(exp(i k.r_i) S*(k)) = sin(k.r_i) C - cos(k.r_i) S
        amplitude = (jnp.sin(target_phase) * cos_sum - jnp.cos(target_phase) * sin_sum) * w
        return carry + amplitude @ vectors, None

    total, _ = jax.lax.scan(block, jnp.zeros((targets.shape[0], 3)), (jnp.asarray(k), jnp.asarray(weight)))
    # Gaussian units: F_i = (4 pi/V) c_i sum_k (k/k^2) e^{-k^2/4a^2} Im(...); ours is -k times it
    return -strength * target_charges[:, None] * total
