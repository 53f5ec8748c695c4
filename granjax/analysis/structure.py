"""Spatial structure of a configuration: density fluctuations, clusters and the cooling regime.

Attractive dissipative gases pass from homogeneous cooling through an inhomogeneous regime into
agglomerates (thesis sec 4.4, Fig 4.20). Two measurable quantities tell them apart here: the
index of dispersion of the particle counts on a grid (1 for an ideal gas, below 1 for a
homogeneous gas of excluded-volume spheres, far above 1 once density waves and clusters form), and
the fraction of particles in the largest friends-of-friends cluster of touching grains.

The instabilities of the homogeneous cooling state (sec 4.4.6, Table 4.4) start in the longest
waves of the periodic box, k = 2 pi/L: :func:`density_mode` (the cluster instability) and
:func:`shear_mode` (the shear instability) measure those waves' amplitudes, each normalised to 1
for a gas without correlations.
"""

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from granjax.forces.cells import cell_counts


def count_dispersion(positions, box, cells_per_side):
    """Var(n)/mean(n) of the particle counts in ``cells_per_side^3`` equal cells of the box.

    positions [N, 3] in [0, box); box a scalar or [3]. Homogeneous (Poisson) placement gives 1
    within ``sqrt(2/cells)``; clustering drives it up in proportion to the cluster size.
    """
    counts = cell_counts(np.asarray(positions, float), box, (cells_per_side,) * 3)
    return float(counts.var() / counts.mean())


def clusters(positions, box, linking_length, periodic=True):
    """Friends-of-friends labels: particles closer than ``linking_length`` [m] share a cluster.

    Returns (labels [N], sizes of all clusters, largest first). For touching grains use a
    linking length slightly above one diameter (e.g. 2.05 a).
    """
    positions = np.asarray(positions, float)
    box = np.broadcast_to(np.asarray(box, float), (3,))
    tree = cKDTree(np.mod(positions, box) if periodic else positions, boxsize=box if periodic else None)
    pairs = tree.query_pairs(linking_length, output_type="ndarray")
    n = positions.shape[0]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    sizes = np.sort(np.bincount(labels))[::-1]
    return labels, sizes


REGIMES = ("homogeneous", "inhomogeneous", "agglomerate")


def cooling_regime(positions, box, radius, *, cells_per_side=None, agglomerate_fraction=0.1, sigmas=4.0):
    """Classify a configuration as "homogeneous", "inhomogeneous" or "agglomerate" (Fig 4.20).

    agglomerate: the largest cluster of touching grains (linking length 2.05 a) holds more than
    ``agglomerate_fraction`` of the particles (a homogeneous dilute gas has clusters of a few);
    inhomogeneous: the count dispersion exceeds the Poisson value 1 by more than ``sigmas``
    standard errors sqrt(2/cells); otherwise homogeneous. ``cells_per_side`` defaults to about
    8 particles per cell.
    """
    positions = np.asarray(positions, float)
    n = positions.shape[0]
    cells = cells_per_side or max(2, int(round((n / 8.0) ** (1.0 / 3.0))))
    _, sizes = clusters(positions, box, 2.05 * radius)
    if sizes[0] > agglomerate_fraction * n:
        return "agglomerate"
    if count_dispersion(positions, box, cells) > 1.0 + sigmas * np.sqrt(2.0 / cells**3):
        return "inhomogeneous"
    return "homogeneous"


def _box_waves(positions, box):
    """exp(i k x_alpha) for the three longest waves k = 2 pi/L_alpha along the axes: [..., N, 3]."""
    box = np.broadcast_to(np.asarray(box, float), (3,))
    return np.exp(2j * np.pi * np.asarray(positions, float) / box)


def density_mode(positions, box):
    """Static structure factor S(k) = |sum_j exp(i k.x_j)|^2 / N at the longest box waves, mean of the 3 axes.

    positions [..., N, 3] in a periodic box (scalar or [3] side). Uncorrelated positions give 1
    on average (an exponential variable per axis); a homogeneous gas of excluded-volume spheres
    less; a density wave of relative amplitude A along one axis adds (N - 1) A^2/12. Its
    growth signals the cluster instability (r < r_cl, Table 4.4).
    """
    waves = _box_waves(positions, box)
    return np.mean(np.abs(waves.sum(axis=-2)) ** 2, axis=-1) / waves.shape[-2]


def shear_mode(positions, velocities, box):
    """Transverse velocity structure factor |sum_j v_j,beta exp(i k x_j,alpha)|^2 / (N T_g) at k = 2 pi/L,
    mean over the 6 pairs alpha != beta (a wave along alpha carrying velocity along beta).

    velocities [..., N, 3] in [m/s]; T_g the velocity variance per component with the mean removed
    (eq 4.3). Uncorrelated velocities give 1 on average; a shear flow v_x = U sin(2 pi y/L) adds
    N U^2/(24 T_g). Its growth signals the shear (vortex) instability (r < r_sh, Table 4.4).
    """
    velocities = np.asarray(velocities, float)
    velocities = velocities - velocities.mean(axis=-2, keepdims=True)
    temperature = np.mean(velocities**2, axis=(-2, -1))
    waves = _box_waves(positions, box)
    amplitude = np.abs(np.einsum("...ja,...jb->...ab", waves, velocities)) ** 2  # [..., alpha, beta]
    transverse = amplitude.sum(axis=(-2, -1)) - np.trace(amplitude, axis1=-2, axis2=-1)
    return transverse / (6.0 * velocities.shape[-2] * temperature)


def onset_time(time, ratio, error, sigmas=3.0, persist=3):
    """First time a ratio (e.g. measured f_E over Haff's) rises above 1 by ``sigmas`` errors and stays.

    The onset of the collision-frequency rise of attractive gases (Figs 4.16-4.18): the first
    window from which ``persist`` consecutive windows all exceed ``1 + sigmas * error``. NaN when
    it never happens.
    """
    above = np.asarray(ratio) > 1.0 + sigmas * np.asarray(error)
    for i in range(len(above) - persist + 1):
        if above[i:i + persist].all():
            return float(np.asarray(time)[i])
    return float("nan")


__all__ = ["REGIMES", "clusters", "cooling_regime", "count_dispersion", "density_mode", "onset_time", "shear_mode"]
