"""Independent references the tests measure granjax against: numpy sums and test configurations.

Every test module takes its shared references from here (tests import no other test file).
"""

import jax
import jax.numpy as jnp
import numpy as np


def numpy_forces(positions, charges, strength, separation, exponent=1.0, mask=None):
    """Independent reference: F_i = -s k c_i sum_j c_j d_ij / |d_ij|^(s+2) over all given pairs."""
    r = np.linalg.norm(separation, axis=-1)
    np.fill_diagonal(r, np.inf)
    if mask is not None:
        r = np.where(mask, r, np.inf)
    coupling = strength * charges[:, None, None] * charges[None, :, None]
    return -(exponent * coupling * separation / r[..., None] ** (exponent + 2)).sum(axis=1)


def numpy_ewald(positions, charges, strength, box, alpha, n_max=10):
    """Classic Ewald forces and energy (neutralising background), Gaussian units times -k."""
    from scipy.special import erfc

    d = positions[:, None] - positions[None]
    d -= box * np.round(d / box)
    r = np.linalg.norm(d, axis=-1)
    np.fill_diagonal(r, np.inf)
    qq = charges[:, None] * charges[None]
    radial = qq * (erfc(alpha * r) / r**2 + 2 * alpha / np.sqrt(np.pi) * np.exp(-(alpha * r) ** 2) / r)
    real_force = np.sum((radial / r)[..., None] * d, axis=1)
    real_energy = 0.5 * np.sum(qq * erfc(alpha * r) / r)
    n = np.arange(-n_max, n_max + 1)
    k = 2 * np.pi / box * np.stack(np.meshgrid(n, n, n, indexing="ij"), -1).reshape(-1, 3)
    k = k[np.any(k != 0, axis=1)]
    k2 = np.sum(k**2, axis=1)
    weight = np.exp(-k2 / (4 * alpha**2)) / k2
    phase = positions @ k.T  # [N, K]
    structure = np.sum(charges[:, None] * np.exp(1j * phase), axis=0)
    volume = box**3
    recip_energy = 2 * np.pi / volume * np.sum(weight * np.abs(structure) ** 2)
    recip_force = 4 * np.pi / volume * charges[:, None] * np.imag(
        np.exp(1j * phase) * np.conj(structure)[None, :] * weight[None, :]) @ k
    energy = real_energy + recip_energy - alpha / np.sqrt(np.pi) * np.sum(charges**2) \
        - np.pi * np.sum(charges) ** 2 / (2 * volume * alpha**2)
    return -strength * (real_force + recip_force), -strength * energy


def rel_rms(a, b):
    return float(np.sqrt(np.sum((np.asarray(a) - b) ** 2) / np.sum(b**2)))


def hard_sphere_gas(number, volume_fraction=0.076, radius=5e-4, seed=0):
    """(positions [N, 3], box edge [m]) of non-overlapping spheres uniformly placed in a periodic
    cube: the configurations the simulator runs, where close pairs are as rare as in the gas."""
    from granjax.boundary import Boundary
    from granjax.initial import box_side, random_gas

    side = box_side(number, radius, volume_fraction)
    positions = random_gas(jax.random.PRNGKey(seed), jnp.full(number, radius), Boundary("periodic", (side,) * 3))
    return np.array(positions), side


def clustered_gas(seed=3):
    """A hard-sphere gas (N = 1000) with a third of it pulled into a dense clump, mixed charges."""
    positions, side = hard_sphere_gas(1000, seed=seed)
    rng = np.random.default_rng(seed)
    clump = rng.choice(1000, 330, replace=False)
    positions[clump] = np.mod(0.3 * side + rng.normal(scale=0.06 * side, size=(330, 3)), side)
    charges = rng.uniform(0.5, 1.5, 1000) * np.where(rng.uniform(size=1000) < 0.4, -1.0, 1.0)
    return positions, charges, side


# a small cooling run as a TOML scene (200 grains, 3000 steps): what the command-line tests run
SMALL_SCENE_TOML = """
[particles]
number = 200
volume_fraction = 0.076
[contact]
restitution = 0.9
[integration]
duration = 0.06
equilibration = 0.01
record_every = 50
records_per_block = 10
[output]
snapshot_every = 10
"""
