"""LAMMPS as a peer: the contact step (pair gran/hooke) and the periodic long-range sum
(``kspace_style pppm`` with ``pair_style coul/long``), one MPI rank, on granjax's configurations.

The ``lammps`` wheel (with GRANULAR) needs MPICH's ``libmpi.so.12``, which the ``mpich`` wheel
puts in the environment's ``lib/``; it is loaded here before LAMMPS, so no ``LD_LIBRARY_PATH`` is
needed. Both come with granjax's ``peers`` extra.

The configuration is granjax's: SI units, a periodic cube, spheres of one diameter and mass,
the same positions and velocities, the normal spring k and dashpot gamma of granjax's
calibrated law (LAMMPS takes gamma / m_eff), no tangential force, velocity Verlet
(``fix nve/sphere``) with the same time step and a neighbour list with the same skin, checked
every step. LAMMPS's Hooke law has no clamp (eq 3.10) and no window average, so its
restitution differs slightly (at r = 0.9 by less than 1 %).
"""

import ctypes
import glob
import sys
import time


def _lammps():
    for library in glob.glob(f"{sys.prefix}/lib/libmpi.so.12*"):
        ctypes.CDLL(library, mode=ctypes.RTLD_GLOBAL)
        break
    import lammps

    return lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])


def contact_run(position, velocity, *, box, radius, mass, stiffness, damping, time_step, skin, steps,
                contact_time):
    """Run ``steps`` steps in LAMMPS; returns a dict with the cost of a step without diagnostics
    [s] (``seconds_per_step``: runs of ``steps`` and ``2 steps`` more steps with no compute, no
    fix ave/time and no thermo output, the cost from the difference of their wall times, so that
    each run's set-up cancels), the wall time of the first run with its contact count [s], the
    kinetic energy before and after it [J] and the collisions estimated from the contact time
    (LAMMPS counts no onsets): the sum over steps of the pairs in contact times dt, over
    t_c (1 - t_c / 2T). The factor is the edge of a run of length T that starts without
    contacts: a collision that begins within t_c of its end is counted as an onset but holds
    only part of its t_c inside the run (at a steady rate, on average t_c^2 / 2 of the T t_c)."""
    import numpy as np

    position, velocity = np.asarray(position, float), np.asarray(velocity, float)
    n = len(position)
    lmp = _lammps()
    density = mass / (4.0 / 3.0 * np.pi * radius**3)
    for line in [
        "units si", "atom_style sphere", "boundary p p p", "comm_modify vel yes",
        f"region box block 0 {box} 0 {box} 0 {box}", "create_box 1 box",
    ]:
        lmp.command(line)
    lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, position.ravel().tolist(), velocity.ravel().tolist())
    for line in [
        f"set group all diameter {2 * radius!r}", f"set group all density {density!r}",
        f"pair_style gran/hooke {stiffness!r} 0.0 {damping / (0.5 * mass)!r} 0.0 0.0 0",
        "pair_coeff * *", f"neighbor {skin!r} bin", "neigh_modify delay 0 every 1 check yes",
        "fix integrate all nve/sphere", f"timestep {time_step!r}",
        "compute touching all contact/atom", "compute pairs all reduce sum c_touching",
        f"fix mean all ave/time 1 {steps} {steps} c_pairs", "thermo_style custom step ke f_mean",
        f"thermo {steps}", "run 0",
    ]:
        lmp.command(line)
    before = lmp.get_thermo("ke")
    start = time.perf_counter()
    lmp.command(f"run {steps}")
    seconds = time.perf_counter() - start
    after = lmp.get_thermo("ke")
    touching_pairs = 0.5 * lmp.extract_fix("mean", 0, 0)  # contact/atom counts each pair twice
    for line in ["unfix mean", "uncompute pairs", "uncompute touching", "thermo_style custom step", "thermo 0"]:
        lmp.command(line)
    walls = []
    for length in (steps, 2 * steps):
        began = time.perf_counter()
        lmp.command(f"run {length}")
        walls.append(time.perf_counter() - began)
    lmp.close()
    return {"seconds": seconds, "seconds_per_step": (walls[1] - walls[0]) / steps,
            "kinetic_energy_before": before, "kinetic_energy_after": after,
            "collisions": touching_pairs * steps * time_step / (contact_time * (1.0 - contact_time / (2.0 * steps * time_step)))}


def pppm_forces(position, charges, *, box, cutoff, accuracy, evaluations):
    """Periodic 1/r forces of LAMMPS's PPPM (``pair_style coul/long`` within ``cutoff`` [m] plus
    ``kspace_style pppm accuracy``), one rank: (seconds per force evaluation, forces [N, 3] for
    charges c_i and k = -1, i.e. ``F_i = sum_j c_i c_j r_ij / r^3`` over images with a
    neutralising background, ordered as ``position``).

    LAMMPS works in its SI Coulomb units (F = qqr2e q_i q_j / r^2) and measures ``accuracy``
    against the force of two elementary charges 1 Angstrom apart; the charges are scaled to
    q_i = c_i e d / (1 Angstrom), d = box / N^(1/3) the mean spacing, so that ``accuracy`` is
    relative to the force of two of our charges one spacing apart, and the forces scaled back. Without an integrator fix the atoms do not move, so ``run K`` is K force evaluations
    on the same neighbour list; the time is the median of 3 such runs, over K."""
    import statistics

    import numpy as np

    position = np.asarray(position, float)
    n = len(position)
    lmp = _lammps()
    for line in ["units si", "atom_style charge", "boundary p p p", f"region box block 0 {box!r} 0 {box!r} 0 {box!r}",
                 "create_box 1 box", "mass 1 1.0"]:
        lmp.command(line)
    lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, position.ravel().tolist())
    charge = lmp.numpy.extract_atom("q")[:n]
    ids = lmp.numpy.extract_atom("id")[:n]
    unit = lmp.extract_global("qelectron") * box / n ** (1.0 / 3.0) / lmp.extract_global("angstrom")
    charge[:] = unit * np.asarray(charges, float)[ids - 1]
    for line in [f"pair_style coul/long {cutoff!r}", "pair_coeff * *", f"kspace_style pppm {accuracy!r}",
                 f"neighbor {0.05 * cutoff!r} bin", "neigh_modify every 1 delay 0 check yes", "thermo 0", "run 0"]:
        lmp.command(line)
    ids = np.array(lmp.numpy.extract_atom("id")[:n], copy=True)
    force = np.empty((n, 3))
    force[ids - 1] = lmp.numpy.extract_atom("f")[:n] / (lmp.extract_global("qqr2e") * unit**2)
    samples = []
    for _ in range(3):
        start = time.perf_counter()
        lmp.command(f"run {evaluations} pre no post no")
        samples.append((time.perf_counter() - start) / evaluations)
    lmp.close()
    return statistics.median(samples), force
