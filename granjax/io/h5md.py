"""HDF5 output in the H5MD 1.1 layout (readable by MDAnalysis and other H5MD tools).

Layout:
  /h5md                 version [1, 1]; author, creator (granjax, its version, and ``machines``: the JSON
                        list of the machine records, :func:`granjax.runtime.host.machine`, of the hosts
                        that wrote the file, one more for each resume on another host)
  /parameters           the scene as attributes per section, plus its TOML-equivalent JSON
  /observables/NAME     step [T], time [T] (s), value [T] or [T, M] for M ensemble members
  /particles/GROUP      box (boundary; edges {step, time, value [F, 3]}), position/velocity {step, time, value [F, N, 3]},
                        radius [N] (time-independent); GROUP = "all" for one member,
                        "member_000".. for an ensemble

Units follow H5MD's unit module in SI: "m", "s", "m s-1", "m2 s-2", "kg m s-1", "J". MDAnalysis's
H5MD reader knows no SI length, so :func:`granjax.io.mdanalysis.universe` registers it there
(dropping the unit attributes would make every reader take metres for its own default unit).

Every append opens the file, extends the resizable datasets, flushes and closes it, so a run
killed between appends leaves a complete, readable file holding every block written so far.
"""

import json

import h5py
import numpy as np

from granjax.analysis.records import OBSERVABLES
from granjax.runtime.host import machine

_UNITS = {"position": "m", "velocity": "m s-1"}


