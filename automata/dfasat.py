"""Exact DFA identification by SAT: the smallest DFA consistent with accepted and rejected traces.

M. J. H. Heule and S. Verwer, "Exact DFA identification using SAT solvers", ICGI 2010 (LNCS
6339), the direct encoding; the smallest consistent DFA is the Occam answer to the problem that
state merging (:mod:`automata.edsm`) answers greedily. The PDFA takes that DFA's support and
the accepted traces' frequencies on it, as :mod:`automata.edsm` does.

**The encoding** (``k`` colours = states, on a prefix tree of ``M`` nodes). Variables
``x[v, i]`` (node ``v`` has colour ``i``), ``y[a, i, j]`` (colour ``i`` goes to ``j`` on symbol
``a``) and ``z[i]`` (colour ``i`` accepts). Clauses: every node on an accepted trace has a
colour; an accepting node's colour accepts and a rejecting node's does not; ``x[parent(v), i] and
x[v, j] -> y[sym(v), i, j]``; at most one ``j`` per ``y[a, i, .]``. The DFA is partial, as the
targets are: a missing transition rejects. So a node that only rejected traces reach may have no
colour (it has left the DFA), unless its parent's colour has its transition: ``x[parent(v), i]
and y[sym(v), i, j] -> x[v, j]``. A model is a DFA with ``k`` states consistent with the tree:
its transitions are the ``y`` that are true.

**Symmetry breaking and a lower bound.** Two tree nodes on accepted traces whose subtrees put an
accepting and a rejecting label at the same suffix can never share a state. A greedy clique of such pairs among
the first nodes (breadth-first) gets fixed, distinct colours: this removes the colour
permutations from the search, and no DFA with fewer states than the clique exists.

**Counter-example guided, on a growing part of the tree.** Encoding the whole tree costs
``O(M k^2)`` clauses (built as Python lists: about ``2 m k^2`` clauses for ``m`` encoded nodes,
so memory, not only time, limits ``k``). So the solver sees only the root paths of a subset of
the labelled nodes:
first the ``start`` shallowest accepting and rejecting ones (and the clique), then, each round,
the ``add`` shallowest of each label that the last DFA got wrong. ``k`` starts at the clique's
size and grows by one when the solver proves that no DFA of ``k`` states fits the subset (then
none fits all the traces). When the DFA found is consistent with *every* trace, it is the
smallest: a DFA consistent with all the traces is consistent with the subset. The rounds at one
``k`` share one incremental solver: each round adds the new nodes' clauses, and the solver keeps
its learned clauses and its last assignment (a new ``k`` gets a new solver). On the 27 targets
of ``bench/study_negatives.py`` this took 66.3 s in all at 1,000 traces per label and 143 s at
10,000, against 85.4 s and 240 s with a new solver per round (``SatConfig(incremental=False)``;
``make bench BENCH=dfasat``, the two side by side). Both gave DFAs of the same sizes, except on
one target at 1,000, where the incremental solver proved 16 states the smallest and a new solver
per round ran out of conflicts at 16. :func:`consistent_dfa` asks the solver alone for a DFA of
a given size, and :func:`consistent_dfas` for every one (below).

**Every consistent DFA of a size** (:func:`consistent_dfas`). What the PDFA of a DFA depends on
is the DFA's part that accepted traces take (:func:`automata.edsm.pdfa_on_dfa`): two DFAs that
agree there give the same PDFA. So each DFA the solver finds (consistent with every trace) is
blocked by one clause, "not all of the transitions accepted traces take in it", and the solver
is asked again, on the same encoding and with more counter-example rounds where needed, until it
proves that none is left. The clique fixes some colours only: each renaming of one DFA's other
states among the free colours is a model of its own, the same DFA. So with each DFA found, its
renamings are blocked too, one clause each, when there are at most ``renamings`` of them (24 by
default). A renaming keeps the clique's colours, the root's (colour 0: the root, on every
accepted trace, is the clique's first node) among them, so the DFA it gives starts where the
found one does and takes the same paths: it has the same part. On ``pdfa-10x4-s2`` (clique 8 of
10 states, 2 renamings) that is 764 solver calls for its 747
DFAs instead of 1,511, and on ``dfa-20x4-s1`` (14 of 18, 24) 73 for 50 instead of 1,252, the
same lists in 0.48 times the CPU time (``make bench BENCH=renamings``, side by side). With more
renamings, thousands of clauses per DFA slowed the solver: with up to 5,040, ``pdfa-20x5-s1``
(720 renamings) ran out of conflicts after 138 DFAs, and ``pdfa-20x5-s2`` (5,040) took 106.6 s
for its first 1,000 against 18.0 s (``bench_negatives.renamings(("pdfa-20x5-s1",
"pdfa-20x5-s2"), many=5040)``). Beyond the bound, the DFA alone is blocked, and each of its
renamings may be found, and blocked, in turn (up to ``(n - |clique|)!`` calls per DFA);
breadth-first symmetry breaking would remove them all, and is not done here.

**Its bounds.** Each call of the solver may use ``conflicts`` conflicts (deterministic, unlike a
time limit). If one call exhausts them, the result is EDSM's DFA, with a warning: going on with
``k + 1`` after a call ran out of conflicts was measured to find nothing there either (on a
20-state target every size from 15 to 40 ran out at 10,000 conflicts, for 109 s), as the
encoding gets harder with ``k``. If ``k`` reaches the number of states of EDSM's DFA (which is
consistent, so nothing is gained), the result is EDSM's DFA as well; it is then a smallest one. The
solver is CaDiCaL 1.5.3 through python-sat (A. Ignatiev, A. Morgado and J. Marques-Silva,
"PySAT: a Python toolkit for prototyping with SAT oracles", SAT 2018).
"""

