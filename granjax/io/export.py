"""Snapshots of a granjax H5MD file in the formats that viewers and analysis tools read.

* ``xyz``: extended XYZ, one file with every frame (OVITO, ASE ``ase.io.read(..., index=":")``,
  MDAnalysis for positions). Columns ``species pos velo radius member``; the comment line holds
  ``Lattice``, ``pbc``, ``Time`` and ``Step``. Species is "X" (ASE's dummy atom): grains are no element.
* ``vtu``: VTK unstructured grid (ParaView), one vertex per particle with point data ``radius``,
  ``velocity`` and ``member``, written by meshio; several frames go to ``OUT_0000.vtu``, ... and
  a ParaView collection ``OUT.pvd`` that gives their times.
* ``lammps-dump``: a LAMMPS text dump (``ITEM: ATOMS id type mol x y z vx vy vz radius``; ``mol`` is
  the ensemble member), for OVITO, MDAnalysis and LAMMPS's own tools.

Every value is in the file's SI units (m, m/s, s): no format here stores units, and a viewer shows
the numbers it is given. Particles of all members are written together, each with its member id,
unless one member is chosen.
"""

import json
import os
import tempfile
from dataclasses import dataclass

import h5py
import numpy as np

FORMATS = ("xyz", "vtu", "lammps-dump")


@dataclass(frozen=True)
class Frame:
    """One snapshot: step, time [s], positions [P, 3] in [m], velocities [P, 3] in [m/s], radii [P] in [m],
    member ids [P], the box edges [3] in [m] and whether it is periodic."""

    step: int
    time: float
    position: np.ndarray
    velocity: np.ndarray
    radius: np.ndarray
    member: np.ndarray
    box: np.ndarray
    periodic: bool


