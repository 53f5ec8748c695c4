"""Input checks at the public boundary: every error names the parameter, the value and the range."""

import dataclasses
import math
import sys
import tomllib

import numpy as np


def is_traced(*values):
    """True if any value is a jax tracer: inside jit/grad/vmap the checks are skipped.

    Without JAX imported nothing can be traced, and scene validation stays free of it."""
    jax = sys.modules.get("jax")
    return jax is not None and any(isinstance(v, jax.core.Tracer) for v in values)


def require_in_range(name, value, low=-math.inf, high=math.inf, *, low_open=False, high_open=False):
    """Raise ValueError unless every element of ``value`` lies in the stated interval."""
    if is_traced(value):
        return
    values = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name} = {value!r} is not finite; allowed: a finite number in {_interval(low, high, low_open, high_open)}")
    too_low = values <= low if low_open else values < low
    too_high = values >= high if high_open else values > high
    if np.any(too_low) or np.any(too_high):
        bad = values[too_low | too_high].ravel()[0].item()
        raise ValueError(f"{name} = {bad!r} is out of range; allowed: {_interval(low, high, low_open, high_open)}")


def require_finite(name, array):
    """Raise ValueError naming the first non-finite entry of ``array``."""
    if is_traced(array):
        return
    values = np.asarray(array)
    bad = ~np.isfinite(values)
    if np.any(bad):
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name} has a non-finite entry {values[index].item()!r} at index {index}; all entries must be finite")


def require_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} = {value!r} is not allowed; choose one of {sorted(choices)}")


def require_toml(path):
    """The tables of the TOML file at ``path``; a file that is not UTF-8 text or not valid TOML
    raises ValueError naming the file and the line (FileNotFoundError when there is none)."""
    try:
        with open(path, "rb") as handle:
            raw = handle.read()
    except IsADirectoryError:
        raise ValueError(f"scene file {str(path)!r} is a directory; give the path of a TOML file") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        line = raw.count(b"\n", 0, error.start) + 1
        raise ValueError(f"scene file {str(path)!r} is not UTF-8 text (byte 0x{raw[error.start]:02x} on line {line}); "
                         "a scene is a TOML text file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        # tomllib's message ends with "(at line L, column C)"
        raise ValueError(f"scene file {str(path)!r} is not valid TOML: {error}") from None


def _interval(low, high, low_open, high_open):
    left = "(" if low_open else "["
    right = ")" if high_open else "]"
    return f"{left}{low:g}, {high:g}{right}"


def require_table(section, table_type, values, what="keys"):
    """``table_type(**values)`` (a dataclass whose fields are the allowed keys) once every key
    of ``values`` is a field and every value has its default's type; otherwise ValueError
    naming ``section.key``, the value and the allowed keys or type."""
    allowed = {f.name: f for f in dataclasses.fields(table_type)}
    for key, value in values.items():
        if key not in allowed:
            raise ValueError(f"unknown key {section}.{key} = {value!r}; allowed {what} in [{section}]: {sorted(allowed)}")
        require_type(f"{section}.{key}", value, type(allowed[key].default))
    return table_type(**values)


def require_type(key, value, expected):
    """ValueError unless ``value`` has the type ``expected`` (ints pass for floats, lists of
    numbers for tuples, bools only for bools)."""
    if expected is bool:
        ok = isinstance(value, bool)
    elif expected is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif expected is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    elif expected is tuple:
        ok = isinstance(value, (list, tuple)) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
    else:
        ok = isinstance(value, expected)
    if not ok:
        raise ValueError(f"{key} = {value!r} has the wrong type; expected {expected.__name__}")
