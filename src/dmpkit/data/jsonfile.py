"""Strict reading of the JSON files dmpkit writes: model files and policy-search states.

Python's :func:`json.loads` accepts ``NaN`` and ``Infinity`` and lets a repeated key overwrite
the first; a file dmpkit reads should have neither (:func:`parse_json`). The values of a
document are then checked one by one: an object's keys (:func:`check_keys`) and arrays of finite
numbers nested in lists (:func:`json_floats`). Every check raises :class:`ValueError` with a
message that names the offending key or value; each reader
(:func:`dmpkit.data.modelfile.load_model`, :func:`dmpkit.policy.search.load_search`) adds its
file's name.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np


def _reject_constant(name: str):
    raise ValueError(f"{name} is not allowed in a dmpkit file (its numbers must be finite)")


def _unique_keys(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"key {key!r} appears twice")
        out[key] = value
    return out


def parse_json(text: str) -> Any:
    """Parse a JSON document, refusing ``NaN``, ``Infinity`` and a key given twice in an object.

    Raises
    ------
    json.JSONDecodeError
        The text is not JSON.
    RecursionError
        Its lists and objects are nested too deeply for the parser.
    ValueError
        It holds ``NaN``, ``Infinity`` or ``-Infinity``, or an object repeats a key.
    """
    return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys)


def is_json_number(value: Any) -> bool:
    """Whether a value read from JSON is a number (an int or a float, not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def short_repr(value: Any) -> str:
    """``repr`` of a value read from a file, cut to one readable line."""
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:40]}... ({len(text)} characters)"


def check_keys(section: Any, expected, where: str = "", optional=()) -> dict:
    """Check that a JSON object has exactly the ``expected`` keys (those in ``optional`` may lack).

    Parameters
    ----------
    section : object
        The value read from the file.
    expected : iterable of str
        Every key the object may have; missing ones are reported in this order.
    where : str
        Name of the object in the messages (empty for the document itself).
    optional : iterable of str
        Keys that may be missing.

    Returns
    -------
    dict
        ``section``, checked.

    Raises
    ------
    ValueError
        ``section`` is not an object, lacks a required key or has one not in ``expected``.
    """
    if not isinstance(section, dict):
        raise ValueError(
            f"{where or 'the document'} must be a JSON object, got {type(section).__name__}"
        )
    expected = list(expected)
    missing = [k for k in expected if k not in section and k not in optional]
    extra = sorted(k for k in section if k not in expected)
    prefix = f"{where}: " if where else ""
    if missing:
        raise ValueError(f"{prefix}missing key(s) {', '.join(map(repr, missing))}")
    if extra:
        raise ValueError(f"{prefix}unexpected key(s) {', '.join(map(repr, extra))}")
    return section


def json_floats(
    value: Any, label: str, ndim: int | tuple[int, ...], *, finite: bool = True
) -> np.ndarray:
    """Return a rectangular nested list of finite numbers as a float64 array.

    Parameters
    ----------
    value : object
        The value read from the file: numbers nested in lists ``ndim`` deep.
    label : str
        Name of the value in the messages.
    ndim : int or tuple of int
        The depth of the lists, or the depths accepted (the first element's depth decides).
    finite : bool
        Also refuse numbers that are infinite as floats (``1e999``); a caller that checks more
        (shapes against other arrays) first may check finiteness itself, after those.

    Raises
    ------
    ValueError
        An element is not a number (booleans and strings are not), the lists are ragged or of
        the wrong depth, or a number is not finite as a float.
    """
    if isinstance(ndim, tuple):
        depth, item = 0, value
        while isinstance(item, list) and item:
            depth, item = depth + 1, item[0]
        ndim = depth if depth in ndim else ndim[-1]

    def walk(item, depth):
        if depth == ndim:
            if not is_json_number(item):
                raise ValueError(f"{label} must hold numbers, found {short_repr(item)}")
            return
        if not isinstance(item, list):
            raise ValueError(
                f"{label} must be a {ndim}-D list of numbers, found {short_repr(item)} at depth "
                f"{depth}"
            )
        for sub in item:
            walk(sub, depth + 1)

    walk(value, 0)
    try:
        arr = np.array(value, dtype=float)
    except OverflowError:
        raise ValueError(f"{label} holds a number too large for a float") from None
    except ValueError:
        raise ValueError(f"{label} must be a rectangular {ndim}-D list (ragged rows)") from None
    if arr.ndim != ndim:
        raise ValueError(f"{label} must be a rectangular {ndim}-D list, got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{label} contains NaN or infinite values")
    return arr