from __future__ import annotations

import itertools
import logging
import math
from contextlib import AbstractContextManager
from dataclasses import dataclass

import numpy as np

from automata.edsm import edsm_dfa, pdfa_on_dfa, run_tree
from automata.fpta import FPTA
from automata.pdfa import PDFA
from automata.recording import Recorder

log = logging.getLogger(__name__)


#: The largest conflict budget per call (the solver's C long).
MAX_CONFLICTS = 2**63 - 1

#: :func:`consistent_dfas`'s default ``renamings``.
RENAMINGS = 24

#: The results :func:`recorded` collects.
_RECORDER: Recorder[SatResult] = Recorder("dfasat_recorders")


@dataclass(frozen=True)
class SatConfig:
    """Settings of :func:`dfasat` (module docstring).

    Attributes:
        start: the shallowest accepting and the shallowest rejecting nodes (of each label) in the
            first subset.
        add: per round, how many of the nodes of each label that the last DFA got wrong join it.
        conflicts: the solver's conflict budget per call; beyond it, EDSM's DFA. At most
            :data:`MAX_CONFLICTS` (the solver takes a C long).
        clique_scan: the first (breadth-first) tree nodes the greedy clique is drawn from.
        incremental: the rounds at one size share one solver (module docstring); False gives
            each round a new solver with every node so far (kept for
            ``bench/bench_negatives.py``).
    """

    start: int = 100
    add: int = 100
    conflicts: int = 20_000
    clique_scan: int = 300
    incremental: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.conflicts, int) and self.conflicts > MAX_CONFLICTS:
            raise ValueError(f"SatConfig.conflicts must be at most {MAX_CONFLICTS}, got {self.conflicts}")
        if not isinstance(self.incremental, bool):
            raise ValueError(f"SatConfig.incremental must be a bool, got {self.incremental!r}")
        for name in ("start", "add", "conflicts", "clique_scan"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"SatConfig.{name} must be an int >= 1, got {v!r}")


@dataclass(frozen=True)
class SatResult:
    """The DFA :func:`dfasat_dfa` found.

    Attributes:
        delta: ``[k, |Sigma|]``, the successor of each state on each symbol (-1: none); state 0
            is the initial one; the others in breadth-first order for the solver's DFA, in
            EDSM's order (:func:`automata.edsm.edsm_dfa`) for EDSM's.
        exact: True when it is proved the smallest consistent DFA (the solver refuted every
            smaller size above the clique's); False when the budget ran out (EDSM's DFA).
        lower_bound: the clique's size.
        rounds: the counter-example rounds.
        nodes: the tree nodes the last encoding held (0 if the solver was not called).
    """

    delta: np.ndarray
    exact: bool
    lower_bound: int
    rounds: int
    nodes: int


