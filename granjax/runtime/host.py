"""The process-wide CPU set-up a granjax *program* may choose: one explicit call, never an import.

``granjax`` changes nothing global when it is imported (apart from ``jax_enable_x64``, see the
package doc). The command line calls :func:`configure_cpu` before its first computation; a
script that runs ensembles or large long-range sums can do the same::

    import granjax
    granjax.configure_cpu()      # before any JAX computation
"""

import os
import sys
import warnings


def cores():
    """The number of cores this process may run on (its affinity mask where the OS has one)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def machine():
    """The machine line every benchmark and experiment result carries: platform, CPU model, its
    widest SIMD (XLA's float64 kernels ran 2-4x apart between an AVX-512 and an AVX2 host),
    the cores present and usable, and the versions that set the speed."""
    import platform

    import jax
    import numpy

    model, flags = platform.processor(), set()
    if os.path.exists("/proc/cpuinfo"):
        with open("/proc/cpuinfo") as info:
            for line in info:
                key, _, value = line.partition(":")
                if key.strip() == "model name":
                    model = value.strip()
                elif key.strip() == "flags":
                    flags = set(value.split())
    simd = next((f for f in ("avx512f", "avx2", "avx", "sse4_2") if f in flags), "unknown")
    return {"platform": platform.platform(), "cpu": model, "simd": simd, "cpus": os.cpu_count(),
            "cores_usable": cores(), "python": platform.python_version(), "jax": jax.__version__,
            "numpy": numpy.__version__}


def configure_cpu(devices=None, keep_freed_memory=True):
    """Set up the process for granjax's CPU runs; call it before JAX's first computation.

    - ``devices``: JAX CPU devices (default: one per core, :func:`cores`). An ensemble whose member
      count divides over them runs each device's members on its own core
      (:mod:`granjax.runtime.sharding`); a single run is unaffected. It changes ``jax.devices()`` for the
      whole process, and can only be set before JAX's CPU backend starts: a RuntimeError says so
      if it already has (with a different count).
    - ``keep_freed_memory`` (glibc only): serve every block from one heap that is never trimmed
      (``mallopt``: ``M_ARENA_MAX = 1``, ``M_MMAP_MAX = 0``, a 2 GB trim threshold). XLA's CPU
      executables allocate their temporary buffer afresh on every call, and glibc serves blocks
      over 32 MB by ``mmap`` and unmaps them on free, so every call pays a page fault (~2 us) for
      each 4 kB it touches: a periodic P3M evaluation at N = 1e4 (39 MB of temporaries) takes
      42.7 ms with it and 61.4 ms without. The price: the resident size stays at its peak, and
      it cannot be undone for the process. It is applied only before JAX's backend starts
      (and with it XLA's thread pools, whose threads would keep arenas of their own, where no
      block can be mmapped once ``M_MMAP_MAX = 0``); a later call warns and leaves the
      allocator alone.

    Returns the device count in use.
    """
    import jax

    wanted = cores() if devices is None else devices
    if not isinstance(wanted, int) or isinstance(wanted, bool) or wanted < 1:
        raise ValueError(f"configure_cpu: devices = {devices!r} must be a positive integer (default: {cores()}, one per core)")
    try:
        jax.config.update("jax_num_cpu_devices", wanted)
        running = False
    except RuntimeError as error:
        running = True
        present = jax.local_device_count("cpu")
        if present != wanted:
            raise RuntimeError(f"configure_cpu: devices = {wanted} asked for after JAX's CPU backend started with "
                               f"{present}; call granjax.configure_cpu() before the first JAX computation") from error
    if keep_freed_memory and sys.platform.startswith("linux"):
        if running:
            warnings.warn("configure_cpu: JAX's backend is running already (its thread pools allocate), so the "
                          "allocator is left as it is; call granjax.configure_cpu() before the first JAX computation")
        else:
            _keep_freed_memory()
    return wanted


def _keep_freed_memory():
    """glibc's mallopt as :func:`configure_cpu` describes; other C libraries are left alone."""
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:  # not glibc (musl, ...)
        return
    if hasattr(libc, "mallopt"):
        trim_threshold, mmap_max, arena_max = -1, -4, -8  # glibc's malloc.h
        # one arena: a thread's own arena maps blocks over 64 MB whatever M_MMAP_MAX says
        libc.mallopt(arena_max, 1)
        libc.mallopt(mmap_max, 0)
        libc.mallopt(trim_threshold, 2**31 - 1)  # an int: the largest top block kept


__all__ = ["configure_cpu", "cores", "machine"]
