"""Output: H5MD files and checkpoints."""

from granjax.io.checkpoint import (
           load_checkpoint,
           restore_run,
           save_checkpoint,
           save_run,
)
from granjax.io.h5md import H5MDWriter, read_observable, read_records, read_snapshots

__all__ = ["H5MDWriter", "load_checkpoint", "read_observable", "read_records", "read_snapshots", "restore_run",
           "save_checkpoint", "save_run"]
