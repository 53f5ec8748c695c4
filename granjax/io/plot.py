"""``granjax plot RUN.h5``: a run's observables and one snapshot in a PNG (needs matplotlib).

Panels: the kinetic energy of every member against Haff's law (eq 4.14, with the Enskog
frequency of eq 4.12 at the first record; homogeneous scenes), the collisions per particle
2C/N (eq 4.13), and a snapshot of the first member seen along z, each grain drawn at its size
and coloured by its speed.
"""

import json

import h5py
import numpy as np


def plot_run(path, output=None, *, frame=-1):
    """Draw ``path`` to ``output`` (default: the run's name with .png); returns the PNG path."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import EllipseCollection
    except ImportError:
        raise ValueError("granjax plot needs matplotlib: pip install 'granjax[plots]'") from None
    from granjax.io.export import read_frames
    from granjax.io.h5md import read_observable

    output = output or str(path).removesuffix(".h5") + ".png"
    with h5py.File(path, "r") as f:
        scene = json.loads(f["parameters"].attrs["scene_json"])
    _, time, energy = read_observable(path, "kinetic_energy")
    _, _, collisions = read_observable(path, "collisions")
    energy = energy.reshape(len(time), -1)
    collisions = collisions.reshape(len(time), -1)
    snapshot = read_frames(path, member=0, frames=[frame])[0]
    number = len(snapshot.position)

    figure, (left, middle, right) = plt.subplots(1, 3, figsize=(15, 4.6))
    left.plot(time, energy, lw=1)
    if "particles" in scene:
        haff = _haff(scene, time, energy[0].mean())
        left.plot(time, haff, "k--", lw=1.5, label="Haff, eq 4.14")
        left.legend()
    left.set(xlabel="t [s]", ylabel="E_kin [J]", title="kinetic energy")
    left.set_yscale("log")
    middle.plot(time, 2.0 * collisions / number, lw=1)
    middle.set(xlabel="t [s]", ylabel="2C/N", title="collisions per particle (eq 4.13)")
    speed = np.linalg.norm(snapshot.velocity, axis=1)
    order = np.argsort(snapshot.position[:, 2])  # nearer grains on top
    diameters = 2.0 * snapshot.radius[order]
    grains = EllipseCollection(diameters, diameters, np.zeros(number), units="xy", offsets=snapshot.position[order, :2],
                               offset_transform=right.transData, array=speed[order], cmap="viridis")
    right.add_collection(grains)
    right.set(xlim=(0, snapshot.box[0]), ylim=(0, snapshot.box[1]), aspect="equal", xlabel="x [m]", ylabel="y [m]",
              title=f"member 0 at t = {snapshot.time:.4g} s (seen along z)")
    figure.colorbar(grains, ax=right, label="|v| [m/s]")
    figure.suptitle(str(path))
    figure.tight_layout()
    figure.savefig(output, dpi=120)
    plt.close(figure)
    return output


def _haff(scene, time, initial_energy):
    """Haff's E_kin(t) (eq 4.14) from the stored scene and the first record."""
    from granjax import theory

    p, r = scene["particles"], scene["contact"]["restitution"]
    mass = 4.0 / 3.0 * np.pi * p["radius"] ** 3 * p["density"]
    temperature = 2.0 * initial_energy / (3.0 * p["number"] * mass)
    side = (p["number"] * 4.0 / 3.0 * np.pi * p["radius"] ** 3 / p["volume_fraction"]) ** (1.0 / 3.0)
    frequency = float(theory.enskog_frequency(p["number"] / side**3, p["radius"], temperature, p["volume_fraction"]))
    return np.asarray(theory.haff_energy(time, initial_energy, frequency, r))


__all__ = ["plot_run"]
