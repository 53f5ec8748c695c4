"""Ewald/PME against an independent numpy Ewald sum; how far the cheaper periodic sums are."""

import numpy as np

from granjax import forces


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


def test_pme_matches_numpy_ewald():
    rng = np.random.default_rng(0)
    box = 0.0127  # N = 300 spheres of a = 0.5 mm at nu = 0.076
    positions = rng.uniform(0, box, (300, 3))
    charges = np.ones(300)
    reference, reference_energy = numpy_ewald(positions, charges, -1.0, box, alpha=7.0 / box)
    force, energy = forces.pme_sum(positions, charges, -1.0, box=box)
    # measured: 6.8e-5 (forces) and 1.8e-4 (energy) at 32 mesh points, 7.9e-6 and 1.0e-5 at 64
    assert rel_rms(force, reference) < 2e-4
    assert abs(float(energy) / reference_energy - 1) < 5e-4
    fine, fine_energy = forces.pme_sum(positions, charges, -1.0, box=box, grid_points=64)
    assert rel_rms(fine, reference) < rel_rms(force, reference) / 4  # the mesh error converges


def test_periodic_shortcuts_against_the_true_periodic_sum():
    """The minimum image is not the periodic sum: measured 3.9 % and 7.7 % RMS from Ewald for two
    uniform random gases of N = 300 (SPEC quotes ~16 % for a hard-sphere gas at nu = 0.076)."""
    rng = np.random.default_rng(1)
    box = 0.0127
    positions = rng.uniform(0, box, (300, 3))
    charges = np.ones(300)
    ewald = np.asarray(forces.pme(positions, charges, -1.0, box=box))
    minimum_image = np.asarray(forces.direct(positions, charges, -1.0, box=box, periodic=True))
    error = rel_rms(minimum_image, ewald)
    assert error > 100 * 2e-4, error  # far beyond PME's own error
