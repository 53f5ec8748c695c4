"""granjax: dilute granular gases with dissipative contacts and long-range 1/r forces.

Importing granjax turns on ``jax_enable_x64``: contact overlaps are ~1e-3 of a radius and
float32 positions would round them away. Pass float32 arrays explicitly to measure float32.

Importing granjax also tunes XLA's CPU backend, unless ``GRANJAX_KEEP_XLA_FLAGS`` is set:

- it turns off the "YNN" library fusions (``XLA_FLAGS`` ``--xla_cpu_experimental_ynn_fusion_type=``,
  unless ``XLA_FLAGS`` already names that flag): they hand small reductions (a max over
  particles, a sum over three components) to a library call costing 10-20 ns an element, and
  a contact step at N = 1e5 runs ~1.6x faster without them;
- it lets XLA reassociate floating-point sums (``--xla_cpu_enable_fast_math=true`` with every
  ``--xla_cpu_fast_math_honor_*`` flag on, unless ``XLA_FLAGS`` already names fast math), so
  that reductions over many pairs run vectorised: the direct sum goes from 3.7 to 0.7 ns per
  pair at N = 5832 on an AVX-512 host (on AVX2 its float64 1/sqrt needs
  ``granjax.forces.kernel.reciprocal_sqrt`` as well). NaN and infinity keep their IEEE meaning (the non-finite checks hold),
  divisions and library functions stay exact; only the order in which sums are added changes;
- it makes every core a JAX CPU device (``JAX_NUM_CPU_DEVICES``, unless set), so that an
  ensemble whose member count divides over them runs each core's members on that core
  (:mod:`granjax.sharding`); a single run is unaffected.

On glibc, importing granjax also keeps freed memory for reuse (``mallopt``: no ``mmap`` for
large blocks, no trimming of the heap), unless ``GRANJAX_KEEP_ALLOCATOR`` is set. XLA's CPU
executables allocate their temporary buffer afresh on every call, and glibc serves blocks over
32 MB by ``mmap`` and unmaps them on free, so every call paid a page fault for each 4 kB it
touched: ~2 us each here, 19 of the 61 ms of a periodic P3M evaluation at N = 1e4 (39 MB of
temporaries). The price is that the process's resident memory stays at its peak.

All XLA settings act on the first computation of the process, so import granjax before
running any JAX code (jax-md's full import runs some); docs/performance.md has the measurements.

The names below load on first use (PEP 562), so ``import granjax`` and the command line's
scene validation cost no JAX import; ``granjax.run`` and the rest import what they need.
"""

import os
import sys

from granjax._lazy import lazy_attributes

if "jax" in sys.modules:
    sys.modules["jax"].config.update("jax_enable_x64", True)
else:
    # read by JAX when it is first imported (by granjax or the user), before any array exists
    os.environ["JAX_ENABLE_X64"] = "True"

_CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
if "GRANJAX_KEEP_XLA_FLAGS" not in os.environ:
    if "ynn_fusion_type" not in os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} --xla_cpu_experimental_ynn_fusion_type=".strip()
    if "fast_math" not in os.environ.get("XLA_FLAGS", ""):
        honoured = " ".join(f"--xla_cpu_fast_math_honor_{kind}=true" for kind in ("nans", "infs", "division", "functions"))
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} --xla_cpu_enable_fast_math=true {honoured}".strip()
    if "jax" in sys.modules:
        if sys.modules["jax"].config.jax_num_cpu_devices < 0:
            try:
                sys.modules["jax"].config.update("jax_num_cpu_devices", _CORES)
            except RuntimeError:  # the backend is up already: it keeps its one CPU device
                pass
    else:
        os.environ.setdefault("JAX_NUM_CPU_DEVICES", str(_CORES))


def _keep_freed_memory():
    """glibc only: serve every block from one heap that is never trimmed (see the module doc)."""
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:  # not glibc (musl, ...): its allocator is left as it is
        return
    if hasattr(libc, "mallopt"):
        trim_threshold, mmap_max, arena_max = -1, -4, -8  # glibc's malloc.h
        # one arena: a thread's own arena maps blocks over 64 MB whatever M_MMAP_MAX says
        libc.mallopt(arena_max, 1)
        libc.mallopt(mmap_max, 0)
        libc.mallopt(trim_threshold, 2**31 - 1)  # an int: the largest top block kept


if "GRANJAX_KEEP_ALLOCATOR" not in os.environ and sys.platform.startswith("linux"):
    _keep_freed_memory()

__version__ = "0.1.0"

_SUBMODULES = {"contact", "forces", "initial", "multipole", "observables", "theory"}
_NAMES = {
    "Boundary": "granjax.boundary",
    "ParticleState": "granjax.state",
    "Records": "granjax.records",
    "Scene": "granjax.scene",
    "SpringDashpot": "granjax.contact",
    "advise_time_step": "granjax.timestep",
    "demo_scene": "granjax.scene",
    "load_scene": "granjax.scene",
    "run": "granjax.runner",
}

__all__ = sorted(_SUBMODULES | set(_NAMES)) + ["__version__"]


__getattr__, __dir__ = lazy_attributes(__name__, _NAMES, _SUBMODULES)
