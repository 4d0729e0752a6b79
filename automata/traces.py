"""Label traces and their file formats.

**The trace convention** (used everywhere in the workbench). The trace of an
episode is the sequence of cell labels ``L(s0) L(s1) ... L(s_T)``:

* the first symbol is the label of the start cell (``empty`` on DistShift);
* one symbol follows per step, the label of the cell reached;
* the trace ends at the step where the episode ended: on entering a terminal
  cell (``atGoal`` or ``lava``, which is then the last symbol), or at the time
  limit. Absorbing repeats of a fixed-horizon wrapper are not part of it.

The end of a trace is not a symbol in any file: in a :class:`~automata.pdfa.PDFA`
it is the stop probability ``F(q)``. (For aalpy, which has no stop probability,
:mod:`automata.learn` appends the reserved symbol ``<stop>``.) Symbols are
non-empty strings without white space; ``<init>`` and ``<stop>`` are reserved.

**Formats** (:class:`TraceFormat`):

* ``jsonl``: one JSON list of strings per line, e.g. ``["empty", "empty", "atGoal"]``, or a
  labelled line ``{"trace": ["empty", "lava"], "accepted": false}``.
* ``abbadingo``: a header ``N alphabet_size``, then one line per trace,
  ``label length s1 s2 ...``; the label is 1 for an accepted trace and 0 for a rejected one.
* ``text``: one trace per line, symbols separated by spaces (every trace accepted).

**Accepted and rejected traces.** Labels travel with the traces
(:func:`iter_labelled_traces`, :func:`read_labelled_traces`, ``write_traces(...,
accepted=...)``): a rejected trace is one that must not satisfy the specification, such as a
demonstration that ended in lava. Formats without a label count every trace as accepted.

Readers stream (:func:`iter_traces` holds one line at a time) and raise
:class:`TraceFileError` naming the file, the line and the reason.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Sequence
from enum import Enum
from pathlib import Path

from automata.atomic import atomic_path
from automata.jsonfile import DECODER, DuplicateKeyError

Trace = list[str]
RESERVED = ("<init>", "<stop>")


_DECODER = DECODER  # refuses a key given twice (automata.jsonfile)


class TraceFormat(str, Enum):
    jsonl = "jsonl"
    abbadingo = "abbadingo"
    text = "text"


class TraceFileError(ValueError):
    """A malformed trace file: ``"{file}:{line}: {reason}"``."""

    def __init__(self, path: str | Path, line: int | None, reason: str) -> None:
        self.path, self.line, self.reason = str(path), line, reason
        where = f"{path}:{line}" if line is not None else str(path)
        super().__init__(f"{where}: {reason}")


def guess_format(path: str | Path) -> TraceFormat:
    """The format from the file's suffix: ``.jsonl``/``.json``, ``.abbadingo``/``.abb``/``.dat``, else text."""
    suf = Path(path).suffix.lower()
    if suf in (".jsonl", ".json", ".ndjson"):
        return TraceFormat.jsonl
    if suf in (".abbadingo", ".abb", ".dat"):
        return TraceFormat.abbadingo
    return TraceFormat.text


def _check_symbols(path, lineno: int, syms: Sequence, ok: set | None = None) -> None:
    """Raise TraceFileError unless every symbol is a non-empty string without white space
    and not reserved. ``ok`` caches symbols already checked (most traces reuse a few)."""
    if ok is not None:
        try:
            if ok.issuperset(syms):
                return
        except TypeError:  # an unhashable item, e.g. a JSON object
            pass
    for s in syms:
        if ok is not None and isinstance(s, str) and s in ok:
            continue
        if not isinstance(s, str) or not s or any(c.isspace() for c in s):
            raise TraceFileError(path, lineno, f"symbol {s!r} is not a non-empty string without white space")
        if s in RESERVED:
            raise TraceFileError(path, lineno, f"symbol {s!r} is reserved")
        if not s.isprintable() or not _encodable(s):
            raise TraceFileError(path, lineno, f"symbol {s!r} has a control or unpaired surrogate character")
        if ok is not None:
            ok.add(s)


