"""Output: H5MD files, checkpoints and the claim a run holds on its output.

The names load on first use (PEP 562), so the command line can check an output path
(:mod:`granjax.io.outputs`) before h5py and JAX are imported.
"""

from granjax._lazy import lazy_attributes

_NAMES = {
    "CheckpointError": "granjax.io.checkpoint",
    "load_checkpoint": "granjax.io.checkpoint",
    "restore_run": "granjax.io.checkpoint",
    "save_checkpoint": "granjax.io.checkpoint",
    "save_run": "granjax.io.checkpoint",
    "H5MDWriter": "granjax.io.h5md",
    "read_observable": "granjax.io.h5md",
    "read_records": "granjax.io.h5md",
    "read_snapshots": "granjax.io.h5md",
    "OutputError": "granjax.io.outputs",
    "claim_output": "granjax.io.outputs",
}

__all__ = sorted(_NAMES)

__getattr__, __dir__ = lazy_attributes(__name__, _NAMES)
