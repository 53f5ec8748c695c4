"""Forces: the force model (contacts, one long-range term, a central body) and the long-range
1/r^s methods -- direct summation, the Hierarchical Linked Cell method, PME and P3M.

Sign convention (eq 2.1): ``phi_ij = -k c_i c_j / r^s``; k > 0 attracts (gravity, k = G),
k < 0 repels (Coulomb). The thesis writes k = -c G with c_b > 0 repulsive and c_e < 0 attractive.

The names below load on first use (PEP 562), so a scene can name its method through
:mod:`granjax.forces.registry` without importing JAX.
"""

from granjax._lazy import lazy_attributes

_NAMES = {
    "GRAVITATIONAL_CONSTANT": "granjax.constants",
    "strength_from_thesis": "granjax.constants",
    "direct": "granjax.forces.direct",
    "direct_energy": "granjax.forces.direct",
    "pair_sum": "granjax.forces.direct",
    "hlc": "granjax.forces.hlc",
    "p3m": "granjax.forces.p3m",
    "pme": "granjax.forces.pme",
    "pme_sum": "granjax.forces.pme",
}

__all__ = sorted(_NAMES)

__getattr__, __dir__ = lazy_attributes(__name__, _NAMES)