def _encodable(s: str) -> bool:
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def check_symbol(s) -> str | None:
    """Why ``s`` cannot be a symbol (see the module docstring), or None if it can."""
    if not isinstance(s, str) or not s or any(c.isspace() for c in s):
        return f"symbol {s!r} is not a non-empty string without white space"
    if s in RESERVED:
        return f"symbol {s!r} is reserved"
    if not s.isprintable() or not _encodable(s):
        return f"symbol {s!r} has a control or unpaired surrogate character"
    return None


def open_text(p: Path):
    """A text handle on ``p``: UTF-8, gunzipped on the fly when the file is gzip-compressed. A
    byte-order mark at the start (Windows editors write one) is skipped, as YAML readers do.

    Raises :class:`TraceFileError` for a folder or a file that cannot be opened."""
    import gzip

    try:
        if p.is_dir():
            raise TraceFileError(p, None, "is a folder, not a trace file")
        with open(p, "rb") as fh:
            magic = fh.read(2)
        if magic == b"\x1f\x8b":
            return gzip.open(p, "rt", encoding="utf-8-sig")
        return open(p, encoding="utf-8-sig")
    except OSError as e:
        raise TraceFileError(p, None, f"cannot open: {e.strerror or e}") from None


def _bad_utf8(p: Path) -> tuple[int | None, bytes]:
    """The line and byte of the first invalid UTF-8 in ``p`` (decompressed if gzip)."""
    import gzip

    data = p.read_bytes()
    if data[:2] == b"\x1f\x8b":
        data = gzip.decompress(data)
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as e:
        return data.count(b"\n", 0, e.start) + 1, data[e.start : e.start + 1]
    return None, b""


def _is_json_object(line: str) -> bool:
    try:
        return isinstance(json.loads(line), dict)
    except ValueError:
        return False


def _sniff(p: Path, fmt: TraceFormat, first: str) -> None:
    """Refuse a file whose first line is plainly another format than ``fmt``."""
    line = first.strip()
    looks_json = (line.startswith("[") and line.endswith("]")) or (
        line.startswith("{") and line.endswith("}") and _is_json_object(line)
    )
    parts = line.split()
    looks_abb = len(parts) == 2 and all(x.isdigit() for x in parts)
    hint = {
        "jsonl": "--format jsonl (or name it .jsonl)",
        "abbadingo": "--format abbadingo (or name it .abbadingo)",
    }
    if fmt is TraceFormat.text and looks_json:
        raise TraceFileError(p, 1, f"looks like JSON Lines, not plain text; read it with {hint['jsonl']}")
    if fmt is TraceFormat.text and looks_abb:
        raise TraceFileError(
            p, 1, f"looks like an Abbadingo header ({line!r}); read it with {hint['abbadingo']}"
        )
    if fmt is TraceFormat.jsonl and looks_abb:
        raise TraceFileError(
            p, 1, f"looks like an Abbadingo header ({line!r}); read it with {hint['abbadingo']}"
        )


def _labelled(p: Path, lineno: int, d: dict) -> tuple[list, bool]:
    if set(d) - {"trace", "accepted"} or not isinstance(d.get("trace"), list):
        raise TraceFileError(
            p, lineno, 'expected a JSON list of symbols, or {"trace": [...], "accepted": true or false}'
        )
    acc = d.get("accepted", True)
    if not isinstance(acc, bool):
        raise TraceFileError(p, lineno, f'"accepted" must be true or false, got {acc!r}')
    return d["trace"], acc


def iter_traces(path: str | Path, fmt: TraceFormat | str | None = None) -> Iterator[Trace]:
    """Stream the traces of a file, one at a time, accepted and rejected alike (see the module
    docstring; :func:`iter_labelled_traces` gives the labels too)."""
    for trace, _ in iter_labelled_traces(path, fmt):
        yield trace


def iter_labelled_traces(
    path: str | Path, fmt: TraceFormat | str | None = None
) -> Iterator[tuple[Trace, bool]]:
    """Stream ``(trace, accepted)`` pairs (``accepted`` is True where the format has no label).
    The file may be gzip-compressed; a file that is not UTF-8, or plainly in another format, is
    refused."""
    p = Path(path)
    fmt = TraceFormat(fmt) if fmt is not None else guess_format(p)
    fh = open_text(p)
    pos = [0]  # the last line read, for errors raised while reading the next one
    try:
        yield from _iter_lines(p, fmt, fh, pos)
    except UnicodeDecodeError as e:
        line, byte = _bad_utf8(p)
        raise TraceFileError(p, line, f"not UTF-8 text (byte {byte!r}: {e.reason})") from None
    except EOFError:
        raise TraceFileError(p, None, "a truncated gzip file") from None
    except OSError as e:  # gzip.BadGzipFile and the like
        raise TraceFileError(p, None, f"cannot read: {e}") from None
    finally:
        fh.close()