class H5MDWriter:
    """Appends records and snapshots of an ensemble of ``members`` runs of ``number`` particles."""

    def __init__(self, path, *, scene, boundary, members, number, version, radius=None):
        """``radius`` [M, N] particle radii [m], stored per member group."""
        self.path = str(path)
        self.members = members
        self.number = number
        self.box = np.asarray(boundary.box, dtype=float)
        with h5py.File(self.path, "w") as f:
            h5md = f.create_group("h5md")
            h5md.attrs["version"] = np.array([1, 1], dtype=np.int32)
            h5md.create_group("author").attrs["name"] = "granjax user"
            creator = h5md.create_group("creator")
            creator.attrs["name"] = "granjax"
            creator.attrs["version"] = version
            creator.attrs["machines"] = json.dumps([machine()])
            parameters = f.create_group("parameters")
            parameters.attrs["scene_json"] = json.dumps(scene.to_dict())
            parameters.attrs["granjax_version"] = version
            for section, values in scene.to_dict().items():
                group = parameters.create_group(section)
                for key, value in values.items():
                    group.attrs[key] = value
            for name, unit in OBSERVABLES.items():
                shape = (3,) if name == "momentum" else ()
                self._create_series(f, f"observables/{name}", shape if members == 1 else (members,) + shape, unit)
            for group in self.particle_groups:
                box = f.create_group(f"particles/{group}/box")
                box.attrs["dimension"] = 3
                kind = "periodic" if boundary.kind == "periodic" else "none"
                box.attrs["boundary"] = np.array([kind] * 3, dtype=h5py.string_dtype())
                # time-dependent in form (one row per frame), as MDAnalysis's reader requires
                self._create_series(f, f"particles/{group}/box/edges", (3,), "m")
                for name in ("position", "velocity"):
                    self._create_series(f, f"particles/{group}/{name}", (number, 3), _UNITS[name])
            if radius is not None:
                for group, values in zip(self.particle_groups, np.asarray(radius, dtype=float)):
                    f.create_dataset(f"particles/{group}/radius", data=values).attrs["unit"] = "m"

    @classmethod
    def reopen(cls, path, *, members, number):
        """Writer appending to an existing file (to resume a run)."""
        writer = cls.__new__(cls)
        writer.path, writer.members, writer.number = str(path), members, number
        with h5py.File(writer.path, "a") as f:
            writer.box = f[f"particles/{writer.particle_groups[0]}/box/edges/value"][0]
            creator = f["h5md/creator"]
            hosts = json.loads(creator.attrs.get("machines", "[]"))
            if not hosts or hosts[-1] != machine():
                creator.attrs["machines"] = json.dumps(hosts + [machine()])
        return writer

    @property
    def particle_groups(self):
        return ["all"] if self.members == 1 else [f"member_{k:03d}" for k in range(self.members)]

    @staticmethod
    def _create_series(f, path, shape, unit):
        group = f.create_group(path)
        group.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,))
        group.create_dataset("time", shape=(0,), maxshape=(None,), dtype=float, chunks=(1024,)).attrs["unit"] = "s"
        chunk = (max(1, min(1024, 2**17 // max(1, int(np.prod(shape))))),) + tuple(shape)  # ~1 MiB chunks
        value = group.create_dataset("value", shape=(0,) + tuple(shape), maxshape=(None,) + tuple(shape), dtype=float, chunks=chunk)
        if unit:
            value.attrs["unit"] = unit

    def append_records(self, records):
        """Append a :class:`granjax.analysis.records.Records` block (values [M, T, ...])."""
        with h5py.File(self.path, "a") as f:
            for name in OBSERVABLES:
                value = np.moveaxis(np.asarray(records[name], dtype=float), 0, 1)
                if self.members == 1:
                    value = value[:, 0]
                _extend(f[f"observables/{name}"], records.step, records.time, value)
            f.flush()

    def append_snapshot(self, step, time, position, velocity):
        """Append one frame: position and velocity [M, N, 3]."""
        with h5py.File(self.path, "a") as f:
            for k, group in enumerate(self.particle_groups):
                _extend(f[f"particles/{group}/position"], [step], [time], np.asarray(position[k])[None])
                _extend(f[f"particles/{group}/velocity"], [step], [time], np.asarray(velocity[k])[None])
                _extend(f[f"particles/{group}/box/edges"], [step], [time], self.box[None])
            f.flush()

    def truncate(self, step):
        """Drop everything recorded after ``step`` (a resume recomputes it)."""
        with h5py.File(self.path, "a") as f:
            def visit(_, obj):
                if isinstance(obj, h5py.Group) and "step" in obj and "value" in obj:
                    keep = int(np.searchsorted(obj["step"][:], step, side="right"))
                    for key in ("step", "time", "value"):
                        obj[key].resize(keep, axis=0)
            f.visititems(visit)


def _extend(group, step, time, value):
    start = group["step"].shape[0]
    count = len(step)
    for key, data in (("step", np.asarray(step, dtype=np.int64)), ("time", np.asarray(time, dtype=float)), ("value", value)):
        group[key].resize(start + count, axis=0)
        group[key][start:] = data


def read_observable(path, name):
    """(step, time, value) arrays of ``/observables/name`` in an H5MD file."""
    with h5py.File(path, "r") as f:
        group = f[f"observables/{name}"]
        return group["step"][:], group["time"][:], group["value"][:]


def read_scene(path):
    """The :class:`~granjax.scenes.scene.Scene` an H5MD file written by granjax was run with
    (``/parameters``' JSON: the resolved scene, long-range choices filled in)."""
    from granjax.scenes.scene import Scene

    with h5py.File(path, "r") as f:
        return Scene.from_dict(json.loads(f["parameters"].attrs["scene_json"]))


def read_records(path, number):
    """All observables of an H5MD file written by granjax, as :class:`~granjax.analysis.records.Records`
    (values member first)."""
    from granjax.analysis.records import Records

    values = {}
    for name in OBSERVABLES:
        step, time, value = read_observable(path, name)
        values[name] = value[None] if value.ndim == (2 if name == "momentum" else 1) else np.moveaxis(value, 1, 0)
    return Records(time, step, values, number)


def read_snapshots(path):
    """Every stored frame as (time, positions [M, N, 3], velocities [M, N, 3]), in order."""
    with h5py.File(path, "r") as f:
        groups = sorted(f["particles"])
        times = f[f"particles/{groups[0]}/position/time"][:]
        position = np.stack([f[f"particles/{g}/position/value"][:] for g in groups], axis=1)
        velocity = np.stack([f[f"particles/{g}/velocity/value"][:] for g in groups], axis=1)
    return [(float(t), position[k], velocity[k]) for k, t in enumerate(times)]
