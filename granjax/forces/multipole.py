"""Multipole expansion of the 1/r^s interaction of a group of charges (thesis sec 2.3, appendix B):
the one implementation, used by the HLC method for its pseudo particles and by :func:`terms`.

Moments of a group of charges c_j at r_j, about a point P (eq 2.13 puts P at the centre of |c|,
``R = sum |c_j| r_j / sum |c_j|``):

    total charge    q     = sum c_j
    dipole          p     = sum c_j (r_j - P)
    second moment   M     = sum c_j (r_j - P)(r_j - P)^T

With ``d = r_i - P`` the interaction energy of a target charge c_i with the group,
``phi = -k c_i sum_j c_j / |d - rho_j|^s``, expands to (Taylor series of B.2, grouped by order)

    phi = -k c_i [ q/d^s + s p.d/d^(s+2) + (s(s+2) d.M.d/d^(s+4) - s tr(M)/d^(s+2)) / 2 + ... ]

the monopole, dipole and quadrupole terms of eq 2.14 / B.3 (written there for s = 1), and the
force on i is ``F = -grad_d phi``. The dipole vanishes about the centre of |c| when all charges
share a sign, not otherwise (Table 2.1, cases 2, 3, 5): it is always kept here.

Moments travel as lists of 14 columns, so that sums over cells, translations and the expansion
work on arrays of any shape: the raw moments (:func:`raw_moments`, additive, about any
reference point) and the pseudo particles built from them (:func:`pseudo_particles`, about the
centre of |c|).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from granjax.forces.kernel import inverse_power, inverse_square

RAW_MOMENTS = 14  # q, |q|, |q| r (3), q r (3), q r r^T (6: xx, yy, zz, xy, xz, yz)
PSEUDO_COLUMNS = 14  # occupied, q, centre of |c| (3), dipole (3), second moment (6)
PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))  # the second moments' six components
_PAIR_ROWS, _PAIR_COLUMNS = (np.array(k) for k in zip(*PAIRS))


def raw_moments(offset, charges):
    """The 14 raw moments of charges ``charges`` [...] at ``offset`` (3 arrays [...]) from a
    reference point [m]: q, |q|, |q| r (3), q r (3), q r r^T (xx, yy, zz, xy, xz, yz). They add
    over particles and cells."""
    weight = jnp.abs(charges)
    return [charges, weight, *(weight * x for x in offset), *(charges * x for x in offset),
            *(charges * offset[i] * offset[j] for i, j in PAIRS)]


def translated(moments, shift):
    """Raw moments [14, ...] of the same charges about a reference point moved by ``-shift``
    (3 arrays [...], in m): |q| r += |q| s, q r += q s, q r r^T += q r s^T + s (q r)^T + q s s^T."""
    q, a, first = moments[0:1], moments[1:2], moments[5:8]
    i, j = _PAIR_ROWS, _PAIR_COLUMNS
    second = first[i] * shift[j] + first[j] * shift[i] + q * shift[i] * shift[j]
    return moments + jnp.concatenate([jnp.zeros_like(moments[:2]), a * shift, q * shift, second])


def pseudo_particles(moments, origin=None):
    """Pseudo particles, 14 columns [...], from raw moments, 14 columns [...] (any reference
    point): occupied (1 or 0), charge q, the centre of |c| (3; eq 2.13, in the moments' frame,
    or relative to ``origin``, 3 columns, when given), and the dipole (3) and second moment (xx,
    yy, zz, xy, xz, yz) about that centre (eq 2.14). Groups without |c| (empty, or only neutral
    members) get zeros and occupied = 0.

    Built column by column: a pseudo particle formed per target then fuses into the loop that
    reads it, and tables of them stack the columns as rows without a transpose."""
    q, a = moments[0], moments[1]
    occupied = a > 0.0
    safe = jnp.where(occupied, a, 1.0)
    centre = [m / safe for m in moments[2:5]]
    first = moments[5:8]
    dipole = [f - q * c for f, c in zip(first, centre)]
    second = [moments[8 + k] - first[i] * centre[j] - first[j] * centre[i] + q * centre[i] * centre[j]
              for k, (i, j) in enumerate(PAIRS)]
    if origin is not None:
        centre = [c - o for c, o in zip(centre, origin)]
    return [jnp.where(occupied, column, 0.0) for column in [jnp.ones_like(q), q, *centre, *dipole, *second]]


def expansion(d, r2, pseudo, exponent=1.0, quadrupole=True):
    """The terms of the expansion per unit coupling k c_i, at offsets ``d`` (3 arrays) from the
    pseudo particles' centres with squared lengths ``r2`` (> 0; the caller masks empty ones).

    Returns the monopole term, then (``quadrupole=True``, eq 2.14) the dipole and quadrupole
    terms, each as (F_x, F_y, F_z, phi): multiplied by k c_i they are the force [N] on the
    target and its potential energy [J] (phi = -k c_i [...], F = -grad phi)."""
    s = exponent
    q = pseudo[1]
    inv = inverse_power(r2, s)  # r^-s
    inv_r2 = inverse_square(inv, r2, s)  # r^-2
    u = inv * inv_r2  # r^-(s+2)
    g = -s * q * u  # monopole force along d
    terms = [(g * d[0], g * d[1], g * d[2], -q * inv)]
    if quadrupole:
        dipole = pseudo[5:8]
        xx, yy, zz, xy, xz, yz = pseudo[8:14]
        md = [xx * d[0] + xy * d[1] + xz * d[2], xy * d[0] + yy * d[1] + yz * d[2], xz * d[0] + yz * d[1] + zz * d[2]]
        pd = dipole[0] * d[0] + dipole[1] * d[1] + dipole[2] * d[2]
        dmd = md[0] * d[0] + md[1] * d[1] + md[2] * d[2]
        trace = xx + yy + zz
        u2 = u * inv_r2  # r^-(s+4)
        g = -s * (s + 2) * pd * u2
        terms.append(tuple(s * dipole[a] * u + g * d[a] for a in range(3)) + (-s * pd * u,))
        g = 0.5 * s * (s + 2) * (trace * u2 - (s + 4) * dmd * u2 * inv_r2)
        terms.append(tuple(s * (s + 2) * md[a] * u2 + g * d[a] for a in range(3))
                     + (-0.5 * (s * (s + 2) * dmd * u2 - s * trace * u),))
    return terms


class Moments(NamedTuple):
    """Moments of a group about ``center``: charge q, dipole p [3], second moment M [3, 3]."""

    charge: jax.Array
    dipole: jax.Array
    second: jax.Array
    center: jax.Array


def _group(positions, charges, center):
    """Pseudo-particle columns of one group, their centre relative to the reference point, and
    that point: the centre of |c| (``center=None``, eq 2.13) or ``center``."""
    positions = jnp.asarray(positions, dtype=float)
    charges = jnp.asarray(charges, dtype=float)
    reference = jnp.zeros(3) if center is None else jnp.asarray(center, dtype=float)
    raw = [jnp.sum(m) for m in raw_moments(list((positions - reference).T), charges)]
    if center is None:
        return pseudo_particles(raw), reference
    # about a given point: the raw moments are the moments (no centre to move to)
    return [jnp.ones(()), raw[0], *jnp.zeros(3), *raw[5:]], reference


def moments(positions, charges, center=None):
    """:class:`Moments` of a group (positions [n, 3] in m, charges [n]) about ``center`` (default:
    its centre of |c|, eq 2.13)."""
    pseudo, reference = _group(positions, charges, center)
    second = jnp.zeros((3, 3))
    for k, (i, j) in enumerate(PAIRS):
        second = second.at[i, j].set(pseudo[8 + k]).at[j, i].set(pseudo[8 + k])
    return Moments(charge=pseudo[1], dipole=jnp.stack(pseudo[5:8]), second=second,
                   center=reference + jnp.stack(pseudo[2:5]))


def terms(target, target_charge, positions, charges, strength, *, center=None, exponent=1.0):
    """Monopole, dipole and quadrupole force contributions of a group on a target particle.

    Args:
      target: [3] position of the target [m]; target_charge: its c_i.
      positions: [n, 3], charges: [n] of the group.
      strength: k of eq 2.1 (k > 0 attracts).
      center: expansion point P; default the centre of |c| (eq 2.13).
      exponent: s of eq 2.1.
    Returns:
      dict with "monopole", "dipole", "quadrupole" forces [3] in [N], their sum "total", and the
      matching potential energies under "potential_monopole", ... [J].
    """
    pseudo, reference = _group(positions, charges, center)
    d = list(jnp.asarray(target, dtype=float) - reference - jnp.stack(pseudo[2:5]))
    r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    coupling = strength * target_charge
    out = {}
    for name, term in zip(("monopole", "dipole", "quadrupole"), expansion(d, r2, pseudo, exponent)):
        out[name] = coupling * jnp.stack(term[:3])
        out[f"potential_{name}"] = coupling * term[3]
    out["total"] = out["monopole"] + out["dipole"] + out["quadrupole"]
    return out


__all__ = ["Moments", "expansion", "moments", "pseudo_particles", "raw_moments", "terms", "translated"]