def _iter_lines(p: Path, fmt: TraceFormat, fh, pos: list[int]) -> Iterator[tuple[Trace, bool]]:
    if fmt is TraceFormat.abbadingo:
        yield from _iter_abbadingo(p, fh, pos)
        return
    n = 0
    ok: set[str] = set()
    for lineno, raw in enumerate(fh, start=1):
        if lineno == 1:
            _sniff(p, fmt, raw)
        pos[0] = lineno
        line = raw.strip()
        if not line:
            raise TraceFileError(p, lineno, "empty line where a trace is required")
        if fmt is TraceFormat.jsonl:
            try:
                # raw_decode on the stripped line: json.loads without its
                # per-call type check and trailing-whitespace regex.
                tr, end = _DECODER.raw_decode(line)
            except json.JSONDecodeError as e:
                raise TraceFileError(p, lineno, f"not valid JSON ({e.msg} at column {e.colno})") from None
            except DuplicateKeyError as e:
                raise TraceFileError(p, lineno, str(e)) from None
            except ValueError as e:  # e.g. an integer of more than 4300 digits
                raise TraceFileError(p, lineno, f"not valid JSON ({str(e).split(';')[0]})") from None
            except RecursionError:
                raise TraceFileError(p, lineno, "not valid JSON (nested too deeply)") from None
            if end != len(line):
                raise TraceFileError(p, lineno, f"not valid JSON (extra data at column {end + 1})")
            accepted = True
            if isinstance(tr, dict):
                tr, accepted = _labelled(p, lineno, tr)
            elif not isinstance(tr, list):
                raise TraceFileError(p, lineno, f"expected a JSON list of symbols, got {type(tr).__name__}")
        else:
            tr, accepted = line.split(), True
        _check_symbols(p, lineno, tr, ok)
        n += 1
        yield tr, accepted
    if n == 0:
        raise TraceFileError(p, None, "no traces (the file is empty)")


def _iter_abbadingo(p: Path, fh, pos: list[int] | None = None) -> Iterator[tuple[Trace, bool]]:
    pos = pos if pos is not None else [0]
    header = fh.readline()
    if not header.strip():
        raise TraceFileError(
            p,
            1,
            "missing header 'N alphabet_size'"
            if header == ""
            else "empty line where the header 'N alphabet_size' is required",
        )
    parts = header.split()
    try:
        n_expected, alpha = int(parts[0]), int(parts[1])
        if len(parts) != 2 or n_expected < 0 or alpha < 0:
            raise ValueError
    except (ValueError, IndexError):
        raise TraceFileError(p, 1, f"header must be 'N alphabet_size', got {header.strip()!r}") from None
    seen: set[str] = set()
    ok: set[str] = set()
    n = 0
    pos[0] = 1
    for lineno, raw in enumerate(fh, start=2):
        pos[0] = lineno
        line = raw.strip()
        if not line:
            raise TraceFileError(p, lineno, "empty line where a trace is required")
        parts = line.split()
        if len(parts) < 2:
            raise TraceFileError(p, lineno, "expected 'label length s1 s2 ...'")
        if parts[0] not in ("0", "1"):
            raise TraceFileError(p, lineno, f"label field {parts[0]!r} must be 1 (accepted) or 0 (rejected)")
        try:
            length = int(parts[1])
        except ValueError:
            raise TraceFileError(p, lineno, f"length field {parts[1]!r} is not an integer") from None
        syms = parts[2:]
        if length != len(syms):
            raise TraceFileError(
                p, lineno, f"length field says {length} but the line has {len(syms)} symbols"
            )
        _check_symbols(p, lineno, syms, ok)
        seen.update(syms)
        if len(seen) > alpha:
            raise TraceFileError(p, lineno, f"more than alphabet_size={alpha} distinct symbols")
        n += 1
        yield syms, parts[0] == "1"
    if n != n_expected:
        raise TraceFileError(p, 1, f"header says {n_expected} traces but the file has {n}")
    if n == 0:
        raise TraceFileError(p, 1, "no traces (the header says 0 and no trace follows it)")


