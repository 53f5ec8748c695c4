"""Checkpoints: the full ensemble state and neighbour lists, written atomically.

A checkpoint is an ``.npz`` file written to a temporary name and renamed over the old one
(``os.replace`` is atomic on POSIX), so a run killed at any moment leaves either the previous
or the new checkpoint, never a torn one. The neighbour lists are stored with their capacities,
so a resumed run continues bit for bit like an uninterrupted one.
"""

import dataclasses
import os

import numpy as np


def save_checkpoint(path, *, states, neighbors, meta):
    """Write ``states`` (pytree), the neighbour-list arrays and ``meta`` (dict of scalars)."""
    arrays = {f"state/{k}": np.asarray(v) for k, v in _fields(states).items()}
    arrays["neighbors/idx"] = np.asarray(neighbors.idx)
    arrays["neighbors/reference_position"] = np.asarray(neighbors.reference_position)
    arrays["neighbors/cell_list_capacity"] = np.asarray(-1 if getattr(neighbors, "cell_list_capacity", None) is None else neighbors.cell_list_capacity)
    for key, value in meta.items():
        arrays[f"meta/{key}"] = np.asarray(value)
    temporary = f"{path}.tmp"
    with open(temporary, "wb") as handle:
        np.savez(handle, **arrays)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def load_checkpoint(path):
    """Return (state fields dict, neighbour arrays dict, meta dict) from :func:`save_checkpoint`."""
    with np.load(path) as data:
        groups = {"state": {}, "neighbors": {}, "meta": {}}
        for key in data.files:
            group, name = key.split("/", 1)
            groups[group][name] = data[key]
    meta = {k: v.item() if v.ndim == 0 else v for k, v in groups["meta"].items()}
    return groups["state"], groups["neighbors"], meta


def _fields(states):
    return {f.name: getattr(states, f.name) for f in dataclasses.fields(states)}

