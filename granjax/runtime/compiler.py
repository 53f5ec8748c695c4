"""How granjax compiles its own steps: XLA options passed per function, nothing process-wide.

:func:`jit` is ``jax.jit`` with :data:`CPU_OPTIONS` as the function's ``compiler_options``. The
run loop, the long-range evaluations and the pair searches are compiled with it; nothing else
in the process is (a user's own ``jax.jit`` compiles exactly as without granjax). Wrap your own
step in :func:`jit` when it calls granjax's kernels and you want their speed inside it.

The options, on XLA's CPU backend (other backends ignore ``xla_cpu_*`` options):

- ``xla_cpu_enable_fast_math`` with every ``xla_cpu_fast_math_honor_*`` on. What it buys is
  reassociation: a reduction over many pairs runs vectorised (the direct sum at N = 5832 costs
  ~0.7-0.8 ns a pair instead of 3.7 on an AVX-512 host; on AVX2 its float64 1/sqrt also needs
  :func:`granjax.forces.kernel.reciprocal_sqrt`). NaN and infinity keep their IEEE meaning (the
  non-finite checks hold) and divisions and library functions stay exact. What it also allows:
  sums in another order (results differ from a plain ``jax.jit`` in the last bits, and two
  programs that add the same numbers may differ from each other by as much), contraction into
  fused multiply-adds, and no distinction of the sign of a zero.
- ``xla_cpu_experimental_ynn_fusion_type`` empty: no YNN library fusions, which hand small
  reductions (a max over particles, a sum over three components) to a library call costing
  10-20 ns an element; a contact step at N = 1e5 runs ~1.6x faster without them.
"""

import functools

import jax

CPU_OPTIONS = {
    "xla_cpu_enable_fast_math": True,
    "xla_cpu_fast_math_honor_nans": True,
    "xla_cpu_fast_math_honor_infs": True,
    "xla_cpu_fast_math_honor_division": True,
    "xla_cpu_fast_math_honor_functions": True,
    "xla_cpu_experimental_ynn_fusion_type": "",
}


def jit(fun, **options):
    """``jax.jit(fun, **options)`` compiled with :data:`CPU_OPTIONS` (``options`` may add to
    them through its own ``compiler_options``).

    JAX takes compiler options only at the top level, so inside another trace (a user's
    ``jax.jit``, ``grad`` or ``vmap`` around it) the function is the plain ``jax.jit`` of
    ``fun`` and compiles with the options of the computation it is part of. ``.lower`` lowers
    the top-level form."""
    extra = options.pop("compiler_options", {})
    top_level = jax.jit(fun, compiler_options={**CPU_OPTIONS, **extra}, **options)
    nested = jax.jit(fun, **options)

    @functools.wraps(fun)
    def call(*args, **kwargs):
        if any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves((args, kwargs))):
            return nested(*args, **kwargs)
        try:
            return top_level(*args, **kwargs)
        except ValueError as error:  # traced inside a computation whose inputs are constants here
            if "compiler_options" not in str(error):
                raise
            return nested(*args, **kwargs)

    call.lower = top_level.lower
    return call


__all__ = ["CPU_OPTIONS", "jit"]