def _children(fpta: FPTA) -> np.ndarray:
    """``[M, K]``: the child of each node on each symbol (-1: none)."""
    K = max(len(fpta.alphabet), 1)
    C = np.full((fpta.n_nodes, K), -1, dtype=np.int64)
    C[fpta.parent[1:], fpta.sym[1:]] = np.arange(1, fpta.n_nodes)
    return C


def _labels(fpta: FPTA) -> np.ndarray:
    """``[M]`` int8: 1 where an accepted trace ends, 2 where a rejected one does, 0 elsewhere."""
    lab = np.zeros(fpta.n_nodes, dtype=np.int8)
    if fpta.rejected is not None:
        lab[fpta.rejected > 0] = 2
    lab[fpta.stops > 0] = 1  # build_fpta refuses a trace both accepted and rejected
    return lab


def _conflict(C: np.ndarray, lab: np.ndarray, u: int, v: int) -> bool:
    """Whether some suffix leads ``u`` and ``v`` to an accepting and a rejecting node."""
    stack = [(u, v)]
    while stack:
        a, b = stack.pop()
        if lab[a] and lab[b] and lab[a] != lab[b]:
            return True
        both = np.flatnonzero((C[a] >= 0) & (C[b] >= 0))
        stack.extend(zip(C[a, both].tolist(), C[b, both].tolist(), strict=True))
    return False


def greedy_clique(fpta: FPTA, scan: int = 300) -> list[int]:
    """Tree nodes on accepted traces (which have a state) pairwise in conflict (module
    docstring), greedily among the first ``scan``."""
    C, lab = _children(fpta), _labels(fpta)
    clique: list[int] = []
    for u in range(min(fpta.n_nodes, scan)):
        if fpta.count[u] > 0 and all(_conflict(C, lab, u, c) for c in clique):
            clique.append(u)
    return clique


def _closure(fpta: FPTA, nodes: np.ndarray) -> np.ndarray:
    """The sorted nodes on the root paths of ``nodes``."""
    keep = np.zeros(fpta.n_nodes, dtype=bool)
    frontier = np.unique(nodes)
    while frontier.size:
        frontier = frontier[~keep[frontier]]
        keep[frontier] = True
        frontier = fpta.parent[frontier]
        frontier = np.unique(frontier[frontier >= 0])
    return np.flatnonzero(keep)


