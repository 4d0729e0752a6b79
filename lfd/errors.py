"""What an exception means to the user: bad input (one of the project's own errors) or a crash.

The exceptions the project defines (``LayoutError``, ``PDFAError``, ``OutputError``, ...) all mean
bad input: a file, an option or an artifact that cannot be used, and why. The CLI prints them as
one ``error:`` line with exit code 2 (:mod:`lfd.cli`); the executor marks a cell that stopped on
one (:class:`lfd.experiments.executor.Outcome`). No imports beyond the standard library: the CLI
loads this at start-up.
"""

from __future__ import annotations

#: The project's packages; an exception class defined in one of them is bad input.
PACKAGES = ("envs", "automata", "synthesis", "lfd")


def is_bad_input(exc: BaseException) -> bool:
    """Whether ``exc`` is (a subclass of) an exception the project defines."""
    return any(c.__module__.split(".")[0] in PACKAGES for c in type(exc).__mro__ if issubclass(c, Exception))


def error_text(e: BaseException) -> str:
    """An exception's message for an error line: a ``KeyError``'s own message, not its repr
    (``str(KeyError("x"))`` is ``"'x'"``); for any other, ``str(e)``."""
    return str(e.args[0]) if isinstance(e, KeyError) and len(e.args) == 1 else str(e)
