"""Results that a learner's caller cannot see through ``learn_pdfa``, collected per context.

``learn_pdfa`` returns only the PDFA; a learner with more to tell (``dfasat``: whether its DFA is
proved the smallest; ``edsm-search``: the runs it made) adds its result to a :class:`Recorder`,
and a caller collects them in a block (:func:`automata.dfasat.recorded`,
:func:`automata.edsm_search.recorded`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Generic, TypeVar

T = TypeVar("T")


class Recorder(Generic[T]):
    """The lists that :meth:`recorded` opened (innermost last), per context (thread, task)."""

    def __init__(self, name: str) -> None:
        self._open: ContextVar[tuple[list[T], ...]] = ContextVar(name, default=())

    @contextmanager
    def recorded(self) -> Iterator[list[T]]:
        """A list that gets every result :meth:`add` is given inside the block, in order. Blocks
        nest: each gets every result inside it."""
        found: list[T] = []
        token = self._open.set((*self._open.get(), found))
        try:
            yield found
        finally:
            self._open.reset(token)

    def add(self, result: T) -> T:
        """Add ``result`` to every open list; returns it."""
        for found in self._open.get():
            found.append(result)
        return result
