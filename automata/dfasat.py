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
``O(M k^2)`` clauses (built as Python lists, for a new solver each call: about ``2 m k^2``
clauses for ``m`` encoded nodes, so memory, not only time, limits ``k``). So the solver sees only the root paths of a subset of the labelled nodes:
first the ``start`` shallowest accepting and rejecting ones (and the clique), then, each round,
the ``add`` shallowest of each label that the last DFA got wrong. ``k`` starts at the clique's
size and grows by one when the solver proves that no DFA of ``k`` states fits the subset (then
none fits all the traces). When the DFA found is consistent with *every* trace, it is the
smallest: a DFA consistent with all the traces is consistent with the subset.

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

import logging
from dataclasses import dataclass

import numpy as np

from automata.edsm import edsm_dfa, pdfa_on_dfa, run_tree
from automata.fpta import FPTA
from automata.pdfa import PDFA

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SatConfig:
    """Settings of :func:`dfasat` (module docstring).

    Attributes:
        start: the shallowest accepting and the shallowest rejecting nodes (of each label) in the
            first subset.
        add: per round, how many of the nodes of each label that the last DFA got wrong join it.
        conflicts: the solver's conflict budget per call; beyond it, EDSM's DFA.
        clique_scan: the first (breadth-first) tree nodes the greedy clique is drawn from.
    """

    start: int = 100
    add: int = 100
    conflicts: int = 20_000
    clique_scan: int = 300

    def __post_init__(self) -> None:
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


def _solve(fpta: FPTA, lab: np.ndarray, nodes: np.ndarray, clique: list[int], k: int, budget: int):
    """One SAT call: a ``k``-state DFA consistent with the tree restricted to ``nodes`` (sorted,
    closed under parents, with the root). Returns ``(status, delta, accept)``: ``status`` True (a
    model: ``delta`` ``[k', K]`` and ``accept`` ``[k']``, canonical as in :func:`_canonical`),
    False (proved impossible) or None (the budget ran out); without a model, ``delta`` and
    ``accept`` are None."""
    from pysat.solvers import Solver

    K = max(len(fpta.alphabet), 1)
    m = len(nodes)
    local = np.full(fpta.n_nodes, -1, dtype=np.int64)
    local[nodes] = np.arange(m)
    cols = np.arange(k)

    def x(v, i):  # node v has colour i
        return 1 + v * k + i

    def y(s, i, j):  # colour i goes to colour j on symbol s
        return 1 + m * k + (s * k + i) * k + j

    zbase = 1 + m * k + K * k * k
    live = fpta.count[nodes] > 0  # on an accepted trace: the node has a state
    clauses = x(np.flatnonzero(live)[:, None], cols[None, :]).tolist()
    lv = lab[nodes]
    for label, sign in ((1, 1), (2, -1)):
        v = np.flatnonzero(lv == label)
        xi = x(v[:, None], cols[None, :]).ravel()
        zi = np.broadcast_to(zbase + cols[None, :], (len(v), k)).ravel()
        clauses += np.stack([-xi, sign * zi], 1).tolist()
    child = np.arange(1, m)
    par = local[fpta.parent[nodes[1:]]]
    a = fpta.sym[nodes[1:]]
    ci, cj = (g.ravel() for g in np.meshgrid(cols, cols, indexing="ij"))
    clauses += np.stack(
        [
            -x(par[:, None], ci[None, :]).ravel(),
            -x(child[:, None], cj[None, :]).ravel(),
            y(a[:, None], ci[None, :], cj[None, :]).ravel(),
        ],
        1,
    ).tolist()
    # A node only rejected traces reach may have no state (a missing transition rejects), but a
    # transition its parent's state has must take it: x[p, i] and y[a, i, j] -> x[v, j].
    opt = np.flatnonzero(~live[1:])
    clauses += np.stack(
        [
            -x(par[opt][:, None], ci[None, :]).ravel(),
            -y(a[opt][:, None], ci[None, :], cj[None, :]).ravel(),
            x(child[opt][:, None], cj[None, :]).ravel(),
        ],
        1,
    ).tolist()
    h, j = np.triu_indices(k, 1)
    s, i = (
        g.ravel()[:, None] for g in np.meshgrid(np.arange(K), cols, indexing="ij")
    )  # every (symbol, colour)
    clauses += np.stack([-y(s, i, h[None, :]).ravel(), -y(s, i, j[None, :]).ravel()], 1).tolist()
    clauses += [[int(x(local[c], i))] for i, c in enumerate(clique)]
    with Solver(name="cadical153", bootstrap_with=clauses) as solver:
        solver.conf_budget(budget)
        ok = solver.solve_limited()
        if not ok:
            return ok, None, None
        model = np.asarray(solver.get_model()[: m * k]) > 0
    model = model.reshape(m, k)
    colour = np.where(model.any(axis=1), model.argmax(axis=1), -1)  # -1: no state
    delta = np.full((k, K), -1, dtype=np.int64)
    on = (colour[par] >= 0) & (colour[child] >= 0)
    delta[colour[par][on], a[on]] = colour[child][on]
    accept = np.zeros(k, dtype=bool)
    accept[colour[lv == 1]] = True  # the solver's z, where accepting nodes are
    return True, *_canonical(delta, accept, int(colour[0]))


