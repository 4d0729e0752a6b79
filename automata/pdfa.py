"""Probabilistic deterministic finite automata (PDFA) with explicit stop probabilities.

A PDFA is ``(Q, Sigma, delta, q0, P, F)``: in state ``q`` it emits symbol ``x``
with probability ``P(q, x)`` and moves to ``delta(q, x)``, or stops with
probability ``F(q)``; ``sum_x P(q, x) + F(q) = 1``. The probability of a trace
``x1 ... xn`` is ``P(q0, x1) P(q1, x2) ... P(q_{n-1}, xn) F(q_n)``, with
``q_i = delta(q_{i-1}, x_i)``. Traces follow the convention of
:mod:`automata.traces`: the first symbol is the start cell's label.

Arrays: ``delta[q, x]`` (int, ``-1`` where ``P[q, x] = 0``), ``P[q, x]`` and
``F[q]``, with ``x`` an index into ``alphabet``.
"""

from __future__ import annotations

import heapq
import json
import math
import shutil
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from automata.atomic import atomic_path, write_text_atomic
from automata.jsonfile import DuplicateKeyError, loads

FORMAT_NAME = "lfd-pdfa"
FORMAT_VERSION = 1
TOL = 1e-6


class PDFAError(ValueError):
    """An invalid PDFA or a corrupt PDFA file."""


def collapse_repeats(trace: Sequence[str]) -> list[str]:
    """The trace with each run of a repeated symbol kept once: ``a a b b b a`` is ``a b a``."""
    return [x for i, x in enumerate(trace) if i == 0 or trace[i - 1] != x]