def read_traces(path: str | Path, fmt: TraceFormat | str | None = None) -> list[Trace]:
    """All traces of a file as a list, accepted and rejected alike (see :func:`iter_traces`)."""
    return list(iter_traces(path, fmt))


def read_labelled_traces(
    path: str | Path, fmt: TraceFormat | str | None = None
) -> tuple[list[Trace], list[bool]]:
    """The traces of a file and, per trace, whether it is accepted (:func:`iter_labelled_traces`)."""
    pairs = list(iter_labelled_traces(path, fmt))
    return [t for t, _ in pairs], [a for _, a in pairs]


def check_labels_agree(
    path: str | Path,
    traces: Sequence[Sequence[str]],
    accepted: Sequence[bool],
    fmt: TraceFormat | str | None = None,
) -> None:
    """Refuse (:class:`TraceFileError`) the first trace of a file read with
    :func:`read_labelled_traces` that has both labels, naming the line of its later occurrence
    and of the earlier one with the other label (one trace per line; Abbadingo's header is line 1)."""
    p = Path(path)
    fmt = TraceFormat(fmt) if fmt is not None else guess_format(p)
    first = 2 if fmt is TraceFormat.abbadingo else 1
    seen: dict[tuple[bool, tuple[str, ...]], int] = {}
    for i, (t, a) in enumerate(zip(traces, accepted, strict=True)):
        key = tuple(t)
        other = seen.get((not a, key))
        if other is not None:
            label, was = ("accepted", "rejected") if a else ("rejected", "accepted")
            raise TraceFileError(
                p, i + first, f"this trace is labelled {label}, and {was} on line {other + first}"
            )
        seen.setdefault((bool(a), key), i)


def write_traces(
    path: str | Path,
    traces: Iterable[Sequence[str]],
    fmt: TraceFormat | str | None = None,
    accepted: Sequence[bool] | None = None,
) -> None:
    """Write traces atomically (temporary file, then rename), with their labels where the format
    holds them (``accepted``; default: every trace accepted): Abbadingo's first field, and
    ``{"trace": [...], "accepted": false}`` lines in JSON Lines for the rejected ones. Plain text
    has no labels, so it refuses rejected traces."""
    p = Path(path)
    fmt = TraceFormat(fmt) if fmt is not None else guess_format(p)
    traces = [list(t) for t in traces]
    accepted = [True] * len(traces) if accepted is None else [bool(a) for a in accepted]
    if len(accepted) != len(traces):
        raise ValueError(f"{len(traces)} traces but {len(accepted)} labels")
    if fmt is TraceFormat.text and not all(accepted):
        raise TraceFileError(p, None, "plain text cannot label rejected traces; use jsonl or abbadingo")
    ok: set[str] = set()
    for i, t in enumerate(traces):
        _check_symbols(p, i + 1, t, ok)
        if fmt is TraceFormat.text and not t:
            raise TraceFileError(p, i + 1, "the text format cannot hold an empty trace")
    with atomic_path(p) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        for line in trace_lines(traces, fmt, accepted):
            fh.write(line + "\n")


def trace_lines(
    traces: Sequence[Sequence[str]], fmt: TraceFormat | str, accepted: Sequence[bool] | None = None
) -> Iterator[str]:
    """The lines of a trace file of ``fmt`` (without newlines), header included."""
    fmt = TraceFormat(fmt)
    accepted = [True] * len(traces) if accepted is None else accepted
    if fmt is TraceFormat.jsonl:
        for t, a in zip(traces, accepted):
            yield json.dumps(list(t)) if a else json.dumps({"trace": list(t), "accepted": False})
    elif fmt is TraceFormat.abbadingo:
        alphabet = {s for t in traces for s in t}
        yield f"{len(traces)} {len(alphabet)}"
        for t, a in zip(traces, accepted):
            yield " ".join(["1" if a else "0", str(len(t)), *t])
    else:
        for t in traces:
            yield " ".join(t)