def parse_frames(text):
    """A frame selection from the command line: ':' / '0:10:2' (a slice), '-1', '0,5,9' (indices)."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [int(p) if p.strip() else None for p in text.split(":")]
            if len(parts) > 3:
                raise ValueError
            return slice(*parts)
        return [int(p) for p in text.split(",")]
    except ValueError:
        raise ValueError(f"--frames {text!r} is not a slice or a list of frame numbers; use ':', '-1', '0:10:2' "
                         "or '0,5,9'") from None


def read_frames(path, member=None, frames=slice(None)):
    """The selected :class:`Frame` s of an H5MD file written by granjax (all members, or ``member``)."""
    with h5py.File(path, "r") as f:
        if "particles" not in f or not list(f["particles"]):
            raise ValueError(f"{str(path)!r} has no /particles group: not a granjax H5MD file")
        groups = sorted(f["particles"])
        if member is not None:
            if not 0 <= member < len(groups):
                raise ValueError(f"member = {member} is out of range; allowed: 0 .. {len(groups) - 1} ({path!r} "
                                 f"holds {len(groups)} member(s))")
            chosen = [(member, groups[member])]
        else:
            chosen = list(enumerate(groups))
        first = f[f"particles/{groups[0]}"]
        count = first["position/value"].shape[0]
        indices = list(range(count))
        try:
            selected = indices[frames] if isinstance(frames, slice) else [indices[k] for k in frames]
        except IndexError:
            raise ValueError(f"frames {frames!r}: the file holds {count} frame(s), numbered 0 .. {count - 1} "
                             "(negative numbers count from the end)") from None
        edges = first["box/edges"]
        box = np.asarray(edges["value"][0] if isinstance(edges, h5py.Group) else edges[()], dtype=float)
        periodic = bool(np.all(np.asarray(first["box"].attrs["boundary"]).astype(str) == "periodic"))
        default_radius = _scene_radius(f)
        radii = {g: f[f"particles/{g}/radius"][()] if "radius" in f[f"particles/{g}"] else None for _, g in chosen}
        out = []
        for k in selected:
            pos, vel, rad, mem = [], [], [], []
            for index, group in chosen:
                g = f[f"particles/{group}"]
                pos.append(g["position/value"][k])
                vel.append(g["velocity/value"][k])
                n = pos[-1].shape[0]
                rad.append(radii[group] if radii[group] is not None else np.full(n, default_radius))
                mem.append(np.full(n, index, dtype=np.int64))
            out.append(Frame(int(first["position/step"][k]), float(first["position/time"][k]), np.concatenate(pos),
                             np.concatenate(vel), np.concatenate(rad), np.concatenate(mem), box, periodic))
    return out


def _scene_radius(f):
    """The particle radius from the stored scene (files written before radii were stored)."""
    scene = json.loads(f["parameters"].attrs["scene_json"])
    if "particles" not in scene:  # a flat ring file of granjax before rings were scenes
        return float(scene["ring"]["particle_radius"])
    return float(scene["particles"]["radius"])


def export(path, output, format, *, member=None, frames=slice(None)):
    """Write the selected frames of ``path`` to ``output`` in ``format`` (see the module doc);
    returns the paths written. Each file is written to a temporary name and renamed, so a failed
    export never leaves half a file."""
    if format not in FORMATS:
        raise ValueError(f"format = {format!r} is not allowed; choose one of {list(FORMATS)}")
    folder = os.path.dirname(os.path.abspath(output))
    if not os.path.isdir(folder):
        raise ValueError(f"output {output!r}: folder {folder!r} does not exist")
    selected = read_frames(path, member, frames)
    if not selected:
        raise ValueError(f"frames {frames!r} selects no frame of {path!r}")
    if format == "xyz":
        _atomic(output, lambda handle: _write_xyz(handle, selected))
        return [output]
    if format == "lammps-dump":
        _atomic(output, lambda handle: _write_lammps(handle, selected))
        return [output]
    return _write_vtu_series(output, selected)


def _atomic(output, write, mode="w"):
    folder = os.path.dirname(os.path.abspath(output))
    handle = tempfile.NamedTemporaryFile(mode, dir=folder, prefix=".granjax-", delete=False)
    try:
        with handle:
            write(handle)
        os.replace(handle.name, output)
    except BaseException:
        os.unlink(handle.name)
        raise


def _write_xyz(handle, frames):
    for frame in frames:
        lattice = " ".join(f"{x:.17g}" for x in np.diag(frame.box).ravel())
        pbc = " ".join(["T" if frame.periodic else "F"] * 3)
        handle.write(f"{len(frame.position)}\n")
        handle.write(f'Lattice="{lattice}" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:member:I:1 '
                     f'Time={frame.time:.17g} Step={frame.step} pbc="{pbc}"\n')
        table = np.column_stack([frame.position, frame.velocity, frame.radius, frame.member])
        np.savetxt(handle, table, fmt=["X %.17g"] + ["%.17g"] * 6 + ["%d"])


def _write_lammps(handle, frames):
    for frame in frames:
        bounds = "pp pp pp" if frame.periodic else "ff ff ff"
        handle.write(f"ITEM: TIMESTEP\n{frame.step}\nITEM: NUMBER OF ATOMS\n{len(frame.position)}\n"
                     f"ITEM: BOX BOUNDS {bounds}\n")
        for edge in frame.box:
            handle.write(f"0 {edge:.17g}\n")
        handle.write("ITEM: ATOMS id type mol x y z vx vy vz radius\n")
        ids = np.arange(1, len(frame.position) + 1)
        table = np.column_stack([ids, np.ones_like(ids), frame.member + 1, frame.position, frame.velocity, frame.radius])
        np.savetxt(handle, table, fmt=["%d"] * 3 + ["%.17g"] * 7)


def _write_vtu_series(output, frames):
    import meshio

    stem = output.removesuffix(".vtu")
    names = [output] if len(frames) == 1 else [f"{stem}_{k:04d}.vtu" for k in range(len(frames))]
    for name, frame in zip(names, frames):
        mesh = meshio.Mesh(frame.position, [("vertex", np.arange(len(frame.position))[:, None])],
                           point_data={"radius": frame.radius, "velocity": frame.velocity,
                                       "member": frame.member.astype(np.int32)})
        temporary = os.path.join(os.path.dirname(os.path.abspath(name)), ".granjax-" + os.path.basename(name))
        meshio.write(temporary, mesh, file_format="vtu")
        os.replace(temporary, name)
    if len(frames) == 1:
        return names
    collection = f"{stem}.pvd"
    entries = "\n".join(f'    <DataSet timestep="{frame.time:.17g}" file="{os.path.basename(name)}"/>'
                        for name, frame in zip(names, frames))
    _atomic(collection, lambda handle: handle.write(
        f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n{entries}\n'
        "  </Collection>\n</VTKFile>\n"))
    return names + [collection]


__all__ = ["FORMATS", "Frame", "export", "parse_frames", "read_frames"]
