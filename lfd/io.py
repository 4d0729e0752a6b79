"""Atomic file writing (re-exported from :mod:`automata.atomic`)."""

from automata.atomic import atomic_path, write_json_atomic, write_text_atomic

__all__ = ["atomic_path", "write_json_atomic", "write_text_atomic"]
