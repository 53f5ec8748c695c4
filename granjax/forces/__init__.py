"""Long-range 1/r^s forces: direct summation, the Hierarchical Linked Cell method, PME and P3M.

Sign convention (eq 2.1): ``phi_ij = -k c_i c_j / r^s``; k > 0 attracts (gravity, k = G),
k < 0 repels (Coulomb). The thesis writes k = -c G with c_b > 0 repulsive and c_e < 0 attractive.
"""

from granjax.forces.direct import direct, direct_energy, pair_sum
from granjax.forces.hlc import hlc
from granjax.forces.p3m import p3m
from granjax.forces.pme import pme, pme_sum

GRAVITATIONAL_CONSTANT = 6.67e-11  # G [m^3 kg^-1 s^-2] as the thesis uses it


def strength_from_thesis(c):
    """k = -c G (thesis ch. 4: c = c_b > 0 repulsive, c = c_e < 0 attractive)."""
    return -c * GRAVITATIONAL_CONSTANT


__all__ = ["GRAVITATIONAL_CONSTANT", "direct", "direct_energy", "hlc", "p3m", "pair_sum", "pme", "pme_sum", "strength_from_thesis"]
