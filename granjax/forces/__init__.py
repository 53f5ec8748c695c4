"""Long-range 1/r^s forces: direct summation, the Hierarchical Linked Cell method, PME and P3M.

Sign convention (eq 2.1): ``phi_ij = -k c_i c_j / r^s``; k > 0 attracts (gravity, k = G),
k < 0 repels (Coulomb). The thesis writes k = -c G with c_b > 0 repulsive and c_e < 0 attractive.
"""

from granjax.constants import GRAVITATIONAL_CONSTANT, strength_from_thesis
from granjax.forces.direct import direct, direct_energy, pair_sum
from granjax.forces.hlc import hlc
from granjax.forces.p3m import p3m
from granjax.forces.pme import pme, pme_sum

__all__ = ["GRAVITATIONAL_CONSTANT", "direct", "direct_energy", "hlc", "p3m", "pair_sum", "pme", "pme_sum", "strength_from_thesis"]
