"""Output: H5MD files and checkpoints."""

from granjax.io.checkpoint import load_checkpoint, save_checkpoint
from granjax.io.h5md import H5MDWriter, read_observable

__all__ = ["H5MDWriter", "load_checkpoint", "read_observable", "save_checkpoint"]
