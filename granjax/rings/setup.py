"""Ring runs (thesis ch. 5) through the one run pipeline of :mod:`granjax.runner`.

:func:`prepare_ring` and :func:`run_ring` are :func:`granjax.runner.prepare` and
:func:`granjax.runner.produce` for a :class:`~granjax.rings.scene.RingScene` (the thesis's ring
preset, which :meth:`~granjax.rings.scene.RingScene.to_scene` turns into a Scene), with the
run settings a ring study asks for: the duration, snapshots and the energy watchdog.
"""

from granjax.dynamics.simulation import EnergyWatchdog
from granjax.rings.scene import RingScene, load_ring, snapshot_records, thesis_ring
from granjax.runner import Prepared, prepare, produce, resume_from, summary

RingRun = Prepared


def prepare_ring(scene, *, members=1, check_time_step=True, extra=None):
    """Integrator, initial states (``members`` seeds), equilibration and parameters of a ring.

    ``scene`` is a :class:`RingScene` (or the :class:`~granjax.scenes.scene.Scene` it gives);
    ``check_time_step=False`` skips the time-step advisor (to reproduce the failure of Fig 5.4
    on purpose); ``extra`` = (positions [K, 3], velocities [K, 3]) adds K particles to the ring.
    """
    if isinstance(scene, RingScene):
        scene = scene.to_scene(members=members)
    return prepare(scene, extra=extra, check_time_step=check_time_step)


def run_ring(run, duration, *, record_every=100, snapshots=10, watchdog=EnergyWatchdog(), progress=None,
             output=None, resume=False):
    """Run a prepared ring for ``duration`` [s]; returns (Records from t = 0, snapshots, final run).

    ``snapshots`` evenly spaced (time, positions [M, N, 3], velocities [M, N, 3]) are kept, the
    first at t = 0. The watchdog (None to switch it off) stops a run that gains energy. With an
    ``output`` path every block is written and checkpointed as in :func:`granjax.runner.produce`;
    ``resume=True`` continues a killed run from there to the numbers the uninterrupted run gives.
    """
    scene = run.scene
    records = snapshot_records(duration, run.integrator.time_step, record_every, snapshots)
    per_block = records // snapshots
    scene = scene.replace(
        integration={"record_every": record_every, "records_per_block": per_block,
                     "duration": records * record_every * run.integrator.time_step,
                     "watchdog": 0.0 if watchdog is None else watchdog.max_gain},
        output={"snapshot_every": per_block})
    run, done = resume_from(scene, output) if resume else (run._replace(scene=scene), None)
    return produce(run, output, done=done, progress=progress)


def ring_summary(scene, records, snapshots):
    """Short human-readable summary of a ring run (:func:`granjax.runner.summary`)."""
    return summary(scene.to_scene() if isinstance(scene, RingScene) else scene, records, snapshots)


__all__ = ["RingRun", "RingScene", "load_ring", "prepare_ring", "ring_summary", "run_ring", "thesis_ring"]
