"""Claiming a run's output: checked before any file is touched, held while the run writes.

A run with an H5MD output ``RUN.h5`` owns three paths: the file, its checkpoint ``RUN.h5.ckpt``
and a lock file ``RUN.h5.lock``. :func:`claim_output` checks, in this order and before it writes
anything, that

1. the folder exists and a file can be created in it;
2. no other run holds the output: the claim takes an exclusive ``flock`` on the lock file for
   the whole run (released by the kernel when the process ends, so a killed run leaves no stale
   claim), and a second run on the same output is refused, never the run that holds it;
3. an existing output is continued only with ``resume`` and replaced only with ``overwrite``:
   otherwise the run is refused and the file is left as it was;
4. the disk has room for the run's expected output (records, snapshots and two checkpoints, the
   new one written beside the old before it replaces it).

Every refusal is an :class:`OutputError` (a ``ValueError``) whose message names the file, the
cause and what to do. A fault in the middle of a run (a full disk, a folder that went away) is
reported the same way by :func:`writing`, which names the last block that was saved whole.
"""

import contextlib
import errno
import fcntl
import os
import shutil


class OutputError(ValueError):
    """A run's output cannot be written, or may not be: the message says which file, why and what to do."""


# room kept free beyond the estimate: HDF5's chunk and metadata overhead and the file system's own
FREE_SPACE_MARGIN = 1.2
FREE_SPACE_FLOOR = 16 * 2**20


def expected_output_bytes(members, number, records, snapshots, checkpoint_bytes):
    """Bytes a run will write [B]: ``records`` rows of 9 observables per member (3 for the
    momentum), ``snapshots`` frames of positions and velocities, and two checkpoints."""
    per_record = members * (9 + 2) * 8  # values plus their step and time
    per_frame = members * number * 6 * 8
    return records * per_record + snapshots * per_frame + 2 * checkpoint_bytes


def _probe_folder(folder):
    """Create and remove a file in ``folder`` (the permission bits alone mislead for root)."""
    probe = os.path.join(folder, f".granjax-probe-{os.getpid()}")
    descriptor = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    os.close(descriptor)
    os.unlink(probe)


def check_folder(output):
    """The folder of ``output`` exists and takes new files, or :class:`OutputError`."""
    folder = os.path.dirname(os.path.abspath(output))
    if not os.path.isdir(folder):
        raise OutputError(f"output {output!r}: folder {folder!r} does not exist; create it or choose another path")
    try:
        _probe_folder(folder)
    except OSError as error:
        raise OutputError(f"output {output!r}: cannot create files in folder {folder!r} ({error.strerror}); "
                          "choose a folder you can write to, or fix its permissions") from None
    return folder


def check_paths(output, *, resume=False, overwrite=False):
    """Whether ``output`` exists, after refusing a resume without it or a new run over it
    (without ``overwrite``): the checks a command line can make before it loads JAX (after
    :func:`check_folder`)."""
    exists = os.path.exists(output)
    if resume and not exists:
        raise OutputError(f"resume: no output file {output!r} to continue; start without --resume")
    if exists and not resume and not overwrite:
        raise OutputError(f"output {output!r} exists already and was left untouched; continue it with --resume "
                          "(resume=True), replace it with --overwrite (overwrite=True), or choose another path")
    return exists


@contextlib.contextmanager
def claim_output(output, *, resume=False, overwrite=False, expected_bytes=0):
    """Hold ``output`` for one run (see the module docstring); yields nothing.

    ``resume``: the run continues an existing output (which must exist); ``overwrite``: an
    existing output and its checkpoint are removed once the claim is held. ``expected_bytes``:
    what the run will write (:func:`expected_output_bytes`), checked against the free space.
    """
    folder = check_folder(output)
    lock_path = f"{output}.lock"
    lock = open(lock_path, "a+")
    held = False
    try:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            if error.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            lock.seek(0)
            holder = lock.read().strip() or "unknown"
            raise OutputError(f"output {output!r} is in use by another granjax run (process {holder}; lock "
                              f"{lock_path!r}); wait until it ends, or choose another output") from None
        held = True
        lock.seek(0)
        lock.truncate()
        lock.write(str(os.getpid()))
        lock.flush()
        exists = check_paths(output, resume=resume, overwrite=overwrite)
        free = shutil.disk_usage(folder).free
        needed = expected_bytes * FREE_SPACE_MARGIN + FREE_SPACE_FLOOR
        if free < needed:
            raise OutputError(f"output {output!r}: folder {folder!r} has {free / 2**20:.1f} MiB free, and the run "
                              f"needs about {needed / 2**20:.1f} MiB (records, snapshots, checkpoints); free some "
                              "space, write elsewhere, or record less often (integration.record_every, "
                              "output.snapshot_every)")
        if exists and overwrite and not resume:
            for path in (output, f"{output}.ckpt"):
                if os.path.exists(path):
                    os.unlink(path)
        yield
    finally:
        if held:  # a refused newcomer leaves the holder's lock file alone
            with contextlib.suppress(OSError):
                os.unlink(lock_path)
        lock.close()


@contextlib.contextmanager
def writing(output, saved):
    """Turn an ``OSError`` while appending to ``output`` into an :class:`OutputError` naming the
    cause and ``saved()``: a description of the last block saved whole (records and checkpoint)."""
    try:
        yield
    except OSError as error:
        cause = "the disk is full" if error.errno == errno.ENOSPC else (error.strerror or str(error))
        raise OutputError(f"writing {output!r} failed: {cause}. {saved()}; once the cause is fixed, continue with "
                          "--resume (resume=True)") from None
