"""Deterministic finite automata over labels: hand-written specifications and task automata.

A :class:`DFA` is ``(Q, Sigma, delta, q0, accepting)`` with a total transition table
``delta[q, x]``. Its language is the set of label traces it accepts; the convention of
:mod:`automata.traces` applies (the start cell's label first; the trace ends where the
episode ends). A state from which no accepting state can be reached is *rejecting*: a run
that enters one has failed for good.

**File format** (JSON, ``"format": "lfd-dfa"``, version 1)::

    {"format": "lfd-dfa", "version": 1,
     "alphabet": ["empty", "atGoal", "lava"],
     "states": ["running", "done"], "initial": "running", "accepting": ["done"],
     "transitions": [["running", "empty", "running"], ["running", "atGoal", "done"]]}

States are named; a transition that is not listed goes to an implicit rejecting sink. The
symbol ``"*"`` in a transition stands for every symbol *outside* the alphabet (a label the DFA
does not name, such as a waypoint of another layout): ``["dry", "*", "dry"]`` keeps such
labels in ``dry``. Without a ``"*"`` transition, a label outside ``alphabet`` is rejected.
``"*"`` may not be a symbol of the alphabet. :meth:`DFA.over` spells the ``"*"`` transitions
out for a given set of labels (a layout's), which :meth:`DFA.to_pdfa` needs.

**For synthesis** a DFA becomes a PDFA (:meth:`DFA.to_pdfa`) whose support is the DFA's
language: in every live state each symbol that keeps the run alive gets probability
``1 / (k + 1)``, stopping gets the same where the state accepts. The ``reach`` objective
then maximises the probability that the trace is accepted; ``likelihood`` also prefers
short traces (each step multiplies by ``1 / (k + 1)``).

Built-in specifications (:data:`BUILTIN`): ``no-lava-until-goal`` (reach ``atGoal``,
never ``lava``, any other label freely) and ``universal`` (any trace over a given
alphabet). Task automata (:mod:`lfd.tasks` builds its tasks from them): :func:`avoid_until_goal`,
:func:`drying_off` (Vazquez-Chanlatte et al., NeurIPS 2018) and :func:`ordered_visits`.

**Comparing automata.** :meth:`DFA.from_support` reads a PDFA's support as a DFA (a trace is
accepted exactly when the PDFA gives it probability > 0), and :func:`product` runs two DFAs
side by side, so that questions such as "which traces does one accept and the other reject"
become reachability questions on one automaton.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from automata.atomic import write_text_atomic
from automata.jsonfile import DuplicateKeyError, loads
from automata.pdfa import PDFA, PDFAError, read_json

FORMAT_NAME, FORMAT_VERSION = "lfd-dfa", 1
OTHER = "*"  # in a DFA file: every symbol outside the alphabet


@dataclass(frozen=True, eq=False)
class DFA:
    """A validated DFA (see the module docstring).

    Attributes:
        alphabet: the symbols.
        delta: ``[Q, |Sigma|]`` int, the successor of every state on every symbol (total).
        accepting: ``[Q]`` bool.
        q0: the initial state.
        names: a name per state.
        other: ``[Q]`` int, the successor of every state on a symbol outside the alphabet, or
            None: such symbols are rejected (the file format's ``"*"``).
    """

    alphabet: tuple[str, ...]
    delta: np.ndarray
    accepting: np.ndarray
    q0: int = 0
    names: tuple[str, ...] = ()
    other: np.ndarray | None = None

    def __post_init__(self) -> None:
        Q = len(self.accepting)
        if self.delta.shape != (Q, len(self.alphabet)):
            raise PDFAError(
                f"delta must be [Q, |Sigma|] = [{Q}, {len(self.alphabet)}], got {self.delta.shape}"
            )
        if len(set(self.alphabet)) != len(self.alphabet):
            raise PDFAError("alphabet has repeated symbols")
        if Q and (self.delta.min() < 0 or self.delta.max() >= Q):
            raise PDFAError("delta points outside the states")
        if not 0 <= self.q0 < Q:
            raise PDFAError(f"initial state {self.q0} is not a state (Q={Q})")
        if OTHER in self.alphabet:
            raise PDFAError(f"{OTHER!r} stands for the symbols outside the alphabet; it cannot be one")
        if self.other is not None:
            object.__setattr__(self, "other", np.asarray(self.other, dtype=np.int64))
            if self.other.shape != (Q,) or (Q and (self.other.min() < 0 or self.other.max() >= Q)):
                raise PDFAError(f"other must be [Q] = [{Q}] states, got {self.other}")
        if not self.names:
            object.__setattr__(self, "names", tuple(f"q{i}" for i in range(Q)))
        if len(self.names) != Q or len(set(self.names)) != Q:
            raise PDFAError(f"names must be {Q} distinct state names, got {list(self.names)}")
        for arr in (self.delta, self.accepting, self.other):
            if arr is not None:
                arr.setflags(write=False)

    def __repr__(self) -> str:
        return f"DFA({self.n_states} states over {list(self.alphabet)}, accepting {[self.names[q] for q in np.flatnonzero(self.accepting)]})"

    @property
    def n_states(self) -> int:
        return len(self.accepting)

    def live(self) -> np.ndarray:
        """``[Q]`` bool: the states from which an accepting state can be reached."""
        succ = self.delta if self.other is None else np.concatenate([self.delta, self.other[:, None]], axis=1)
        live = self.accepting.copy()
        while True:
            nxt = live | live[succ].any(axis=1)
            if (nxt == live).all():
                return live
            live = nxt

    def step(self, q: int, symbol: str) -> int:
        """The successor of ``q`` on ``symbol`` (-1: rejected for good, from ``q = -1`` too)."""
        if q < 0:
            return -1
        i = self.symbol_index.get(symbol)
        if i is not None:
            return int(self.delta[q, i])
        return -1 if self.other is None else int(self.other[q])

    @property
    def symbol_index(self) -> dict[str, int]:
        return {s: i for i, s in enumerate(self.alphabet)}

    def run(self, trace: Sequence[str]) -> int:
        """The state after reading ``trace`` (-1 once a symbol outside the alphabet is rejected)."""
        q = self.q0
        for s in trace:
            q = self.step(q, s)
            if q < 0:
                return -1
        return q

    def over(self, symbols: Sequence[str]) -> DFA:
        """The same language with ``symbols`` added to the alphabet: each new symbol goes where
        :attr:`other` sends it (to a rejecting sink, added if needed, when ``other`` is None).
        Symbols already in the alphabet are kept as they are; ``other`` stays."""
        new = [x for x in dict.fromkeys(symbols) if x not in self.symbol_index]
        if not new:
            return self
        delta, accepting, names, other = self.delta, self.accepting, self.names, self.other
        if other is None:
            sink = _fresh_name("<reject>", names)
            Q = len(names)
            delta = np.concatenate([delta, np.full((1, delta.shape[1]), Q, dtype=np.int64)])
            accepting = np.concatenate([accepting, [False]])
            names = (*names, sink)
            col = np.full(Q + 1, Q, dtype=np.int64)
        else:
            col = other
        delta = np.concatenate([delta, np.repeat(col[:, None], len(new), axis=1)], axis=1)
        return DFA(
            (*self.alphabet, *new),
            delta,
            accepting,
            self.q0,
            names,
            self.other if other is not None else None,
        )

    @classmethod
    def from_support(cls, pdfa: PDFA) -> DFA:
        """The support of a PDFA as a DFA: a trace is accepted exactly when the PDFA gives it
        probability > 0 (every emission has ``P > 0`` and the last state has ``F > 0``). A symbol
        outside the PDFA's alphabet is rejected."""
        Q = pdfa.n_states
        delta = np.where(pdfa.delta >= 0, pdfa.delta, Q)
        delta = np.concatenate([delta, np.full((1, len(pdfa.alphabet)), Q, dtype=np.int64)])
        accepting = np.concatenate([pdfa.F > 0, [False]])
        names = (*(f"p{q}" for q in range(Q)), "<reject>")
        return cls(pdfa.alphabet, delta.astype(np.int64), accepting, pdfa.q0, names)

    def accepts(self, trace: Sequence[str]) -> bool:
        q = self.run(trace)
        return q >= 0 and bool(self.accepting[q])

    def to_pdfa(self) -> PDFA:
        """The PDFA whose support is this DFA's language over its alphabet (see the module
        docstring); symbols outside the alphabet have no probability (use :meth:`over` first)."""
        live = self.live()
        if not live[self.q0]:
            raise PDFAError("the DFA accepts no trace")
        keep = np.flatnonzero(live)
        new = -np.ones(self.n_states, dtype=np.int64)
        new[keep] = np.arange(len(keep))
        K = len(self.alphabet)
        P = np.zeros((len(keep), K))
        delta = np.full((len(keep), K), -1, dtype=np.int64)
        F = np.zeros(len(keep))
        for i, q in enumerate(keep):
            ok = live[self.delta[q]]
            k = int(ok.sum()) + int(self.accepting[q])
            P[i, ok] = 1.0 / k
            delta[i, ok] = new[self.delta[q, ok]]
            F[i] = 1.0 / k if self.accepting[q] else 0.0
        return PDFA(self.alphabet, delta, P, F, int(new[self.q0]))

    # --- files ---------------------------------------------------------------------------
    def to_dict(self) -> dict:
        live = self.live()
        trans = [
            [self.names[q], self.alphabet[x], self.names[int(self.delta[q, x])]]
            for q in range(self.n_states)
            for x in range(len(self.alphabet))
            if live[self.delta[q, x]] or self.accepting[self.delta[q, x]]
        ]
        if self.other is not None:
            trans += [
                [self.names[q], OTHER, self.names[int(self.other[q])]]
                for q in range(self.n_states)
                if live[self.other[q]]
            ]
        keep = [self.names[q] for q in range(self.n_states) if live[q] or q == self.q0]
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "alphabet": list(self.alphabet),
            "states": keep,
            "initial": self.names[self.q0],
            "accepting": [self.names[q] for q in np.flatnonzero(self.accepting)],
            "transitions": trans,
        }

    @classmethod
    def from_dict(cls, d, source: str = "<dict>") -> DFA:
        try:
            if not isinstance(d, dict) or d.get("format") != FORMAT_NAME:
                got = d.get("format") if isinstance(d, dict) else type(d).__name__
                raise PDFAError(f"not a DFA file (format {got!r}, expected {FORMAT_NAME!r})")
            if d.get("version") != FORMAT_VERSION:
                raise PDFAError(
                    f"unsupported DFA format version {d.get('version')!r} (this reads {FORMAT_VERSION})"
                )
            for key in ("alphabet", "states", "accepting", "transitions"):
                if not isinstance(d[key], list):  # a string would be read letter by letter
                    raise PDFAError(f"{key!r} must be a list, got {d[key]!r}")
            if not isinstance(d["initial"], str | int) or isinstance(d["initial"], bool):
                raise PDFAError(f"'initial' must be a state's name, got {d['initial']!r}")
            alphabet = tuple(str(a) for a in d["alphabet"])
            if OTHER in alphabet:
                raise PDFAError(f"{OTHER!r} stands for the symbols outside the alphabet; it cannot be one")
            names = [str(n) for n in d["states"]]
            if len(set(names)) != len(names):
                raise PDFAError("repeated state names")
            sink = "<reject>"
            while sink in names:
                sink += "_"
            names.append(sink)
            qi = {n: i for i, n in enumerate(names)}
            xi = {s: i for i, s in enumerate(alphabet)}
            delta = np.full((len(names), len(alphabet)), qi[sink], dtype=np.int64)
            other = np.full(len(names), qi[sink], dtype=np.int64)
            has_other = False
            for row in d["transitions"]:
                if not isinstance(row, (list, tuple)) or len(row) != 3:
                    raise PDFAError(f"transition {row!r}: expected [state, symbol, state]")
                q, x, q2 = (str(v) for v in row)
                for name, what in ((q, "state"), (q2, "state"), (x, "symbol")):
                    if (what == "state" and name not in qi) or (
                        what == "symbol" and name not in xi and name != OTHER
                    ):
                        raise PDFAError(f"transition {row}: unknown {what} {name!r}")
                if x == OTHER:
                    if other[qi[q]] != qi[sink]:
                        raise PDFAError(f"two transitions from {q!r} on {OTHER!r}")
                    other[qi[q]], has_other = qi[q2], True
                    continue
                if delta[qi[q], xi[x]] != qi[sink]:
                    raise PDFAError(f"two transitions from {q!r} on {x!r}")
                delta[qi[q], xi[x]] = qi[q2]
            accepting = np.zeros(len(names), dtype=bool)
            for n in d["accepting"]:
                if str(n) not in qi:
                    raise PDFAError(f"accepting state {n!r} is not a state")
                accepting[qi[str(n)]] = True
            if str(d["initial"]) not in qi:
                raise PDFAError(f"initial state {d['initial']!r} is not a state")
            return cls(
                alphabet, delta, accepting, qi[str(d["initial"])], tuple(names), other if has_other else None
            )
        except PDFAError as e:
            raise PDFAError(f"{source}: {e}") from None
        except (KeyError, TypeError, ValueError) as e:
            raise PDFAError(f"{source}: corrupt DFA file ({type(e).__name__}: {e})") from None

    def save(self, path: str | Path) -> None:
        write_text_atomic(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> DFA:
        """Read a DFA file; :class:`PDFAError` naming the file otherwise."""
        return cls.from_dict(_read_json(path), source=str(path))


def _read_json(path: str | Path):
    p = Path(path)
    try:
        return loads(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise PDFAError(f"{p}: cannot read: {e.strerror}") from None
    except DuplicateKeyError as e:
        raise PDFAError(f"{p}: not a DFA file ({e})") from None
    except (ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError, huge integers
        raise PDFAError(f"{p}: not a DFA file (not JSON: {e})") from None


def _fresh_name(base: str, taken: Sequence[str]) -> str:
    while base in taken:
        base += "_"
    return base


def _total(dfa: DFA, alphabet: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """``(delta [Q', len(alphabet) + 1], accepting [Q'])``: ``dfa`` over ``alphabet`` with one more
    column for every other symbol, a rejecting sink added where needed."""
    d = dfa.over(alphabet)
    idx = d.symbol_index
    cols = [idx[x] for x in alphabet]
    delta, accepting = d.delta[:, cols], d.accepting
    if d.other is None:
        Q = d.n_states
        delta = np.concatenate([delta, np.full((1, len(cols)), Q, dtype=np.int64)])
        accepting = np.concatenate([accepting, [False]])
        other = np.full(Q + 1, Q, dtype=np.int64)
    else:
        other = d.other
    return np.concatenate([delta, other[:, None]], axis=1), accepting


def product(a: DFA, b: DFA) -> tuple[DFA, np.ndarray]:
    """Run ``a`` and ``b`` side by side: a DFA over the union of their alphabets (symbols outside
    it go where each one's :attr:`DFA.other` sends them) whose states are the reachable pairs.

    Returns:
        ``(dfa, pairs)``: ``pairs[i] = (qa, qb)``, the states of ``a`` and ``b`` in state ``i`` (a
        state index of ``a.over(alphabet)`` / ``b.over(alphabet)``, where a rejecting sink may
        have been added); ``dfa`` accepts where both do; combine ``a_accepts[pairs[:, 0]]`` and
        ``b_accepts[pairs[:, 1]]`` for other questions (:func:`pair_acceptance` gives them).
    """
    alphabet = tuple(dict.fromkeys((*a.alphabet, *b.alphabet)))
    da, acc_a = _total(a, alphabet)
    db, acc_b = _total(b, alphabet)
    K1 = len(alphabet) + 1
    start = (a.q0, b.q0)
    index = {start: 0}
    pairs = [start]
    rows: list[list[int]] = []
    i = 0
    while i < len(pairs):
        qa, qb = pairs[i]
        row = []
        for x in range(K1):
            nxt = (int(da[qa, x]), int(db[qb, x]))
            if nxt not in index:
                index[nxt] = len(pairs)
                pairs.append(nxt)
            row.append(index[nxt])
        rows.append(row)
        i += 1
    P = np.array(pairs, dtype=np.int64)
    T = np.array(rows, dtype=np.int64)
    acc = acc_a[P[:, 0]] & acc_b[P[:, 1]]
    names = tuple(f"({qa},{qb})" for qa, qb in pairs)
    return DFA(alphabet, T[:, :-1].copy(), acc, 0, names, T[:, -1].copy()), P


def pdfa_mass(pdfa: PDFA, dfa: DFA) -> tuple[float, float, float]:
    """``(accepted, rejected, never)``: the probability mass the PDFA puts on traces the DFA accepts,
    on traces it rejects, and on runs that never stop, exactly: absorption probabilities of the
    Markov chain over pairs ``(p, d)`` of PDFA and DFA states, which in ``(p, d)`` emits ``x`` with
    ``P(p, x)`` and moves to ``(delta_p(p, x), delta_d(d, x))``, or stops with ``F(p)``, accepted
    where ``d`` accepts. One sparse linear solve over the pairs that can stop."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    d, acc = _total(dfa, pdfa.alphabet)
    K = len(pdfa.alphabet)
    index = {(pdfa.q0, dfa.q0): 0}
    pairs = [(pdfa.q0, dfa.q0)]
    rows, cols, vals = [], [], []
    i = 0
    while i < len(pairs):
        p, q = pairs[i]
        for x in range(K):
            if pdfa.P[p, x] > 0:
                nxt = (int(pdfa.delta[p, x]), int(d[q, x]))
                if nxt not in index:
                    index[nxt] = len(pairs)
                    pairs.append(nxt)
                rows.append(i)
                cols.append(index[nxt])
                vals.append(float(pdfa.P[p, x]))
        i += 1
    n = len(pairs)
    P = np.array(pairs, dtype=np.int64)
    stop = pdfa.F[P[:, 0]]
    M = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    # Pairs from which a stop can be reached (elsewhere the mass never stops: value 0).
    can = stop > 0
    while True:
        nxt = can | (M @ can.astype(float) > 0)
        if (nxt == can).all():
            break
        can = nxt
    keep = np.flatnonzero(can)
    if not can[0]:
        return 0.0, 0.0, 1.0
    sub = M[keep][:, keep]
    A = sp.identity(len(keep), format="csc") - sub.tocsc()
    b_acc = stop[keep] * acc[P[keep, 1]]
    b_rej = stop[keep] * ~acc[P[keep, 1]]
    lu = spla.splu(A)
    v_acc, v_rej = lu.solve(b_acc), lu.solve(b_rej)
    a, r = float(v_acc[0]), float(v_rej[0])
    return a, r, max(0.0, 1.0 - a - r)


def pair_acceptance(a: DFA, b: DFA, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(accepts_a [n], accepts_b [n])`` for the states ``pairs`` of :func:`product`."""
    alphabet = tuple(dict.fromkeys((*a.alphabet, *b.alphabet)))
    return _total(a, alphabet)[1][pairs[:, 0]], _total(b, alphabet)[1][pairs[:, 1]]


def no_lava_until_goal(alphabet: Sequence[str], goal: str = "atGoal", lava: str = "lava") -> DFA:
    """Reach ``goal`` and never ``lava``: any other symbol of the alphabet loops (two live
    states); a symbol outside the alphabet is rejected."""
    alphabet = tuple(dict.fromkeys(["empty", goal, lava, *alphabet]))
    xi = {s: i for i, s in enumerate(alphabet)}
    delta = np.zeros((3, len(alphabet)), dtype=np.int64)  # 0 running, 1 done, 2 failed
    delta[0, :] = 0
    delta[0, xi[goal]] = 1
    delta[0, xi[lava]] = 2
    delta[1, :] = 2  # nothing after the goal (the episode has ended)
    delta[2, :] = 2
    return DFA(alphabet, delta, np.array([False, True, False]), 0, ("running", "done", "failed"))


def _task_dfa(
    alphabet: Sequence[str], states: Sequence[str], accepting: str, table: dict[str, dict[str, str]]
) -> DFA:
    """A DFA from ``table[state][symbol] = next state`` (``"*"``: the symbols outside the alphabet);
    unlisted symbols are rejected (a sink named ``failed``)."""
    names = (*states, "failed")
    qi = {n: i for i, n in enumerate(names)}
    xi = {s: i for i, s in enumerate(alphabet)}
    fail = qi["failed"]
    delta = np.full((len(names), len(alphabet)), fail, dtype=np.int64)
    other = np.full(len(names), fail, dtype=np.int64)
    for q, row in table.items():
        for x, q2 in row.items():
            if x == OTHER:
                other[qi[q]] = qi[q2]
            else:
                delta[qi[q], xi[x]] = qi[q2]
    acc = np.array([n == accepting for n in names])
    return DFA(tuple(alphabet), delta, acc, 0, names, other)


def avoid_until_goal(goal: str = "atGoal", avoid: Sequence[str] = ("lava",), empty: str = "empty") -> DFA:
    """Reach ``goal`` and never any label in ``avoid``; every other label (``"*"``) loops."""
    alphabet = tuple(dict.fromkeys([empty, goal, *avoid]))
    table = {"running": {empty: "running", goal: "done", OTHER: "running"}}
    return _task_dfa(alphabet, ("running", "done"), "done", table)


def drying_off(
    goal: str = "recharge",
    water: str = "water",
    carpet: str = "carpet",
    avoid: Sequence[str] = ("lava",),
    empty: str = "empty",
) -> DFA:
    """The drying-off task (Vazquez-Chanlatte, Jha, Tiwari, Ho and Seshia, "Learning Task
    Specifications from Demonstrations", NeurIPS 2018): reach ``goal`` (the recharge station),
    never ``avoid`` (lava), and after stepping in ``water`` dry off on ``carpet`` before
    recharging. States ``dry`` (initial), ``wet``, ``done`` (accepting) and ``failed``; water makes
    the agent wet wherever it is, carpet dries it, every other label keeps its state."""
    alphabet = tuple(dict.fromkeys([empty, goal, *avoid, water, carpet]))
    table = {
        "dry": {empty: "dry", carpet: "dry", water: "wet", goal: "done", OTHER: "dry"},
        "wet": {empty: "wet", water: "wet", carpet: "dry", OTHER: "wet"},
    }
    return _task_dfa(alphabet, ("dry", "wet", "done"), "done", table)


def ordered_visits(
    waypoints: Sequence[str] = ("a", "b"),
    goal: str = "atGoal",
    avoid: Sequence[str] = ("lava",),
    empty: str = "empty",
) -> DFA:
    """Visit ``waypoints`` in order, then ``goal``; never ``avoid``. State ``i`` has seen the first
    ``i`` waypoints in order (a waypoint out of turn changes nothing); the goal before the last
    waypoint is rejected (in the gridworlds it ends the episode)."""
    if not waypoints or len(set(waypoints)) != len(waypoints):
        raise PDFAError(f"waypoints must be distinct and at least one, got {list(waypoints)}")
    alphabet = tuple(dict.fromkeys([empty, goal, *avoid, *waypoints]))
    states = ("start", *(f"saw_{w}" for w in waypoints), "done")
    table: dict[str, dict[str, str]] = {}
    for i, q in enumerate(states[:-1]):
        row = {x: q for x in (empty, *waypoints)}
        row[OTHER] = q
        if i < len(waypoints):
            row[waypoints[i]] = states[i + 1]
        else:
            row[goal] = "done"
        table[q] = row
    return _task_dfa(alphabet, states, "done", table)


def universal(alphabet: Sequence[str]) -> DFA:
    """Any trace over ``alphabet`` (one accepting state that loops on every symbol)."""
    alphabet = tuple(dict.fromkeys(alphabet))
    return DFA(alphabet, np.zeros((1, len(alphabet)), dtype=np.int64), np.array([True]), 0, ("any",))


BUILTIN = {"no-lava-until-goal": no_lava_until_goal, "universal": universal}


def load_spec(path: str | Path) -> PDFA:
    """A specification file as the PDFA synthesis uses: a PDFA file as it is, a DFA file
    through :meth:`DFA.to_pdfa`. Raises :class:`PDFAError` naming the file."""
    p = Path(path)
    d = read_json(p, "not a specification file")
    if isinstance(d, dict) and d.get("format") == FORMAT_NAME:
        dfa = DFA.from_dict(d, source=str(p))
        try:
            return dfa.to_pdfa()
        except PDFAError as e:
            raise PDFAError(f"{p}: {e}") from None
    if not isinstance(d, dict):
        raise PDFAError(f"{p}: not a specification file (not a JSON object)")
    return PDFA.from_dict(d, source=str(p))
