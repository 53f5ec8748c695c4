"""JAX's persistent compilation cache, switched on for granjax's command line and test suite.

A granjax run builds its jitted blocks afresh for every scene, so XLA compiles the same
programs again on every run: 18 compilations, ~7 s of an ~9 s run of 200 particles (measured).
With the cache on disk a second run of the same shapes loads them instead (1.8 s). Entries are
keyed by the program text, compiler options and JAX version, so a changed scene or a new JAX
can never pick up a stale executable; it only misses.
"""

import os
import pathlib
import warnings

ENVIRONMENT = "GRANJAX_COMPILATION_CACHE"


def enable(path=None):
    """Cache compiled programs under ``path`` (default: ``$GRANJAX_COMPILATION_CACHE``, else
    ``~/.cache/granjax/xla``); the value ``"off"`` leaves JAX's settings alone. Returns the
    directory used, or None."""
    path = path or os.environ.get(ENVIRONMENT) or pathlib.Path.home() / ".cache" / "granjax" / "xla"
    if str(path) == "off":
        return None
    path = pathlib.Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:  # a read-only home must not stop a run, only make it compile
        warnings.warn(f"compilation cache {path} not usable ({error}); compiling every run")
        return None
    import jax

    jax.config.update("jax_compilation_cache_dir", str(path))
    # our blocks compile in 0.1-2 s each, below JAX's default threshold of 1 s for caching
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return path
