"""JSON as RFC 8259 defines it, for every document a command prints or writes.

``json.dumps`` writes ``NaN`` and ``Infinity`` by default, which no strict parser accepts
(``check --json`` of a sine with cycles=1e-300 printed ``NaN``). :func:`dumps` first turns
every non-finite float into ``null`` (and numpy scalars and arrays into plain numbers and
lists), then dumps with ``allow_nan=False``, so a value that slipped through is an error
here instead of a broken document downstream. :func:`loads` is the strict reader the
tests use.
"""

from __future__ import annotations

import json
import math
from typing import Any


def finite_or_null(obj: Any) -> Any:
    """``obj`` with non-finite floats as None, tuples as lists, numpy values as Python's."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_null(v) for v in obj]
    if hasattr(obj, "tolist") and type(obj).__module__ == "numpy":  # ndarray and numpy scalars
        return finite_or_null(obj.tolist())
    return obj


def dumps(obj: Any, indent: int | None = None) -> str:
    """Strict JSON text of ``obj`` (non-finite numbers become null)."""
    return json.dumps(finite_or_null(obj), indent=indent, allow_nan=False)


def restrict(text: str, indent: int | None = None) -> str:
    """A JSON text written by a lenient ``json.dumps`` again, strict (NaN, Infinity -> null)."""
    return dumps(json.loads(text), indent=indent)


def _refuse(name: str):
    raise ValueError(f"{name} is not JSON (RFC 8259)")


def loads(text: str) -> Any:
    """Parse ``text`` as RFC 8259 JSON: NaN, Infinity and -Infinity are errors."""
    return json.loads(text, parse_constant=_refuse)
