"""Boundary conditions as a (displacement, drift) pair, in the jax-md ``space`` spirit.

``periodic``: a rectangular box [0, L) with the minimum-image metric (thesis sec 3.6.5).
``walls``: a rectangular box [0, L] with elastic reflecting walls (sec 3.6.4): a sphere is
reflected when its surface reaches a wall, its normal velocity component reversed.
``open``: free space; ``box`` then only sizes the cell grid used to find contacts (particles may
leave it, the cell hashing wraps, so no contact is missed).
"""

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from granjax._jax_md import space
from granjax._validation import require_choice, require_in_range

KINDS = ("periodic", "walls", "open")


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
        """``displacement(Ra, Rb) -> Ra - Rb`` [m], minimum image when periodic."""
        if self.kind == "periodic":
            return space.periodic(self.box_array)[0]
        return space.free()[0]

    def drift(self, position, velocity, radius, displacement):
        """Move particles by ``displacement`` [N, 3]; returns new positions and velocities."""
        moved = position + displacement
        if self.kind == "periodic":
            return jnp.mod(moved, self.box_array), velocity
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
