"""LAMMPS as a peer: the contact step (pair gran/hooke) and the periodic long-range sum
(``kspace_style pppm`` with ``pair_style coul/long``), each on one or more MPI ranks, on
granjax's configurations.

LAMMPS runs as the ``lammps`` wheel's ``lmp`` under the ``mpich`` wheel's ``mpirun`` (one OpenMP
thread a rank), both from granjax's ``peers`` extra, on an input script written here and a data
file of granjax's positions; it is timed from its own "Loop time" lines.

The contact configuration is granjax's: SI units, a periodic cube, spheres of one diameter and
mass, the same positions and velocities, the normal spring k and dashpot gamma of granjax's
calibrated law (LAMMPS takes gamma / m_eff), no tangential force, velocity Verlet
(``fix nve/sphere``) with the same time step and a neighbour list with the same skin, checked
every step. LAMMPS's Hooke law has no clamp (eq 3.10) and no window average, so its
restitution differs slightly (at r = 0.9 by less than 1 %).
"""

import sys

# LAMMPS's "si" units (src/update.cpp): the Coulomb constant, the elementary charge and the
# Angstrom that its PPPM accuracy refers to
_QQR2E, _ELEMENTARY_CHARGE, _ANGSTROM = 8.9876e9, 1.6021765e-19, 1.0e-10


def run_script(script, ranks=1, files=(), read=()):
    """Run the LAMMPS input ``script`` with the environment's ``lmp`` on ``ranks`` MPI ranks
    (MPICH's ``mpirun``, one OpenMP thread a rank) in a scratch folder that holds ``files``
    ({name: text}); returns {"screen": its screen output, name: text of each file in ``read``
    that the script wrote}. A failed run raises with LAMMPS's last lines."""
    import os
    import pathlib
    import subprocess
    import tempfile

    binaries = pathlib.Path(sys.prefix) / "bin"
    with tempfile.TemporaryDirectory() as folder:
        for name, text in {**dict(files), "in.granjax": script}.items():
            (pathlib.Path(folder) / name).write_text(text)
        done = subprocess.run([str(binaries / "mpirun"), "-np", str(ranks), str(binaries / "lmp"), "-in", "in.granjax",
                               "-log", "none", "-nocite"], cwd=folder, capture_output=True, text=True,
                              env={**os.environ, "OMP_NUM_THREADS": "1"})
        if done.returncode:
            raise RuntimeError(f"LAMMPS on {ranks} rank(s) failed: {(done.stdout + done.stderr)[-2000:]}")
        return {"screen": done.stdout, **{name: (pathlib.Path(folder) / name).read_text() for name in read}}


def _printed(output, name):
    """The numbers LAMMPS printed on lines ``granjax <name> <value>``, in order."""
    return [float(line.split()[2]) for line in output.splitlines() if line.startswith(f"granjax {name} ")]


def _loop_times(output):
    """The seconds of every ``run`` in LAMMPS's screen output, in order."""
    return [float(line.split()[3]) for line in output.splitlines() if line.startswith("Loop time of")]


