"""Checkpoints: the full ensemble state and neighbour lists, written atomically.

A checkpoint is an ``.npz`` file written to a temporary name and renamed over the old one
(``os.replace`` is atomic on POSIX), so a run killed at any moment leaves either the previous
or the new checkpoint, never a torn one. The neighbour lists (the contacts' and a long-range
term's pair lists) are stored with their capacities, so a resumed run continues bit for bit
like an uninterrupted one.

Integrity: the ``.npz`` is a zip archive holding one ``.npy`` member per array, each with its
CRC-32. :func:`load_checkpoint` reads every member, so a checkpoint cut short (no zip directory)
or with any byte of an array changed (a CRC mismatch) is refused as damaged
(:class:`CheckpointError`), naming the member; a resumed run also checks that its H5MD file
reaches the checkpoint's step (:func:`granjax.runner.resume_from`).
"""

import dataclasses
import importlib
import os
import zipfile

import numpy as np


def save_checkpoint(path, *, states, neighbors, meta):
    """Write ``states`` (pytree), the neighbour-list arrays and ``meta`` (dict of scalars)."""
    arrays = {f"state/{k}": np.asarray(v) for k, v in _fields(states).items()}
    arrays["neighbors/idx"] = np.asarray(neighbors.idx)
    arrays["neighbors/reference_position"] = np.asarray(neighbors.reference_position)
    arrays["neighbors/slots"] = np.asarray(getattr(neighbors.candidates, "slots", -1))
    arrays["neighbors/touching"] = np.asarray(neighbors.touching)
    arrays["neighbors/near"] = np.asarray(neighbors.near)
    arrays["neighbors/near_touching"] = np.asarray(neighbors.near_touching)
    arrays["neighbors/reach_left"] = np.asarray(neighbors.reach_left)
    if neighbors.long_range is not None:  # a long-range term's state: a dataclass of arrays
        kind = type(neighbors.long_range)
        arrays["meta/long_range_state_type"] = np.asarray(f"{kind.__module__}:{kind.__qualname__}")
        for key, value in _fields(neighbors.long_range).items():
            arrays[f"neighbors/long_range/{key}"] = np.asarray(value)
    for key, value in meta.items():
        arrays[f"meta/{key}"] = np.asarray(value)
    temporary = f"{path}.tmp"
    try:
        with open(temporary, "wb") as handle:
            np.savez(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())
    except OSError:  # a full disk: the previous checkpoint stays, the torn temporary goes
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
    os.replace(temporary, path)


class CheckpointError(ValueError):
    """A checkpoint that cannot be read back whole: cut short, or with a CRC mismatch."""


def load_checkpoint(path):
    """Return (state fields dict, neighbour arrays dict, meta dict) from :func:`save_checkpoint`;
    :class:`CheckpointError` when the file is damaged (every array's CRC-32 is checked)."""
    groups = {"state": {}, "neighbors": {}, "meta": {}}
    try:
        with np.load(path) as data:
            for key in data.files:
                group, name = key.split("/", 1)
                groups[group][name] = data[key]
    except FileNotFoundError:
        raise
    except (zipfile.BadZipFile, ValueError, EOFError, KeyError, OSError) as error:
        cause = str(error)
        if "CRC" in cause:
            cause = f"CRC mismatch in {cause.rsplit(' ', 1)[-1]}"
        elif "not a zip file" in cause:
            cause = "cut short: no zip directory"
        raise CheckpointError(f"checkpoint {str(path)!r} is damaged ({cause})") from None
    meta = {k: v.item() if v.ndim == 0 else v for k, v in groups["meta"].items()}
    return groups["state"], groups["neighbors"], meta


def _fields(states):
    return {f.name: getattr(states, f.name) for f in dataclasses.fields(states)}



def save_run(path, states, neighbors, done, identity, integrator, extra=None):
    """Checkpoint a run after ``done`` accepted records: its states, lists, what its long-range
    term needs to continue (:meth:`~granjax.forces.term.LongRangeTerm.checkpoint_state`: the
    structure and the capacity it had grown to), ``identity`` (a string the resuming run
    must match) and a driver's ``extra`` arrays (returned with the meta by :func:`restore_run`)."""
    meta = {"records_done": done, "scene": identity, **integrator.force_fn.checkpoint_state(), **(extra or {})}
    save_checkpoint(path, states=states, neighbors=neighbors, meta=meta)


def restore_run(path, search, same_run):
    """(states, contact lists, meta) of a :func:`save_run` checkpoint whose identity
    ``same_run(recorded)`` accepts (the string :func:`save_run` recorded): the lists rebuilt by
    ``search`` (a :class:`~granjax.contact.neighbors.ContactSearch`) with the capacities the
    checkpointed run had; ``meta["records_done"]`` and the long-range term's state, from which its
    ``resumed`` builds it back (:func:`granjax.runner.resume_from`)."""
    import jax.numpy as jnp

    from granjax.state import ParticleState

    fields, arrays, meta = load_checkpoint(path)
    if not same_run(str(meta["scene"])):
        raise ValueError(f"resume: checkpoint {path!r} belongs to a different scene; start a new run instead")
    states = ParticleState(**{k: jnp.asarray(v) for k, v in fields.items()})
    if "touching" not in arrays:
        raise ValueError(f"resume: checkpoint {path!r} was written by an earlier granjax (no contact flags); "
                         "start a new run instead")
    neighbors = search.allocate_ensemble(jnp.asarray(arrays["reference_position"]), states.radius,
                                         near_capacity=int(arrays["near"].shape[-1]))
    candidates = neighbors.candidates
    if not search.brute_force:
        # a checkpoint from before the cell lists of granjax.contact.cell_list holds no slots: the
        # fresh allocation's serve (they bound the candidates a rebuild examines, not its result)
        slots = int(arrays["slots"]) if "slots" in arrays else candidates.slots
        candidates = dataclasses.replace(candidates, idx=jnp.asarray(arrays["idx"]),
                                         reference_position=jnp.asarray(arrays["reference_position"]), slots=slots)
    neighbors = neighbors.set(candidates=candidates, touching=jnp.asarray(arrays["touching"]))
    if "reach_left" in arrays:
        neighbors = neighbors.set(near=jnp.asarray(arrays["near"]), near_touching=jnp.asarray(arrays["near_touching"]),
                                  reach_left=jnp.asarray(arrays["reach_left"]))
    # an older checkpoint's touching flags are complete: its next evaluation passes over all candidates
    carried = {k.split("/", 1)[1]: jnp.asarray(v) for k, v in arrays.items() if k.startswith("long_range/")}
    # checkpoints that name no type came from P3M and PME, whose state is their pair list
    kind = meta.pop("long_range_state_type", "granjax.forces.screened:PairList")
    if carried:
        module, name = kind.split(":")
        neighbors = neighbors.set(long_range=getattr(importlib.import_module(module), name)(**carried))
    return states, neighbors, meta
