"""JSON as the workbench reads it: a key given twice in one object is an error.

Python's ``json`` keeps the last of the two, silently: ``{"accepted": true, "accepted": false}``
reads as a rejected trace, a PDFA file with two ``"initial"`` keys as its second. Trace files,
PDFA, DFA and task files, policies and demonstrations' ``meta.json`` are read through
:func:`loads`. (The learned models of ``envs``, which imports no other package, and the caches
of runs are read with plain ``json``.)
"""

from __future__ import annotations

import json
from typing import Any


class DuplicateKeyError(ValueError):
    """A JSON object that gives one key twice; the message names the key."""


def unique_pairs(pairs: list[tuple[str, Any]]) -> dict:
    """``object_pairs_hook`` for ``json``: the pairs as a dict, or :class:`DuplicateKeyError`."""
    d = dict(pairs)
    if len(d) < len(pairs):
        seen: set[str] = set()
        twice = next(k for k, _ in pairs if k in seen or seen.add(k))
        raise DuplicateKeyError(f"the key {twice!r} is given twice")
    return d


#: A decoder that refuses keys given twice (``raw_decode`` for line-by-line readers).
DECODER = json.JSONDecoder(object_pairs_hook=unique_pairs)


def loads(text: str) -> Any:
    """``json.loads`` that refuses a key given twice (:class:`DuplicateKeyError`, a ``ValueError``)."""
    return json.loads(text, object_pairs_hook=unique_pairs)
