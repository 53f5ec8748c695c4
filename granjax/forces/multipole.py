"""Multipole expansion of the 1/r^s interaction of a group of charges (thesis sec 2.3, appendix B).

Moments of a group ``alpha`` of charges c_j at r_j, about a point P (eq 2.13 puts P at the centre
of |c|, ``R = sum |c_j| r_j / sum |c_j|``):

    total charge    q     = sum c_j
    dipole          p     = sum c_j (r_j - P)
    second moment   M     = sum c_j (r_j - P)(r_j - P)^T

With ``d = r_i - P`` the interaction energy of a target charge c_i with the group,
``phi = -k c_i sum_j c_j / |d - rho_j|^s``, expands to (Taylor series of B.2, grouped by order)

    phi = -k c_i [ q/d^s + s p.d/d^(s+2) + (s(s+2) d.M.d/d^(s+4) - s tr(M)/d^(s+2)) / 2 + ... ]

the monopole, dipole and quadrupole terms of eq 2.14 / B.3 (written there for s = 1), and the
force on i is ``F = -grad_d phi``. The dipole vanishes about the centre of |c| when all charges
share a sign, not otherwise (Table 2.1, cases 2, 3, 5): it is always kept here.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp


class Moments(NamedTuple):
    """Moments of a group about ``center``: charge q, dipole p [3], second moment M [3, 3]."""

    charge: jax.Array
    dipole: jax.Array
    second: jax.Array
    center: jax.Array


def center_of_abs_charge(positions, charges):
    """Centre of |c| of a group (eq 2.13) [m]; positions [n, 3], charges [n]."""
    weight = jnp.abs(charges)
    return jnp.sum(weight[:, None] * positions, axis=0) / jnp.sum(weight)


def moments(positions, charges, center=None):
    """:class:`Moments` of a group about ``center`` (default: its centre of |c|, eq 2.13)."""
    positions = jnp.asarray(positions, dtype=float)
    charges = jnp.asarray(charges, dtype=float)
    center = center_of_abs_charge(positions, charges) if center is None else jnp.asarray(center, dtype=float)
    rho = positions - center
    return Moments(
        charge=jnp.sum(charges),
        dipole=jnp.sum(charges[:, None] * rho, axis=0),
        second=jnp.einsum("j,ja,jb->ab", charges, rho, rho),
        center=center,
    )


def potential_terms(offset, group, exponent=1.0):
    """The three bracketed terms of the expansion at ``offset`` = r_i - P (without -k c_i).

    Returns (monopole, dipole, quadrupole) [charge / m^s].
    """
    d2 = jnp.sum(offset**2)
    s = exponent
    inv = d2 ** (-0.5 * s)
    monopole = group.charge * inv
    dipole = s * jnp.dot(group.dipole, offset) * inv / d2
    quadrupole = 0.5 * (
        s * (s + 2.0) * jnp.dot(offset, group.second @ offset) * inv / d2**2 - s * jnp.trace(group.second) * inv / d2
    )
    return monopole, dipole, quadrupole


def forces_and_potentials(offset, group, target_charge, strength, exponent=1.0):
    """Monopole, dipole and quadrupole contributions to force [3] and potential energy.

    Returns ``(forces [3 terms, 3], potentials [3 terms])`` with phi = -k c_i (term) and
    F = -grad phi; ``strength`` is k (k > 0 attracts).
    """

    def energies(d):
        return -strength * target_charge * jnp.stack(potential_terms(d, group, exponent))

    potentials = energies(offset)
    forces = -jax.jacfwd(energies)(offset)
    return forces, potentials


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
    group = moments(positions, charges, center)
    forces, potentials = forces_and_potentials(jnp.asarray(target, float) - group.center, group, target_charge, strength, exponent)
    out = {name: forces[k] for k, name in enumerate(("monopole", "dipole", "quadrupole"))}
    out["total"] = jnp.sum(forces, axis=0)
    for k, name in enumerate(("monopole", "dipole", "quadrupole")):
        out[f"potential_{name}"] = potentials[k]
    return out