def contact_run(position, velocity, *, box, radius, mass, stiffness, damping, time_step, skin, steps,
                contact_time, ranks=1):
    """Run ``steps`` steps in LAMMPS on ``ranks`` MPI ranks; returns a dict with the cost of a
    step without diagnostics [s] (``seconds_per_step``: runs of ``steps`` and ``2 steps`` more
    steps with no compute, no fix ave/time and no thermo output, the cost from the difference of
    their loop times, so that what does not scale with the steps cancels), the loop time of the
    first run with its contact count [s], the kinetic energy before and after it [J] and the
    collisions estimated from the contact time (LAMMPS counts no onsets): the sum over steps of
    the pairs in contact times dt, over t_c (1 - t_c / 2T). The factor is the edge of a run of
    length T that starts without contacts: a collision that begins within t_c of its end is
    counted as an onset but holds only part of its t_c inside the run (at a steady rate, on
    average t_c^2 / 2 of the T t_c)."""
    import numpy as np

    position, velocity = np.asarray(position, float), np.asarray(velocity, float)
    n = len(position)
    density = mass / (4.0 / 3.0 * np.pi * radius**3)
    ids = np.arange(1, n + 1)
    atoms = "\n".join(f"{i} 1 {2 * radius:.17g} {density:.17g} {x:.17g} {y:.17g} {z:.17g}"
                      for i, (x, y, z) in zip(ids, position))
    speeds = "\n".join(f"{i} {x:.17g} {y:.17g} {z:.17g} 0 0 0" for i, (x, y, z) in zip(ids, velocity))
    data = (f"granjax configuration\n\n{n} atoms\n1 atom types\n0 {box:.17g} xlo xhi\n0 {box:.17g} ylo yhi\n"
            f"0 {box:.17g} zlo zhi\n\nAtoms # sphere\n\n{atoms}\n\nVelocities\n\n{speeds}\n")
    script = "\n".join([
        "units si", "atom_style sphere", "boundary p p p", "comm_modify vel yes", "read_data granjax.data",
        f"pair_style gran/hooke {stiffness:.17g} 0.0 {damping / (0.5 * mass):.17g} 0.0 0.0 0",
        "pair_coeff * *", f"neighbor {skin:.17g} bin", "neigh_modify delay 0 every 1 check yes",
        "fix integrate all nve/sphere", f"timestep {time_step:.17g}",
        "compute touching all contact/atom", "compute pairs all reduce sum c_touching",
        f"fix mean all ave/time 1 {steps} {steps} c_pairs", "thermo_style custom step ke f_mean",
        f"thermo {steps}", "run 0", 'print "granjax kinetic $(ke:%.17g)"',
        f"run {steps}", 'print "granjax kinetic $(ke:%.17g)"', 'print "granjax pairs $(f_mean:%.17g)"',
        "unfix mean", "uncompute pairs", "uncompute touching", "thermo_style custom step", "thermo 0",
        f"run {steps}", f"run {2 * steps}", "",
    ])
    output = run_script(script, ranks, {"granjax.data": data})["screen"]
    before, after = _printed(output, "kinetic")
    touching_pairs = 0.5 * _printed(output, "pairs")[0]  # contact/atom counts each pair twice
    with_count, single, double = _loop_times(output)[1:]  # the first is the run 0
    return {"seconds": with_count, "seconds_per_step": (double - single) / steps, "ranks": ranks,
            "kinetic_energy_before": before, "kinetic_energy_after": after,
            "collisions": touching_pairs * steps * time_step / (contact_time * (1.0 - contact_time / (2.0 * steps * time_step)))}


def pppm_forces(position, charges, *, box, cutoff, accuracy, evaluations, ranks=1):
    """Periodic 1/r forces of LAMMPS's PPPM (``pair_style coul/long`` within ``cutoff`` [m] plus
    ``kspace_style pppm accuracy``) on ``ranks`` MPI ranks: (seconds per force evaluation,
    forces [N, 3] for charges c_i and k = -1, i.e. ``F_i = sum_j c_i c_j r_ij / r^3`` over images
    with a neutralising background, ordered as ``position``).

    LAMMPS works in its SI Coulomb units (F = qqr2e q_i q_j / r^2) and measures ``accuracy``
    against the force of two elementary charges 1 Angstrom apart; the charges are scaled to
    q_i = c_i e d / (1 Angstrom), d = box / N^(1/3) the mean spacing, so that ``accuracy`` is
    relative to the force of two of our charges one spacing apart, and the forces scaled back.
    Without an integrator fix the atoms do not move, so ``run K`` is K force evaluations on the
    same neighbour list; the cost of one is the difference of the loop times of runs of
    ``evaluations`` and ``2 evaluations``, over ``evaluations``, so that a run's set-up cancels."""
    import numpy as np

    position = np.asarray(position, float)
    n = len(position)
    unit = _ELEMENTARY_CHARGE * box / n ** (1.0 / 3.0) / _ANGSTROM
    atoms = "\n".join(f"{i + 1} 1 {unit * q:.17g} {x:.17g} {y:.17g} {z:.17g}"
                      for i, (q, (x, y, z)) in enumerate(zip(np.asarray(charges, float), position)))
    data = (f"granjax charges\n\n{n} atoms\n1 atom types\n0 {box:.17g} xlo xhi\n0 {box:.17g} ylo yhi\n"
            f"0 {box:.17g} zlo zhi\n\nMasses\n\n1 1.0\n\nAtoms # charge\n\n{atoms}\n")
    script = "\n".join([
        "units si", "atom_style charge", "boundary p p p", "read_data granjax.data",
        f"pair_style coul/long {cutoff:.17g}", "pair_coeff * *", f"kspace_style pppm {accuracy:.17g}",
        f"neighbor {0.05 * cutoff:.17g} bin", "neigh_modify every 1 delay 0 check yes", "thermo 0", "run 0",
        "write_dump all custom forces.dump id fx fy fz modify sort id format float %.17g",
        f"run {evaluations} pre no post no", f"run {2 * evaluations} pre no post no", "",
    ])
    output = run_script(script, ranks, {"granjax.data": data}, read=("forces.dump",))
    rows = output["forces.dump"].splitlines()
    table = np.loadtxt(rows[rows.index("ITEM: ATOMS id fx fy fz") + 1:])
    force = np.empty((n, 3))
    force[table[:, 0].astype(int) - 1] = table[:, 1:] / (_QQR2E * unit**2)
    single, double = _loop_times(output["screen"])[1:]
    return (double - single) / evaluations, force