class _Encoding:
    """One solver for ``k`` colours, to which tree nodes are added round by round (incremental:
    the solver keeps what it learned, and its last assignment as its first guess, across the
    counter-example rounds). The ``y`` and ``z`` variables come first; each node gets its ``k``
    ``x`` variables when it is encoded, so the solver's size follows the encoded nodes, not the
    tree."""

    def __init__(self, fpta: FPTA, lab: np.ndarray, clique: list[int], k: int):
        from pysat.solvers import Solver

        self.fpta, self.lab, self.k = fpta, lab, k
        self.M, self.K = fpta.n_nodes, max(len(fpta.alphabet), 1)
        self.live = fpta.count > 0  # on an accepted trace: the node has a state
        self.slot = np.full(self.M, -1, dtype=np.int64)  # a node's place among the encoded ones
        self.order = np.zeros(0, dtype=np.int64)  # the encoded nodes, by slot
        self.fixed = dict(zip(clique, range(len(clique)), strict=True))  # clique node -> its colour
        self.xbase = 1 + self.K * k * k + k
        self.solver = Solver(name="cadical153")
        cols = np.arange(k)
        h, j = np.triu_indices(k, 1)
        s, i = (
            g.ravel()[:, None] for g in np.meshgrid(np.arange(self.K), cols, indexing="ij")
        )  # every (symbol, colour): at most one successor
        self.solver.append_formula(
            np.stack([-self._y(s, i, h[None, :]).ravel(), -self._y(s, i, j[None, :]).ravel()], 1).tolist()
        )

    def _y(self, s, i, j):  # colour i goes to colour j on symbol s
        return 1 + (s * self.k + i) * self.k + j

    def _z(self, i):  # colour i accepts
        return 1 + self.K * self.k * self.k + i

    def _x(self, v, i):  # node v (encoded) has colour i
        return self.xbase + self.slot[v] * self.k + i

    @property
    def n_encoded(self) -> int:
        return len(self.order)

    def add(self, nodes: np.ndarray) -> None:
        """Encode ``nodes`` (closed under parents, with the root); those already in are skipped."""
        new = nodes[self.slot[nodes] < 0]
        self.slot[new] = len(self.order) + np.arange(len(new))
        self.order = np.concatenate([self.order, new])
        x, y, k = self._x, self._y, self.k
        cols = np.arange(k)
        clauses = x(new[self.live[new]][:, None], cols[None, :]).tolist()
        clauses += [[int(x(v, self.fixed[v]))] for v in new.tolist() if v in self.fixed]
        for label, sign in ((1, 1), (2, -1)):
            v = new[self.lab[new] == label]
            zi = np.broadcast_to(self._z(cols)[None, :], (len(v), k)).ravel()
            clauses += np.stack([-x(v[:, None], cols[None, :]).ravel(), sign * zi], 1).tolist()
        child = new[new > 0]
        par, a = self.fpta.parent[child], self.fpta.sym[child]
        ci, cj = (g.ravel() for g in np.meshgrid(cols, cols, indexing="ij"))
        clauses += np.stack(
            [
                -x(par[:, None], ci[None, :]).ravel(),
                -x(child[:, None], cj[None, :]).ravel(),
                y(a[:, None], ci[None, :], cj[None, :]).ravel(),
            ],
            1,
        ).tolist()
        # A node only rejected traces reach may have no state (a missing transition rejects),
        # but a transition its parent's state has must take it: x[p, i] and y[a, i, j] -> x[v, j].
        opt = ~self.live[child]
        clauses += np.stack(
            [
                -x(par[opt][:, None], ci[None, :]).ravel(),
                -y(a[opt][:, None], ci[None, :], cj[None, :]).ravel(),
                x(child[opt][:, None], cj[None, :]).ravel(),
            ],
            1,
        ).tolist()
        self.solver.append_formula(clauses)

    def solve(self, budget: int):
        """One call: a ``k``-state DFA consistent with the encoded nodes. Returns ``(status, delta,
        accept)``: ``status`` True (a model: ``delta`` ``[k', K]`` and ``accept`` ``[k']``,
        canonical as in :func:`_canonical`), False (proved impossible) or None (the budget of
        ``budget`` conflicts ran out); without a model, ``delta`` and ``accept`` are None."""
        self.solver.conf_budget(budget)
        ok = self.solver.solve_limited()
        if not ok:
            return ok, None, None
        nodes, n = self.order, len(self.order)
        model = np.asarray(self.solver.get_model()[self.xbase - 1 : self.xbase - 1 + n * self.k]) > 0
        model = model.reshape(n, self.k)
        colour = np.full(self.M, -1, dtype=np.int64)  # -1: no state
        colour[nodes] = np.where(model.any(axis=1), model.argmax(axis=1), -1)
        child = nodes[nodes > 0]
        par, a = self.fpta.parent[child], self.fpta.sym[child]
        delta = np.full((self.k, self.K), -1, dtype=np.int64)
        on = (colour[par] >= 0) & (colour[child] >= 0)
        delta[colour[par][on], a[on]] = colour[child][on]
        accept = np.zeros(self.k, dtype=bool)
        accept[colour[nodes[self.lab[nodes] == 1]]] = True  # the solver's z, where accepting nodes are
        delta, accept, self.raw = _canonical(delta, accept, int(colour[0]))  # raw: the solver's colours
        return True, delta, accept

    def add_round(self, nodes: np.ndarray) -> None:
        """:meth:`add` for a counter-example round, which always brings a node not yet encoded
        (the last DFA fits the encoded ones): raises if it does not."""
        before = self.n_encoded
        self.add(nodes)
        if self.n_encoded == before:
            raise RuntimeError("dfasat: a round encoded no new node")

    def block(self, used: np.ndarray, renamings: int = 1) -> bool:
        """Exclude every model whose DFA takes, in the solver's colours (``self.raw``, of the
        last call of :meth:`solve`), all of ``used``: the transitions that accepted traces take in
        that call's DFA (:func:`_used_transitions`; it is consistent with every trace); and the
        same for each renaming of the colours outside the clique, when there are at most
        ``renamings`` of them (module docstring; one clause each). Returns False when accepted traces take no
        transition (then every model has the same part that accepted traces take)."""
        if not len(used):
            return False
        if self.fixed.get(0) != 0 or self.raw[0] != 0:  # what a renaming keeps (module docstring)
            raise RuntimeError("dfasat: the root is not the clique's first node, of colour 0 (a bug)")
        q, a, t = used.T
        rq, rt = self.raw[q], self.raw[t]
        c = len(self.fixed)  # the clique's colours are 0 .. c - 1
        moved = np.unique(np.concatenate([rq, rt])[np.concatenate([rq, rt]) >= c])
        images = (
            itertools.permutations(range(c, self.k), len(moved))
            if math.perm(self.k - c, len(moved)) <= renamings
            else [tuple(moved.tolist())]
        )
        sigma = np.arange(self.k)
        for image in images:
            sigma[moved] = image
            self.solver.add_clause((-self._y(a, sigma[rq], sigma[rt])).tolist())
        return True

    def close(self) -> None:
        self.solver.delete()