def _canonical(delta: np.ndarray, accept: np.ndarray, q0: int) -> tuple[np.ndarray, np.ndarray]:
    """``delta`` and ``accept`` renumbered breadth-first from ``q0`` (symbols in order), states
    not reachable from it dropped."""
    order, seen = [q0], {q0}
    for q in order:
        for t in delta[q].tolist():
            if t >= 0 and t not in seen:
                seen.add(t)
                order.append(t)
    perm = np.full(len(delta) + 1, -1, dtype=np.int64)  # perm[-1] = -1 keeps "no transition"
    perm[order] = np.arange(len(order))
    return perm[delta[order]], accept[order]


def _wrong(fpta: FPTA, lab: np.ndarray, delta: np.ndarray, accept: np.ndarray) -> np.ndarray:
    """The labelled nodes the DFA labels otherwise (a missing transition rejects)."""
    state = run_tree(fpta, delta)
    acc = np.where(state >= 0, accept[np.maximum(state, 0)], False)
    return np.flatnonzero(((lab == 1) & ~acc) | ((lab == 2) & acc))


def dfasat_dfa(fpta: FPTA, config: SatConfig | None = None) -> SatResult:
    """The smallest DFA consistent with a labelled prefix tree, or EDSM's (module docstring).

    Args:
        fpta: from ``build_fpta(accepted, rejected)``.
        config: the bounds (:class:`SatConfig`; default ``SatConfig()``).
    """
    cfg = config or SatConfig()
    lab = _labels(fpta)
    _, edsm_delta = edsm_dfa(fpta)
    upper = len(edsm_delta)
    clique = greedy_clique(fpta, cfg.clique_scan)
    k = max(len(clique), 1)
    labelled = {v: np.flatnonzero(lab == v) for v in (1, 2)}
    chosen = np.concatenate([labelled[1][: cfg.start], labelled[2][: cfg.start], [0], clique]).astype(
        np.int64
    )
    rounds, encoded = 0, 0
    while k < upper:
        rounds += 1
        nodes = _closure(fpta, chosen)
        encoded = len(nodes)
        ok, delta, accept = _solve(fpta, lab, nodes, clique, k, cfg.conflicts)
        if ok is None:
            log.warning(
                "dfasat: the solver's budget (%d conflicts) ran out at %d states; using EDSM's DFA (%d states)",
                cfg.conflicts,
                k,
                upper,
            )
            return SatResult(edsm_delta, False, len(clique), rounds, len(nodes))
        if not ok:  # no DFA of k states fits part of the traces, so none fits them all
            k += 1
            continue
        wrong = _wrong(fpta, lab, delta, accept)
        if wrong.size == 0:
            log.info(
                "dfasat: %d states (lower bound %d) in %d rounds, %d tree nodes encoded",
                len(delta),
                len(clique),
                rounds,
                len(nodes),
            )
            return SatResult(delta, True, len(clique), rounds, len(nodes))
        add = [wrong[lab[wrong] == v][: cfg.add] for v in (1, 2)]
        chosen = np.concatenate([chosen, *add])
    # every k below EDSM's size was refuted: EDSM's DFA is a smallest one
    log.info("dfasat: no DFA has fewer states than EDSM's %d; using it", upper)
    return SatResult(edsm_delta, True, len(clique), rounds, encoded)


def dfasat(fpta: FPTA, alphabet=None, config: SatConfig | None = None) -> PDFA:
    """The PDFA of :func:`dfasat_dfa`'s DFA with the accepted traces' frequencies
    (:func:`automata.edsm.pdfa_on_dfa`)."""
    return pdfa_on_dfa(fpta, dfasat_dfa(fpta, config).delta, alphabet)