def read_json(p: Path, what: str):
    """The JSON value in the file ``p``; :class:`PDFAError` naming ``p`` when it cannot be read
    or is not JSON (``what`` says what the file should have been)."""
    try:
        return loads(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise PDFAError(f"{p}: cannot read: {e.strerror}") from None
    except DuplicateKeyError as e:
        raise PDFAError(f"{p}: {what} ({e})") from None
    except (ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError, huge integers
        raise PDFAError(f"{p}: {what} (not JSON: {e})") from None


@dataclass(frozen=True, eq=False)
class PDFA:
    """A validated PDFA (see the module docstring).

    Attributes:
        alphabet: the symbols, ``Sigma``; ``x`` indexes into it.
        delta: ``[Q, |Sigma|]`` int, the next state, or -1 where ``P[q, x] = 0``.
        P: ``[Q, |Sigma|]`` float, emission probabilities.
        F: ``[Q]`` float, stop probabilities.
        q0: the initial state.
    """

    alphabet: tuple[str, ...]
    delta: np.ndarray
    P: np.ndarray
    F: np.ndarray
    q0: int = 0

    def __repr__(self) -> str:
        return (
            f"PDFA({self.n_states} states over {list(self.alphabet)}, "
            f"{int((self.P > 0).sum())} transitions, {int((self.F > 0).sum())} can stop)"
        )

    def __post_init__(self) -> None:
        Q, K = self.P.shape if self.P.ndim == 2 else (-1, -1)
        if self.P.ndim != 2 or len(self.alphabet) != K:
            raise PDFAError(f"P must be [Q, {len(self.alphabet)}], got {self.P.shape}")
        if self.delta.shape != (Q, K) or self.F.shape != (Q,):
            raise PDFAError(f"delta must be [Q, |Sigma|] and F [Q]; got {self.delta.shape}, {self.F.shape}")
        if len(set(self.alphabet)) != K:
            raise PDFAError("alphabet has repeated symbols")
        if not 0 <= self.q0 < Q:
            raise PDFAError(f"q0={self.q0} is not a state (Q={Q})")
        if (self.P < -TOL).any() or (self.F < -TOL).any():
            raise PDFAError("probabilities must be non-negative")
        tot = self.P.sum(axis=1) + self.F
        if not np.allclose(tot, 1.0, atol=TOL):
            q = int(np.argmax(np.abs(tot - 1)))
            raise PDFAError(f"in state {q} emissions plus stop sum to {tot[q]:.6g}, not 1")
        defined = self.delta >= 0
        if (self.P > 0)[~defined].any():
            raise PDFAError("delta is undefined where P > 0")
        if (self.delta >= Q).any():
            raise PDFAError("delta points outside the states")
        # Canonical: undefined where P = 0.
        object.__setattr__(self, "delta", np.where(self.P > 0, self.delta, -1).astype(np.int64))
        for arr in (self.delta, self.P, self.F):
            arr.setflags(write=False)

    # --- basic accessors -----------------------------------------------------
    @property
    def n_states(self) -> int:
        return len(self.F)

    @property
    def symbol_index(self) -> dict[str, int]:
        return {s: i for i, s in enumerate(self.alphabet)}

    def next_state(self, q: int | np.ndarray, x: int | np.ndarray) -> int | np.ndarray:
        """``delta(q, x)`` for symbol indices ``x`` (vectorized); -1 where undefined or q is -1."""
        q, x = np.asarray(q), np.asarray(x)
        ok = (q >= 0) & (x >= 0)
        out = np.where(ok, self.delta[np.maximum(q, 0), np.maximum(x, 0)], -1)
        return int(out) if out.ndim == 0 else out

    def encode(self, trace: Sequence[str]) -> np.ndarray:
        """Symbol indices of a trace; -1 for symbols outside the alphabet."""
        idx = self.symbol_index
        return np.array([idx.get(s, -1) if isinstance(s, str) else -1 for s in trace], dtype=np.int64)

    # --- probabilities -------------------------------------------------------
    def log_prob(self, traces: Sequence[str] | Iterable[Sequence[str]]) -> float | np.ndarray:
        """Log-probability of one trace (a list of symbols) or, vectorized, of many.

        Returns ``-inf`` for an impossible trace (an unknown symbol, an emission of
        probability 0, or stopping where ``F = 0``) and never raises on those.
        """
        if isinstance(traces, (list, tuple)) and (len(traces) == 0 or isinstance(traces[0], str)):
            return float(self._log_prob_many([traces])[0])
        return self._log_prob_many(list(traces))

    def prob(self, traces):
        lp = self.log_prob(traces)
        return float(np.exp(lp)) if np.ndim(lp) == 0 else np.exp(lp)

    def _log_prob_many(self, traces: list[Sequence[str]]) -> np.ndarray:
        n = len(traces)
        if n == 0:
            return np.zeros(0)
        lens = np.array([len(t) if isinstance(t, (list, tuple)) else 0 for t in traces], dtype=np.int64)
        L = int(lens.max()) if n else 0
        idx = self.symbol_index
        codes = np.full((n, max(L, 1)), -1, dtype=np.int64)
        for i, t in enumerate(traces):
            if isinstance(t, (list, tuple)) and t:
                codes[i, : len(t)] = [idx.get(s, -1) if isinstance(s, str) else -1 for s in t]
        with np.errstate(divide="ignore"):
            logP = np.log(self.P)
            logF = np.log(self.F)
        q = np.full(n, self.q0, dtype=np.int64)
        lp = np.zeros(n)
        for j in range(L):
            active = j < lens
            x = codes[:, j]
            bad = active & ((x < 0) | (q < 0))
            lp[bad] = -np.inf
            ok = active & ~bad
            qo, xo = q[ok], x[ok]
            lp[ok] += logP[qo, xo]
            q2 = q.copy()
            q2[ok] = self.delta[qo, xo]
            q2[bad] = -1
            q = q2
        alive = q >= 0
        lp[alive] += logF[q[alive]]
        lp[~alive] = -np.inf
        bad_input = np.array([not isinstance(t, (list, tuple)) for t in traces])
        lp[bad_input] = -np.inf
        return lp

    def perplexity(self, traces: Iterable[Sequence[str]]) -> float:
        """``exp(-sum log p(w) / sum (|w| + 1))``: per-symbol perplexity, the stop counted as a symbol.

        ``inf`` if any trace is impossible.
        """
        traces = list(traces)
        lp = self._log_prob_many(traces)
        n_sym = sum(len(t) + 1 for t in traces)
        if not np.isfinite(lp).all():
            return math.inf
        return float(np.exp(-lp.sum() / n_sym))

    def sample(
        self, n: int, rng: np.random.Generator | int | None = None, max_len: int = 100_000
    ) -> list[list[str]]:
        """Draw ``n`` traces. Raises ``PDFAError`` if one grows past ``max_len``."""
        rng = np.random.default_rng(rng)
        K = len(self.alphabet)
        cum = np.cumsum(np.concatenate([self.P, self.F[:, None]], axis=1), axis=1)
        cum[:, -1] = 2.0
        out: list[list[int]] = [[] for _ in range(n)]
        q = np.full(n, self.q0, dtype=np.int64)
        alive = np.ones(n, dtype=bool)
        steps = 0
        while alive.any():
            ids = np.flatnonzero(alive)
            u = rng.random(len(ids))
            x = (u[:, None] >= cum[q[ids]]).sum(axis=1)
            stop = x == K
            alive[ids[stop]] = False
            go = ids[~stop]
            for i, xi in zip(go, x[~stop]):
                out[i].append(int(xi))
            q[go] = self.delta[q[go], x[~stop]]
            steps += 1
            if steps > max_len:
                raise PDFAError(f"a sampled trace is longer than max_len={max_len}")
        return [[self.alphabet[i] for i in t] for t in out]

    def string_probs(self, max_len: int) -> dict[tuple[str, ...], float]:
        """The probability of every trace of length ``<= max_len`` with probability > 0."""
        out: dict[tuple[str, ...], float] = {}
        frontier = [((), self.q0, 1.0)]
        for _ in range(max_len + 1):
            nxt = []
            for w, q, p in frontier:
                if self.F[q] > 0:
                    out[w] = p * self.F[q]
                for x in np.flatnonzero(self.P[q] > 0):
                    nxt.append((w + (self.alphabet[x],), int(self.delta[q, x]), p * self.P[q, x]))
            frontier = nxt
        return out

    def most_likely(
        self, k: int = 5, max_len: int = 1000, max_expansions: int = 200_000
    ) -> list[tuple[list[str], float]]:
        """The ``k`` most likely traces with their probabilities (best-first search).

        The search is bounded: traces longer than ``max_len`` are not considered, and it stops
        after ``max_expansions`` expansions, returning the (most likely) traces found so far. A
        PDFA that can never stop (no state with ``F > 0`` reachable) has no trace: ``[]``.
        """
        if not self.can_stop():
            return []
        heap: list = [(-0.0, 0, False, (), self.q0)]  # (neg logp, tiebreak, is_final, word, q)
        out: list[tuple[list[str], float]] = []
        counter = 1
        with np.errstate(divide="ignore"):
            logP, logF = np.log(self.P), np.log(self.F)
        expansions = 0
        while heap and len(out) < k and expansions < max_expansions:
            nlp, _, final, w, q = heapq.heappop(heap)
            if final:
                out.append((list(w), float(math.exp(-nlp))))
                continue
            if len(w) > max_len:
                continue
            expansions += 1
            if self.F[q] > 0:
                heapq.heappush(heap, (nlp - logF[q], counter, True, w, q))
                counter += 1
            for x in np.flatnonzero(self.P[q] > 0):
                heapq.heappush(
                    heap, (nlp - logP[q, x], counter, False, (*w, self.alphabet[x]), int(self.delta[q, x]))
                )
                counter += 1
        return out

    def with_unseen(self, symbols: Sequence[str], mass: float) -> PDFA:
        """This PDFA with the ``symbols`` it does not know made possible: in every state each of them
        gets probability ``mass / n`` (``n`` the number of new symbols) and leaves the state
        unchanged (the symbol is skipped), and the rest is scaled by ``1 - mass``.

        So a label no training trace showed is no longer forbidden, and a trace that ends on it
        still needs the state it ends in to stop (``F > 0``): for specifications learned from
        gridworld traces, which stop only after ``atGoal``, an unseen terminal label such as
        ``lava`` stays rejected. Symbols already in the alphabet keep their probabilities.
        """
        if not 0.0 <= mass < 1.0:
            raise PDFAError(f"the smoothing mass must be in [0, 1), got {mass}")
        new = [x for x in dict.fromkeys(symbols) if x not in self.symbol_index]
        if not new or mass == 0.0:
            return self
        Q, n = self.n_states, len(new)
        P = np.concatenate([self.P * (1 - mass), np.full((Q, n), mass / n)], axis=1)
        delta = np.concatenate([self.delta, np.repeat(np.arange(Q)[:, None], n, axis=1)], axis=1)
        return PDFA((*self.alphabet, *new), delta, P, self.F * (1 - mass), self.q0)

    def with_stutter(self, rho: float, symbols: Sequence[str] | None = None) -> PDFA:
        """This PDFA made indifferent to how long a label lasts: in every state, the symbol just
        read may repeat with probability ``rho``, leaving the state unchanged (only the ``symbols``
        given, default all: in a gridworld a terminal label ends the episode and never repeats).

        The states are the reachable pairs ``(q, x)``, ``x`` the last symbol read (none at the
        start). In ``(q, x)``: ``x`` again with probability ``rho + (1 - rho) P(q, x)``, staying in
        ``(q, x)``; another symbol ``y`` with ``(1 - rho) P(q, y)``, to ``(delta(q, y), y)``; stop with
        ``(1 - rho) F(q)``. For a PDFA learned from traces with repeated labels collapsed
        (:func:`collapse_repeats`; then ``P(q, x) = 0`` for the ``x`` that led to ``q``), a trace has
        probability > 0 exactly when its collapsed form has: a specification of the order of the
        labels, not of their durations, which carries to layouts of other sizes.
        """
        if not 0.0 < rho < 1.0:
            raise PDFAError(f"the stutter probability must be in (0, 1), got {rho}")
        K = len(self.alphabet)
        may = np.ones(K, dtype=bool) if symbols is None else np.isin(np.array(self.alphabet), list(symbols))
        index = {(self.q0, -1): 0}
        pairs = [(self.q0, -1)]
        rows_P, rows_d, F = [], [], []
        i = 0
        while i < len(pairs):
            q, last = pairs[i]
            r = rho if (last >= 0 and may[last]) else 0.0
            P = (1.0 - r) * self.P[q].copy()
            d = np.full(K, -1, dtype=np.int64)
            for y in np.flatnonzero(self.P[q] > 0):
                if y == last:
                    continue
                nxt = (int(self.delta[q, y]), int(y))
                if nxt not in index:
                    index[nxt] = len(pairs)
                    pairs.append(nxt)
                d[y] = index[nxt]
            if r > 0:
                P[last] += r
                d[last] = i
            elif last >= 0 and self.P[q, last] > 0:  # no stutter on it: the original transition
                nxt = (int(self.delta[q, last]), int(last))
                if nxt not in index:
                    index[nxt] = len(pairs)
                    pairs.append(nxt)
                d[last] = index[nxt]
            rows_P.append(P)
            rows_d.append(d)
            F.append((1.0 - r) * self.F[q])
            i += 1
        P = np.array(rows_P)
        F = np.array(F)
        return PDFA(self.alphabet, np.array(rows_d), P, F, 0)

    def can_stop(self) -> bool:
        """Whether some trace has probability > 0: a state with ``F > 0`` is reachable from ``q0``."""
        return bool((self.F[self.reachable()] > 0).any())

    def reachable(self) -> np.ndarray:
        """Bool ``[Q]``: states reachable from ``q0``."""
        seen = np.zeros(self.n_states, dtype=bool)
        stack = [self.q0]
        seen[self.q0] = True
        while stack:
            q = stack.pop()
            for q2 in self.delta[q][self.delta[q] >= 0]:
                if not seen[q2]:
                    seen[q2] = True
                    stack.append(int(q2))
        return seen

    # --- serialisation -------------------------------------------------------
    def to_dict(self) -> dict:
        trans = []
        for q in range(self.n_states):
            for x in np.flatnonzero(self.P[q] > 0):
                trans.append([q, self.alphabet[x], float(self.P[q, x]), int(self.delta[q, x])])
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "alphabet": list(self.alphabet),
            "n_states": self.n_states,
            "initial": self.q0,
            "stop": [float(f) for f in self.F],
            "transitions": trans,
        }

    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> PDFA:
        try:
            if d.get("format") != FORMAT_NAME:
                raise PDFAError(f"not a PDFA file (format is {d.get('format')!r}, expected {FORMAT_NAME!r})")
            if d.get("version") != FORMAT_VERSION:
                raise PDFAError(
                    f"unsupported PDFA format version {d.get('version')!r} (this reads {FORMAT_VERSION})"
                )
            from automata.traces import check_symbol

            def index(v, what: str) -> int:  # int() would take true, 3.5 and "2"
                if not isinstance(v, int) or isinstance(v, bool):
                    raise PDFAError(f"{what} must be an integer, got {v!r}")
                return v

            def number(v, what: str) -> float:
                if not isinstance(v, int | float) or isinstance(v, bool):
                    raise PDFAError(f"{what} must be a number, got {v!r}")
                return float(v)

            if not isinstance(d["alphabet"], list):
                raise PDFAError(f"'alphabet' must be a list of symbols, got {d['alphabet']!r}")
            alphabet = tuple(d["alphabet"])
            for s in alphabet:
                why = check_symbol(s)
                if why is not None:
                    raise PDFAError(f"alphabet: {why}")
            Q = index(d["n_states"], "'n_states'")
            if not isinstance(d["stop"], list) or len(d["stop"]) != Q:
                raise PDFAError(f"'stop' must list one probability per state ({Q})")
            stop = [number(f, f"'stop'[{q}]") for q, f in enumerate(d["stop"])]
            idx = {s: i for i, s in enumerate(alphabet)}
            P = np.zeros((Q, len(alphabet)))
            delta = np.full((Q, len(alphabet)), -1, dtype=np.int64)
            for q, sym, p, q2 in d["transitions"]:
                if sym not in idx:
                    raise PDFAError(f"transition on {sym!r}, which is not in the alphabet")
                q, q2 = index(q, "a transition's source"), index(q2, "a transition's target")
                if not (0 <= q < Q and 0 <= q2 < Q):
                    raise PDFAError(f"transition {[q, sym, p, q2]} names a state outside 0..{Q - 1}")
                P[q, idx[sym]] = number(p, f"the probability of transition {[q, sym, p, q2]}")
                delta[q, idx[sym]] = q2
            return cls(
                alphabet=alphabet,
                delta=delta,
                P=P,
                F=np.asarray(stop, dtype=float),
                q0=index(d["initial"], "'initial'"),
            )
        except PDFAError as e:
            raise PDFAError(f"{source}: {e}") from None
        except (KeyError, TypeError, ValueError, IndexError) as e:
            raise PDFAError(f"{source}: corrupt PDFA file ({type(e).__name__}: {e})") from None

    def save(self, path: str | Path) -> None:
        """JSON with a format name and version, written atomically."""
        write_text_atomic(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> PDFA:
        p = Path(path)
        d = read_json(p, "corrupt PDFA file")
        if not isinstance(d, dict):
            raise PDFAError(f"{p}: corrupt PDFA file (not a JSON object)")
        return cls.from_dict(d, source=str(p))

    def to_dot(self, precision: int = 3) -> str:
        """Graphviz DOT: states labelled with their stop probability, edges ``symbol : P``."""
        lines = [
            "digraph PDFA {",
            "  rankdir=LR;",
            '  node [shape=circle, fontname="Helvetica"];',
            "  __start [shape=point];",
        ]
        for q in range(self.n_states):
            shape = "doublecircle" if self.F[q] > 0 else "circle"
            lines.append(f'  q{q} [shape={shape}, label="q{q}\\nstop {self.F[q]:.{precision}g}"];')
        lines.append(f"  __start -> q{self.q0};")
        for q in range(self.n_states):
            for x in np.flatnonzero(self.P[q] > 0):
                lab = self.alphabet[x].replace('"', '\\"')
                lines.append(f'  q{q} -> q{self.delta[q, x]} [label="{lab} : {self.P[q, x]:.{precision}g}"];')
        lines.append("}")
        return "\n".join(lines) + "\n"

    def write_dot(self, path: str | Path, png: bool = False) -> Path | None:
        """Write DOT; with ``png=True`` also render ``path.png`` if graphviz's ``dot`` is installed.

        Returns the PNG path, or None when no picture was made.
        """
        write_text_atomic(path, self.to_dot())
        if png and shutil.which("dot"):
            out = Path(path).with_suffix(".png")
            with atomic_path(out) as tmp:
                subprocess.run(["dot", "-Tpng", str(path), "-o", str(tmp)], check=True, capture_output=True)
            return out
        return None


def pdfa_from_table(
    alphabet: Sequence[str],
    table: dict[int, dict[str, tuple[float, int]]],
    stop: dict[int, float],
    q0: int = 0,
) -> PDFA:
    """Build a PDFA by hand: ``table[q][symbol] = (P, next_state)`` and ``stop[q] = F``."""
    Q = 1 + max([q0, *table, *stop, *[q2 for row in table.values() for _, q2 in row.values()]])
    idx = {s: i for i, s in enumerate(alphabet)}
    P = np.zeros((Q, len(alphabet)))
    delta = np.full((Q, len(alphabet)), -1, dtype=np.int64)
    for q, row in table.items():
        for s, (p, q2) in row.items():
            P[q, idx[s]], delta[q, idx[s]] = p, q2
    F = np.array([stop.get(q, 0.0) for q in range(Q)])
    return PDFA(tuple(alphabet), delta, P, F, q0)


def canonical_order(pdfa: PDFA) -> list[int]:
    """The states reachable from ``q0``, breadth-first, successors in alphabet order."""
    order, seen = [pdfa.q0], {pdfa.q0}
    for q in order:  # grows while iterating: a BFS queue
        for q2 in pdfa.delta[q]:
            if q2 >= 0 and int(q2) not in seen:
                seen.add(int(q2))
                order.append(int(q2))
    return order


def canonical(pdfa: PDFA) -> PDFA:
    """The same PDFA with its reachable states renumbered by :func:`canonical_order` (others dropped)."""
    order = canonical_order(pdfa)
    new = np.full(pdfa.n_states, -1, dtype=np.int64)
    new[order] = np.arange(len(order))
    delta = pdfa.delta[order]
    delta = np.where(delta >= 0, new[np.maximum(delta, 0)], -1)
    return PDFA(pdfa.alphabet, delta, pdfa.P[order], pdfa.F[order], 0)


def isomorphic(a: PDFA, b: PDFA, atol: float = 1e-9) -> bool:
    """Whether two PDFAs are equal up to renaming states (their reachable parts).

    Both are put in canonical form (:func:`canonical`) over ``a``'s symbol order;
    then ``delta`` must be equal and ``P``, ``F`` equal within ``atol``. PDFAs
    over different symbol sets are never isomorphic.
    """
    if set(a.alphabet) != set(b.alphabet) or len(a.alphabet) != len(b.alphabet):
        return False
    cols = [b.alphabet.index(s) for s in a.alphabet]
    b = PDFA(a.alphabet, b.delta[:, cols], b.P[:, cols], b.F, b.q0)
    ca, cb = canonical(a), canonical(b)
    return (
        ca.n_states == cb.n_states
        and bool((ca.delta == cb.delta).all())
        and bool(np.allclose(ca.P, cb.P, rtol=0, atol=atol))
        and bool(np.allclose(ca.F, cb.F, rtol=0, atol=atol))
    )
