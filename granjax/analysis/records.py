"""What a run records: the observables of each member at each record time, and their units.

:data:`OBSERVABLES` names every recorded series with its H5MD unit; :func:`observe` computes
them for one member; :class:`Records` holds the series of a run (member axis first) and is what
:func:`granjax.run` returns and :mod:`granjax.io.h5md` writes and reads back.
"""

from dataclasses import dataclass

import jax
import numpy as np

from granjax.analysis import observables

OBSERVABLES = {
    "kinetic_energy": "J",
    "temperature": "m2 s-2",
    "collisions": "",
    "momentum": "kg m s-1",
    "elastic_energy": "J",
    "potential_energy": "J",
    "external_energy": "J",
}


def observe(state):
    """Observables of one member (scalars, momentum [3])."""
    return {
        "kinetic_energy": observables.kinetic_energy(state.velocity, state.mass),
        "temperature": observables.granular_temperature(state.velocity, state.mass),
        "collisions": state.collisions,
        "momentum": observables.momentum(state.velocity, state.mass),
        "elastic_energy": state.elastic_energy,
        "potential_energy": state.potential_energy,
        "external_energy": state.external_energy,
    }


@dataclass
class Records:
    """Time series recorded during a run.

    Attributes:
      time: [T] times [s]; step: [T] step numbers.
      values: name -> array [M, T, ...] (member first); names and units in ``OBSERVABLES``.
      number: particles per member N.
    """

    time: np.ndarray
    step: np.ndarray
    values: dict
    number: int

    def __getitem__(self, name):
        return self.values[name]

    def mean(self, name):
        """Ensemble mean of an observable, [T, ...]."""
        return np.mean(self.values[name], axis=0)

    def concatenate(self, other):
        values = {k: np.concatenate([self.values[k], other.values[k]], axis=1) for k in self.values}
        return Records(np.concatenate([self.time, other.time]), np.concatenate([self.step, other.step]), values, self.number)

    @classmethod
    def from_states(cls, states):
        values = {k: np.asarray(v)[:, None] for k, v in jax.vmap(observe)(states).items()}
        return cls(np.asarray(states.time[:1]), np.asarray(states.step[:1]), values, int(states.position.shape[1]))
