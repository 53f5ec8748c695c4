"""Memory estimates made before anything is allocated, and the refusal of what cannot fit.

Every structure whose size comes from input (the particles of an ensemble, the contact list,
HLC grids and cell tables, P3M meshes, kept snapshots) estimates its peak memory from its
static shape and calls :func:`require_memory` before JAX allocates or compiles anything. A
request above what the machine has raises :class:`MemoryLimitError` naming the parameter, the
estimate and what to change, instead of XLA's RESOURCE_EXHAUSTED minutes later.

The estimates count the arrays a jitted evaluation holds at its peak (inputs, gathered
operands, intermediate grids) with the measured overhead of XLA's temporaries; they are meant
to be right within a factor of ~2 (tests/test_memory.py compares them with XLA's own
``compiled.memory_analysis()``), which is enough to tell 40 GB from 4 GB.
No JAX here: the command line checks scenes with it before importing JAX.
"""

import math
import os

FLOAT = 8          # float64 bytes
INDEX = 4          # int32 bytes
ENVIRONMENT = "GRANJAX_MEMORY_LIMIT"

# bytes a run holds per particle (state, the integrator's copies, forces, the cell list's
# per-particle ranges) and per contact-list pair (indices, gathered pair operands and the
# rebuild's candidate slots, ~8 a pair). XLA's memory analysis of the compiled step block
# (arguments + outputs + temporaries) of the demo gas measured 1.20-1.25 kB per particle at
# N = 1000 and 8000 (nu = 0.076, 1.1 pairs per particle), 1.40 kB at N = 27000 (nu = 0.152, 2.5
# pairs) and 1.19 kB at nu = 0.010: these constants bound all of them within a factor 1.6.
PER_PARTICLE = 1300
PER_PAIR = 200


class MemoryLimitError(ValueError):
    """A structure would need more memory than the machine has."""


def available_bytes():
    """Memory this process may use [bytes]: ``$GRANJAX_MEMORY_LIMIT`` if set (bytes, or with a
    K/M/G/T suffix), else the smaller of the kernel's MemAvailable and the cgroup limit."""
    override = os.environ.get(ENVIRONMENT)
    if override:
        return parse_size(override)
    limits = []
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    limits.append(int(line.split()[1]) * 1024)
    except OSError:
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as handle:
            text = handle.read().strip()
        if text != "max":
            limits.append(int(text))
    except (OSError, ValueError):
        pass
    if not limits:
        try:
            limits.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            return math.inf
    return min(limits)


def parse_size(text):
    """Bytes of '12e9', '512M', '8G', '8GiB' (binary multiples)."""
    value = str(text).strip().upper().removesuffix("IB").removesuffix("B")
    scale = 1
    if value and value[-1] in "KMGT":
        scale = 1024 ** ("KMGT".index(value[-1]) + 1)
        value = value[:-1]
    try:
        return float(value) * scale
    except ValueError:
        raise ValueError(f"{ENVIRONMENT} = {text!r} is not a size; use bytes or a K/M/G/T suffix, e.g. '8G'") from None


def format_bytes(count):
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if count >= size:
            return f"{count / size:.3g} {unit}"
    return f"{count:.0f} B"


def require_memory(what, estimate, advice, limit=None):
    """Raise :class:`MemoryLimitError` if ``estimate`` bytes exceed ``limit`` (default:
    :func:`available_bytes`). ``what`` names the parameter and its value, ``advice`` what to change."""
    limit = available_bytes() if limit is None else limit
    if estimate > limit:
        raise MemoryLimitError(f"{what} needs about {format_bytes(estimate)} of memory, more than the "
                               f"{format_bytes(limit)} available; {advice}")


def run_bytes(number, members, pairs_per_particle):
    """Peak bytes of a run of ``members`` x ``number`` particles whose contact list holds
    ``pairs_per_particle`` candidate pairs per particle (capacity included)."""
    return members * number * (PER_PARTICLE + PER_PAIR * pairs_per_particle)


def contact_pairs_per_particle(volume_fraction, reach, capacity_multiplier=1.5):
    """Candidate pairs per particle in a homogeneous gas: half the particles within ``reach``
    (cut-off + skin, in diameters) of one, times the list's head-room:
    0.5 * 8 nu reach^3 * multiplier (the number density is nu / (pi d^3 / 6))."""
    return 0.5 * 8.0 * volume_fraction * reach**3 * capacity_multiplier + 1.0