def _canonical(delta: np.ndarray, accept: np.ndarray, q0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``delta`` and ``accept`` renumbered breadth-first from ``q0`` (symbols in order), states
    not reachable from it dropped; and ``order``, the old number of each new state."""
    order, seen = [q0], {q0}
    for q in order:
        for t in delta[q].tolist():
            if t >= 0 and t not in seen:
                seen.add(t)
                order.append(t)
    perm = np.full(len(delta) + 1, -1, dtype=np.int64)  # perm[-1] = -1 keeps "no transition"
    perm[order] = np.arange(len(order))
    return perm[delta[order]], accept[order], np.asarray(order, dtype=np.int64)


def _wrong(fpta: FPTA, lab: np.ndarray, delta: np.ndarray, accept: np.ndarray) -> np.ndarray:
    """The labelled nodes the DFA labels otherwise (a missing transition rejects)."""
    state = run_tree(fpta, delta)
    acc = np.where(state >= 0, accept[np.maximum(state, 0)], False)
    return np.flatnonzero(((lab == 1) & ~acc) | ((lab == 2) & acc))


def _fit(fpta: FPTA, lab: np.ndarray, clique: list[int], k: int, chosen: np.ndarray, cfg: SatConfig):
    """The counter-example rounds at ``k`` states, on one incremental solver (:class:`_Encoding`),
    from the labelled nodes ``chosen``. Returns ``(status, delta, chosen, rounds, encoded)``:
    ``status`` True with ``delta`` a DFA consistent with every trace, False when no ``k``-state DFA
    fits the encoded part (so none fits them all), None when a call ran out of conflicts;
    ``chosen`` grown by the rounds' counter-examples."""
    if k < len(clique):  # the clique's nodes need distinct states
        return False, None, chosen, 0, 0
    enc = _Encoding(fpta, lab, clique, k)
    rounds = 0
    try:
        while True:
            rounds += 1
            if rounds > 1 and not cfg.incremental:
                enc.close()
                enc = _Encoding(fpta, lab, clique, k)
            enc.add_round(_closure(fpta, chosen))
            ok, delta, accept = enc.solve(cfg.conflicts)
            if not ok:
                return ok, None, chosen, rounds, enc.n_encoded
            wrong = _wrong(fpta, lab, delta, accept)
            if wrong.size == 0:
                return True, delta, chosen, rounds, enc.n_encoded
            chosen = _with_counter_examples(chosen, wrong, lab, cfg)
    finally:
        enc.close()


def _with_counter_examples(
    chosen: np.ndarray, wrong: np.ndarray, lab: np.ndarray, cfg: SatConfig
) -> np.ndarray:
    """``chosen`` with the ``add`` first nodes of each label that the last DFA got wrong."""
    return np.concatenate([chosen, *(wrong[lab[wrong] == v][: cfg.add] for v in (1, 2))])


def _start(fpta: FPTA, lab: np.ndarray, clique: list[int], cfg: SatConfig) -> np.ndarray:
    """The first labelled nodes encoded: the ``start`` shallowest of each label, the root and
    the clique."""
    labelled = [np.flatnonzero(lab == v)[: cfg.start] for v in (1, 2)]
    return np.concatenate([*labelled, [0], clique]).astype(np.int64)


def consistent_dfa(
    fpta: FPTA, n_states: int, config: SatConfig | None = None
) -> tuple[bool | None, np.ndarray | None]:
    """A DFA of at most ``n_states`` states consistent with a labelled prefix tree, by the solver
    alone (no EDSM, no search over sizes): the question "do the traces admit a DFA this small?".

    Args:
        fpta: from ``build_fpta(accepted, rejected)``.
        n_states: the size asked for, >= 1.
        config: the bounds (:class:`SatConfig`; its ``conflicts`` per call of the solver).

    Returns:
        ``(True, delta)`` with ``delta`` ``[k', |Sigma|]`` (-1: no transition; state 0 initial,
        the others breadth-first, ``k' <= n_states`` reachable states) consistent with every
        trace; ``(False, None)`` when none exists; ``(None, None)`` when a call ran out of
        conflicts.
    """
    if isinstance(n_states, bool) or not isinstance(n_states, int) or n_states < 1:
        raise ValueError(f"n_states must be an int >= 1, got {n_states!r}")
    cfg = config or SatConfig()
    lab = _labels(fpta)
    clique = greedy_clique(fpta, cfg.clique_scan)
    ok, delta, *_ = _fit(fpta, lab, clique, n_states, _start(fpta, lab, clique, cfg), cfg)
    return ok, delta


def _used_transitions(fpta: FPTA, delta: np.ndarray) -> np.ndarray:
    """``[m, 3]``: the distinct ``(state, symbol, next state)`` of ``delta`` (which keeps every
    accepted trace on its transitions) that accepted traces take."""
    state = run_tree(fpta, delta)
    child = np.flatnonzero(fpta.count[1:] > 0) + 1  # on an accepted trace, so is the parent
    return np.unique(np.stack([state[fpta.parent[child]], fpta.sym[child], state[child]], 1), axis=0)


def accepted_part(fpta: FPTA, delta: np.ndarray) -> np.ndarray:
    """``delta`` restricted to the transitions accepted traces take, its states renumbered
    breadth-first from state 0 (symbols in order) and those no accepted trace reaches dropped: what
    :func:`automata.edsm.pdfa_on_dfa` builds on. Two DFAs have the same part exactly when their
    PDFAs are the same up to the numbering of states."""
    return _part(_used_transitions(fpta, delta), delta.shape)


def _part(used: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The DFA of ``shape`` with only the transitions ``used`` (:func:`_used_transitions`),
    renumbered as :func:`accepted_part` says."""
    q, a, t = used.T
    part = np.full(shape, -1, dtype=np.int64)
    part[q, a] = t
    return _canonical(part, np.zeros(shape[0], dtype=bool), 0)[0]


def consistent_dfas(
    fpta: FPTA, n_states: int, config: SatConfig | None = None, limit: int = 100, renamings: int = RENAMINGS
) -> tuple[list[np.ndarray], str]:
    """Every DFA of at most ``n_states`` states consistent with a labelled prefix tree, told apart
    by the part accepted traces take (module docstring, "Every consistent DFA of a size").

    Args:
        fpta: from ``build_fpta(accepted, rejected)``.
        n_states: the size, >= 1.
        config: the bounds (:class:`SatConfig`; its ``conflicts`` per call of the solver). The
            calls always share one solver, which keeps the blocking clauses:
            ``incremental=False`` does not apply here.
        limit: stop after this many DFAs, >= 1.
        renamings: block, with each DFA found, its renamings of the colours outside the clique
            (the same DFA, which the solver would find again) when there are at most this many,
            >= 1 (module docstring); 1 blocks the DFA alone.

    Returns:
        ``(parts, status)``: ``parts`` the DFAs found, each as :func:`accepted_part` gives it
        (``[k', |Sigma|]``, -1: no transition, state 0 initial), in the order found; ``status``
        ``"complete"`` when the solver proved that no other exists, ``"limit"`` when ``limit`` were
        found (the solver is not asked whether more exist), ``"budget"`` when a call ran out of
        conflicts (more may exist).
    """
    for name, v in (("n_states", n_states), ("limit", limit), ("renamings", renamings)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be an int >= 1, got {v!r}")
    cfg = config or SatConfig()
    lab = _labels(fpta)
    clique = greedy_clique(fpta, cfg.clique_scan)
    if n_states < len(clique):
        return [], "complete"
    enc = _Encoding(fpta, lab, clique, n_states)
    chosen = _start(fpta, lab, clique, cfg)
    parts: list[np.ndarray] = []
    seen: set[bytes] = set()
    try:
        enc.add(_closure(fpta, chosen))
        while True:
            ok, delta, accept = enc.solve(cfg.conflicts)
            if ok is None:
                return parts, "budget"
            if not ok:
                return parts, "complete"
            wrong = _wrong(fpta, lab, delta, accept)
            if wrong.size:  # a counter-example round; the nodes it adds were not encoded
                chosen = _with_counter_examples(chosen, wrong, lab, cfg)
                enc.add_round(_closure(fpta, chosen))
                continue
            used = _used_transitions(fpta, delta)
            part = _part(used, delta.shape)
            key = part.tobytes() + str(part.shape).encode()
            if key not in seen:
                seen.add(key)
                parts.append(part)
                if len(parts) >= limit:
                    return parts, "limit"
            if not enc.block(used, renamings):
                return parts, "complete"
    finally:
        enc.close()


def recorded() -> AbstractContextManager[list[SatResult]]:
    """Collect the :class:`SatResult` of every :func:`dfasat_dfa` call made inside the block, in
    order, so that a caller of ``learn_pdfa(..., "dfasat")``, which returns only the PDFA, can tell
    a proved smallest DFA from EDSM's fallback (``exact``)::

        with recorded() as found:
            pdfa = learn_pdfa(accepted, "dfasat", rejected=rejected)
        proved = found[-1].exact

    Blocks nest (each gets every call inside it); the record is per context (thread, task)."""
    return _RECORDER.recorded()


def dfasat_dfa(fpta: FPTA, config: SatConfig | None = None) -> SatResult:
    """The smallest DFA consistent with a labelled prefix tree, or EDSM's (module docstring).

    Args:
        fpta: from ``build_fpta(accepted, rejected)``.
        config: the bounds (:class:`SatConfig`; default ``SatConfig()``).

    The result is also added to every open :func:`recorded` list.
    """
    return _RECORDER.add(_dfasat_dfa(fpta, config))


def _dfasat_dfa(fpta: FPTA, config: SatConfig | None) -> SatResult:
    cfg = config or SatConfig()
    lab = _labels(fpta)
    _, edsm_delta = edsm_dfa(fpta)
    upper = len(edsm_delta)
    clique = greedy_clique(fpta, cfg.clique_scan)
    k = max(len(clique), 1)
    chosen = _start(fpta, lab, clique, cfg)
    rounds, encoded = 0, 0
    while k < upper:
        ok, delta, chosen, r, encoded = _fit(fpta, lab, clique, k, chosen, cfg)
        rounds += r
        if ok is None:
            log.warning(
                "dfasat: the solver's budget (%d conflicts) ran out at %d states; using EDSM's DFA (%d states)",
                cfg.conflicts,
                k,
                upper,
            )
            return SatResult(edsm_delta, False, len(clique), rounds, encoded)
        if not ok:  # no DFA of k states fits part of the traces, so none fits them all
            k += 1
            continue
        log.info(
            "dfasat: %d states (lower bound %d) in %d rounds, %d tree nodes encoded",
            len(delta),
            len(clique),
            rounds,
            encoded,
        )
        return SatResult(delta, True, len(clique), rounds, encoded)
    # every k below EDSM's size was refuted: EDSM's DFA is a smallest one
    log.info("dfasat: no DFA has fewer states than EDSM's %d; using it", upper)
    return SatResult(edsm_delta, True, len(clique), rounds, encoded)


def dfasat(fpta: FPTA, alphabet=None, config: SatConfig | None = None) -> PDFA:
    """The PDFA of :func:`dfasat_dfa`'s DFA with the accepted traces' frequencies
    (:func:`automata.edsm.pdfa_on_dfa`)."""
    return pdfa_on_dfa(fpta, dfasat_dfa(fpta, config).delta, alphabet)
