"""Boundary conditions as a (displacement, drift) pair, in the jax-md ``space`` spirit.

``periodic``: a rectangular box [0, L) with the minimum-image metric (thesis sec 3.6.5).
``walls``: a rectangular box [0, L] with elastic reflecting walls (sec 3.6.4): a sphere is
reflected when its surface reaches a wall, its normal velocity component reversed.
``open``: free space; ``box`` then only sizes the cell grid used to find contacts (particles may
leave it, the cell hashing wraps, so no contact is missed).

Periodic wrapping uses :func:`wrap` rather than ``jnp.mod``: the same numbers, bit for bit, for
everything a step produces (positions inside the box, displacements shorter than the box), at a
sixth of the cost (``fmod`` is a loop in libm; here it is two compares and an add).
"""

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from granjax._validation import require_choice, require_in_range

KINDS = ("periodic", "walls", "open")


def wrap(value, side):
    """``value`` mapped into [0, side): equal to ``jnp.mod(value, side)`` bit for bit for value in
    [-side, 2 side), the only values a periodic step produces (positions moved by less than a box
    edge, ``displacement + side/2`` of two positions inside the box)."""
    return jnp.where(value < 0.0, value + side, jnp.where(value >= side, value - side, value))


def squared_length(vector):
    """|v|^2 of vectors [..., 3], summed component by component: the same bits as
    ``jnp.sum(v**2, axis=-1)``, but an element-wise kernel that fuses with its neighbours, where
    XLA's CPU backend hands a reduction over a length-3 axis to a library call costing ~15 ns
    an element."""
    return vector[..., 0] ** 2 + vector[..., 1] ** 2 + vector[..., 2] ** 2


def length(vector):
    """|v| of vectors [..., 3], with jax-md's ``space.distance`` zero-length guard (a finite
    gradient at v = 0)."""
    square = squared_length(vector)
    positive = square > 0.0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, square, 0.0)), 0.0)


def dot(a, b):
    """a . b of vectors [..., 3], component by component (see :func:`squared_length`)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def minimum_image(separation, side):
    """Minimum-image separation [m] of two positions inside a periodic box of edges ``side``:
    jax-md's ``space.periodic`` displacement, ``mod(dR + side/2, side) - side/2``, via :func:`wrap`."""
    return wrap(separation + 0.5 * side, side) - 0.5 * side


@dataclass(frozen=True)
class Boundary:
    """Static boundary description (hashable: it fixes compiled code).

    Attributes:
      kind: "periodic", "walls" or "open".
      box: edge lengths (Lx, Ly, Lz) [m].
    """

    kind: str
    box: tuple

    def __post_init__(self):
        require_choice("boundary.kind", self.kind, KINDS)
        box = tuple(float(x) for x in np.broadcast_to(np.asarray(self.box, dtype=float), (3,)))
        require_in_range("boundary.box", box, 0.0, low_open=True)
        object.__setattr__(self, "box", box)

    @property
    def box_array(self):
        return jnp.asarray(self.box)

    @property
    def volume(self):
        return float(np.prod(self.box))

    def displacement_fn(self):
        """``displacement(Ra, Rb) -> Ra - Rb`` [m], minimum image when periodic (both inside the
        box); it broadcasts, so it takes single vectors [3] or arrays of them [..., 3] alike."""
        side = self.box_array if self.kind == "periodic" else None

        def displacement(a, b, **unused_kwargs):  # jax-md passes keywords such as t
            return a - b if side is None else minimum_image(a - b, side)

        return displacement

    def drift(self, position, velocity, radius, displacement):
        """Move particles by ``displacement`` [N, 3]; returns new positions and velocities."""
        moved = position + displacement
        if self.kind == "periodic":
            return wrap(moved, self.box_array), velocity
        if self.kind == "open":
            return moved, velocity
        low = radius[:, None]
        high = self.box_array - radius[:, None]
        below = moved < low
        above = moved > high
        reflected = jnp.where(below, 2.0 * low - moved, jnp.where(above, 2.0 * high - moved, moved))
        return reflected, jnp.where(below | above, -velocity, velocity)

    def contains(self, position):
        """True where a position lies inside the box (always true for open space)."""
        if self.kind == "open":
            return np.ones(len(position), bool)
        position = np.asarray(position)
        return np.all((position >= 0.0) & (position <= np.asarray(self.box)), axis=1)
