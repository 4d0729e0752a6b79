"""Safe output: atomic writes, and checks made before anything is written.

**Atomic writes.** A file is written to a temporary file beside the target, then
renamed onto it, so a reader (or a crash) never sees half a file. The file gets the
permissions a plain ``open`` would give it (``0666`` less the umask), not
``mkstemp``'s ``0600``.

**Output checks** (:func:`check_output_file`, :func:`check_output_dir`). A command never
deletes or replaces anything it did not write itself, and validates every output path
before it computes anything: a file output may not be a folder, nor lie under a file,
nor replace an existing file that is not an earlier output of the same kind (``looks_like``);
a folder output may not be a file, nor a folder holding files of anything else.
:class:`OutputError` says which, in one line.

It lives in `automata`, the lowest package that writes files, so that `automata`,
`synthesis` and `lfd` share it without importing upwards.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

_UMASK = os.umask(0)
os.umask(_UMASK)
FILE_MODE = 0o666 & ~_UMASK
DIR_MODE = 0o777 & ~_UMASK


class OutputError(ValueError):
    """An output path that cannot or may not be written; the message names it and says why."""


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success.

    ``suffix`` ends the temporary name, for writers that insist on an extension.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=suffix, dir=p.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        if os.path.isfile(tmp):
            os.chmod(tmp, FILE_MODE)
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json_atomic(path: str | Path, obj: Any) -> None:
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def write_csv_atomic(path: str | Path, rows: list[dict], columns: list[str] | None = None) -> None:
    """Rows of dicts as CSV with a header (default columns: the first row's keys; extra keys
    are left out), written atomically."""
    import csv

    columns = columns or (list(rows[0]) if rows else [])
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """The rows of a CSV file with a header, as dicts of strings."""
    import csv

    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _existing_ancestor(p: Path) -> Path:
    for anc in [p, *p.parents]:
        if anc.exists():
            return anc
    return Path(".")


def _check_parent(p: Path) -> None:
    anc = _existing_ancestor(p.parent)
    if not anc.is_dir():
        raise OutputError(f"{p}: cannot write there, {anc} is a file, not a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(f"{p}: cannot write in {anc} (permission denied)")


def _not_an_option(path: str | Path, kind: str) -> Path:
    """``Path(path)``, unless its name starts with ``--``: then it is an option that a path option
    took as its value (``lfd env show X --png --help`` wrote a picture named ``--help``)."""
    p = Path(path)
    if p.name.startswith("--"):
        raise OutputError(
            f"{p}: looks like an option, not a path for the {kind} (the option before it takes a "
            "path); give a path, or rename the output"
        )
    return p


def check_output_file(path: str | Path, kind: str, looks_like=None) -> Path:
    """Check that ``path`` may be written as a file of ``kind`` (see the module docstring).

    ``looks_like(path) -> bool`` tells an existing file that is an earlier output of this
    kind, which may be replaced; without it any existing regular file may be replaced.
    """
    p = _not_an_option(path, kind)
    if p.is_dir():
        raise OutputError(f"{p}: is a folder; give the path of a file to write the {kind} to")
    _check_parent(p)
    if p.exists():
        if not p.is_file():
            raise OutputError(f"{p}: exists and is not a regular file")
        if looks_like is not None and not _safely(looks_like, p):
            raise OutputError(
                f"{p}: exists and is not a {kind}; not replacing it (choose another path or remove it)"
            )
    return p


def check_output_dir(path: str | Path, kind: str, marker: str | tuple[str, ...]) -> Path:
    """Check that ``path`` may be written as a folder of ``kind`` (a plural noun, such as
    "demonstrations"): absent, empty, or an earlier output of this kind (it holds ``marker``, or
    one of them)."""
    p = _not_an_option(path, kind)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{p}: is a file; the {kind} go in a folder")
    if p.is_dir():
        entries = sorted(e.name for e in p.iterdir())
        markers = (marker,) if isinstance(marker, str) else marker
        if entries and not set(markers) & set(entries):
            shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise OutputError(
                f"{p}: holds other files ({shown}), not {kind}; not writing into it "
                "(choose another folder or empty it)"
            )
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f"{p}: cannot write in it (permission denied)")
    else:
        _check_parent(p)
    return p


def _safely(fn, p: Path) -> bool:
    try:
        return bool(fn(p))
    except (OSError, ValueError, UnicodeDecodeError):
        return False


def _head(p: Path, n: int = 4096) -> bytes:
    with open(p, "rb") as fh:
        return fh.read(n)


def json_format_is(*formats: str):
    """``looks_like`` for a JSON file whose ``format`` field is one of ``formats``."""

    def check(p: Path) -> bool:
        d = json.loads(p.read_text(encoding="utf-8"))
        return isinstance(d, dict) and d.get("format") in formats

    return check


def magic_is(prefix: bytes):
    """``looks_like`` for a binary file starting with ``prefix`` (PNG, GIF, zip)."""
    return lambda p: _head(p, len(prefix)) == prefix


def text_starts_with(*prefixes: str):
    """``looks_like`` for a text file starting with one of ``prefixes`` (DOT, PRISM, ...)."""
    return lambda p: _head(p).decode("utf-8").lstrip().startswith(prefixes)


PNG = magic_is(b"\x89PNG\r\n\x1a\n")
GIF = magic_is(b"GIF8")
ZIP = magic_is(b"PK\x03\x04")
DOT = text_starts_with("digraph", "graph", "strict")
SVG = text_starts_with("<?xml", "<svg", "<!DOCTYPE svg")
PDF = magic_is(b"%PDF")
#: The ``looks_like`` of a picture by its suffix.
PICTURE = {".png": PNG, ".svg": SVG, ".pdf": PDF}
