"""EDSM: evidence-driven state merging of accepted and rejected traces, and its PDFA.

K. J. Lang, B. A. Pearlmutter and R. A. Price, "Results of the Abbadingo One DFA learning
competition and a new evidence-driven state merging algorithm", ICGI 1998 (LNCS 1433), the
*blue-fringe* variant. It learns a DFA consistent with both sets of traces; the PDFA takes that
DFA's support and estimates its probabilities from the accepted traces.

**The DFA.** The prefix tree of both sets (:func:`automata.fpta.build_fpta` with ``rejected=``)
has a label per node: *accepting* where an accepted trace ends, *rejecting* where a rejected one
ends, none otherwise. Red states are final; blue states are the children of red states that are
not red; below a blue state hangs its subtree. The root is red. Each round, every blue state
``b`` is tried against every red state ``r``: ``b`` is merged into ``r`` (the edge into ``b`` now
goes to ``r``) and ``b``'s subtree is *folded* into the automaton from ``r`` (for each ``x``-child
``c`` of a folded node ``n`` whose state ``q`` has an ``x``-successor ``d``, fold ``c`` into ``d``;
else ``c`` becomes ``q``'s ``x``-child), and undone. A merge that puts an accepting and a rejecting
node in one state is inconsistent; the others score the number of labelled nodes folded into a
state of the same label, the *evidence* for the merge. If some blue state (taken in prefix order:
shortest, then least) has no consistent merge, it turns red (its merges were all refuted);
otherwise the merge with the highest score is made (ties: the first blue, then the first red).
It stops when no blue state is left. Unlike ALERGIA (:mod:`automata.alergia`), which takes the
*first* merge its test accepts, the order here is decided by the evidence, which is what makes
EDSM generalise from sparse data (it won Abbadingo One); unlike RPNI, which also merges the
first consistent pair, it does not commit early merges that only lack a refutation.

EDSM has no parameter. (A common variant also turns a blue state red when its best merge scores
below a threshold; on traces that end rarely, as here, most blue states then score 0 and turn
red, and the automaton grows towards the prefix tree: we measured it to be impractically slow.)

**The PDFA.** The red states and their transitions are the DFA. The accepted traces are run
through it: the transitions they take, with their counts, and the states where they end, with
theirs, give ``P = count / total`` and ``F = stops / total`` per state (the ALERGIA estimate on
the merged automaton). A transition that only rejected traces take is not a transition of the
PDFA, and states that accepted traces never reach are dropped. So every rejected training trace
has probability 0: it ends in a rejecting state (where no accepted trace ends, ``F = 0``) or
leaves the accepted traces' transitions.

**``edsm-hoeffding``: the accepted traces' frequencies as evidence.** EDSM's evidence is the
labels alone; it ignores how often the accepted traces take each transition and end in each
state, which is all the evidence ALERGIA uses (R. C. Carrasco and J. Oncina, "Learning
stochastic regular grammars by means of a state merging method", ICGI 1994). With ``eps``
(``learn_pdfa(..., "edsm-hoeffding", rejected=..., eps=0.05)``), EDSM's search uses both, as
FlexFringe's heuristics do for labelled and unlabelled traces alike (S. Verwer and C. A.
Hammerschmidt, "flexfringe: a passive automaton learning package", ICSME 2017). The fold keeps,
per state of the merged automaton, how many accepted traces arrive, end and take each
transition (the tree's counts, added up as nodes fold together), and at every pair ``(q, n)`` it
folds where both counts are above 0 it makes ALERGIA's Hoeffding test on them: the merge is
refused when ``|f_q / n_q - f_n / n_n| > sqrt(0.5 ln(2 / eps)) (1 / sqrt(n_q) + 1 / sqrt(n_n))``
for the stops or for some symbol's transitions. A merge that passes scores the labelled nodes
that agree, as EDSM's, plus ``min(n_q, n_n)`` for every pair tested: the accepted traces the
merge folds together, so that merges backed by many traces come first. Everything else (the
red-blue order, turning red a blue state without a consistent merge, the PDFA) is EDSM's. The
consistency with the labels is EDSM's too, so every rejected training trace still gets
probability 0. Measured on the known targets, it meets the check of 99% on 16 of 27 with 1,000
traces per label (``edsm``: 14) and on 25 of 27 with 10,000 (``edsm``: 24), losing none that
``edsm`` meets, in 1.9 and 3.3 times ``edsm``'s time. On the gridworld's near-identical
demonstrations the frequencies record the demonstrations' lengths, so the Hoeffding test keeps
ALERGIA's 15 to 17 states where ``edsm`` learns 2 (README, "Accepted and rejected traces").

**``edsm-lr``: a likelihood-ratio test, and the transitions one side lacks.** On the 50-state,
8-symbol DFA targets the Hoeffding test is weak where it matters: a state's next symbol is
uniform over its transitions, so two states differ most by a transition one has and the other
lacks, and the Hoeffding bound lets a state through 20 traces that never took a symbol the other
takes a third of the time. ``edsm_run(..., lr=LR_ALPHA)`` (used by :mod:`automata.edsm_search`
with ``SearchConfig(lr=True)``) makes the fold's test the likelihood-ratio (G) test of
homogeneity on the pair's counts of the stops and of each symbol (T. Dunning, "Accurate methods
for the statistics of surprise and coincidence", Computational Linguistics 19(1), 1993; the
likelihood-ratio heuristic of FlexFringe, Verwer and Hammerschmidt 2017): refused when ``G`` is
above the chi-square quantile at level ``alpha`` for the outcomes either count has, less one.
The score is ``edsm-hoeffding``'s minus, for every symbol one side of a tested pair took and the
other did not, the traces the other side would be expected to have taken on it (its count times
the frequency on the side that took it): evidence against the merge, where ``edsm-hoeffding``
counts such a pair as evidence for it. Why: along the run of ``bench/merge_oracle.py`` on
``dfa-50x8-s0`` (EDSM told which merges are right), ``edsm-hoeffding``'s best merge at a
decision was right at 117 of 345 decisions, and at 101 of the other 228, where a right merge
was ranked below it (185 of 246 and 189 of 263 on ``-s1`` and ``-s2``, 61 of 61 on
``pdfa-20x5-s1``), it merged a blue state whose target state had no red state yet: that state
should have turned red. Such a blue state has the most traces
(it waited while right merges were made) and a consistent merge somewhere, which the Hoeffding
score rewards for the traces it folds; the likelihood-ratio test refuses more of those merges,
and the penalty scores the rest below the right ones. ``alpha = 0.001`` and the penalty's
weight (1) were chosen on the study's targets (README, "Accepted and rejected traces"), so the
study measures them where they were tuned.

The kernel (:func:`automata.kernels.edsm`) keeps the automaton as a ``[M, |Sigma|]`` successor
table over the ``M`` tree nodes and folds on an explicit stack, logging every change so that a
tentative merge is undone in the time it took: a round costs ``O(red x |Sigma| x M)`` at worst.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from automata.alergia import pdfa_from_counts
from automata.fpta import FPTA
from automata.pdfa import PDFA

#: ``edsm-lr``'s level of the likelihood-ratio test (module docstring).
LR_ALPHA = 0.001


def lr_thresholds(alpha: float, n_symbols: int) -> np.ndarray:
    """``[n_symbols + 1]``: the likelihood-ratio test's thresholds, ``chi[d]`` the chi-square
    quantile at level ``alpha`` for ``d`` degrees of freedom (``chi[0]`` unused: a pair with one
    outcome is not tested; at most ``n_symbols``, the stop and the symbols less one)."""
    from scipy.stats import chi2

    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0 < alpha < 1:
        raise ValueError(f"the likelihood-ratio test's level must be a number in (0, 1), got {alpha!r}")
    return np.array([math.inf] + [float(chi2.isf(alpha, d)) for d in range(1, n_symbols + 1)])


def kernel_tree(fpta: FPTA) -> tuple:
    """The prefix tree as the EDSM kernels take it: ``(first_child, n_children, sym, stops, neg,
    K, count)``, ``neg`` all 0 for a tree without rejected traces and ``K`` at least 1."""
    neg = fpta.rejected if fpta.rejected is not None else np.zeros(fpta.n_nodes, dtype=np.int64)
    return (
        fpta.first_child,
        fpta.n_children,
        fpta.sym,
        fpta.stops,
        neg,
        max(len(fpta.alphabet), 1),
        fpta.count,
    )


def check_level(eps) -> None:
    """``ValueError`` unless ``eps`` is None or a Hoeffding-test level, a number in ``(0, 2]``."""
    if eps is not None and (isinstance(eps, bool) or not isinstance(eps, (int, float)) or not 0 < eps <= 2):
        raise ValueError(f"eps must be a number in (0, 2], got {eps!r}")


def edsm_dfa(fpta: FPTA, eps: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The blue-fringe EDSM DFA of a labelled prefix tree (module docstring).

    Args:
        fpta: from ``build_fpta(accepted, rejected)`` (without rejected traces every merge is
            consistent, and the result is the one-state automaton of the accepted symbols).
        eps: None for plain EDSM; a number in ``(0, 2]`` for ``edsm-hoeffding`` (module
            docstring): merges must also pass ALERGIA's Hoeffding test at this ``eps``, and the
            accepted traces they fold together add to their score.

    Returns:
        ``(red, delta)``: ``red[i]``, the tree node of state ``i`` (the root first), and
        ``delta[i, x]`` (``[R, |Sigma|]``), the state reached from ``i`` on symbol ``x`` (-1 if none).
    """
    red, delta, _, _ = edsm_run(fpta, eps)
    return red, delta


def edsm_run(
    fpta: FPTA,
    eps: float | None = None,
    choices: Sequence[int] = (),
    sinks: bool = False,
    lr: float | None = None,
) -> tuple[np.ndarray, np.ndarray, bool, int]:
    """:func:`edsm_dfa` whose first merge decisions are given (:mod:`automata.edsm_search`).

    Args:
        fpta, eps: as in :func:`edsm_dfa`.
        choices: ``choices[t]`` is the rank of the merge made at merge decision ``t`` among the
            consistent ones (0: EDSM's, the highest score; ties in EDSM's scan order); EDSM's
            own after them (:func:`automata.kernels.edsm`). Empty: :func:`edsm_dfa`. Choices
            beyond the run's last decision are not used.
        sinks: a state that no accepted trace reaches is never a blue state, the candidate of a
            merge or of turning red (a *rejecting sink*, :mod:`automata.edsm_search`): it stays
            out of the DFA, which has no transition to it (it may still be folded into another
            state by a merge of its parents).
        lr: ``edsm-lr`` (module docstring) with its likelihood-ratio test at this level (a number
            in ``(0, 1)``, such as :data:`LR_ALPHA`); ``eps`` must then be None. None: the EDSM
            that ``eps`` gives.

    Returns:
        ``(red, delta, valid, n_merges)``: as :func:`edsm_dfa`; ``valid``, False when some
        decision ``t`` had at most ``choices[t]`` consistent merges (then there is no result);
        and ``n_merges``, the number of the run's merge decisions.
    """
    from automata import kernels

    tree = kernel_tree(fpta)
    K = tree[5]
    check_level(eps)
    log_term = -1.0 if eps is None else math.sqrt(0.5 * math.log(2 / eps))  # eps 2: 0, frequencies equal
    if not isinstance(sinks, (bool, np.bool_)):
        raise ValueError(f"sinks must be True or False, got {sinks!r}")
    if lr is not None and eps is not None:
        raise ValueError("give eps (edsm-hoeffding's test) or lr (edsm-lr's), not both")
    chi = lr_thresholds(lr, K) if lr is not None else np.zeros(0)
    ch = np.asarray(choices, dtype=np.int64).reshape(-1)
    if (ch < 0).any():
        raise ValueError(f"choices are ranks, >= 0; got {ch.min()}")
    red, delta, valid, n_merges = kernels.edsm(*tree, log_term, ch, bool(sinks), chi)
    return red, delta, bool(valid), int(n_merges)


def edsm(fpta: FPTA, alphabet: Sequence[str] | None = None, eps: float | None = None) -> PDFA:
    """The PDFA of the EDSM DFA with the accepted traces' frequencies (module docstring).

    Args:
        fpta: the prefix tree of the accepted and rejected traces.
        alphabet: the PDFA's alphabet (default the tree's).
        eps: None for plain EDSM, else ``edsm-hoeffding``'s (:func:`edsm_dfa`).

    Returns:
        The PDFA; its states are the DFA's states that accepted traces reach, in the DFA's order
        (the initial state first).
    """
    return pdfa_on_dfa(fpta, edsm_dfa(fpta, eps)[1], alphabet)


def run_tree(fpta: FPTA, delta: np.ndarray) -> np.ndarray:
    """``[M]``: the state of a DFA (``delta[q, x]``, -1 for none; state 0 initial) each tree node's
    prefix leads to, -1 where it leaves the DFA's transitions."""
    state = np.empty(fpta.n_nodes, dtype=np.int64)
    state[0] = 0
    # The tree's nodes are numbered breadth-first (automata.fpta): one level at a time, vectorised.
    bounds = np.searchsorted(fpta.depth, np.arange(1, int(fpta.depth.max()) + 2))
    for lo, hi in itertools.pairwise(bounds):
        src = state[fpta.parent[lo:hi]]
        state[lo:hi] = np.where(src >= 0, delta[np.maximum(src, 0), fpta.sym[lo:hi]], -1)
    return state


def pdfa_on_dfa(fpta: FPTA, delta: np.ndarray, alphabet: Sequence[str] | None = None) -> PDFA:
    """The PDFA with the support of a DFA consistent with the tree and the accepted traces'
    frequencies on it (module docstring, "The PDFA").

    Args:
        fpta: the prefix tree.
        delta: ``[R, |Sigma|]``, the DFA (state 0 initial, -1 for no transition); every accepted
            trace must stay on its transitions.
        alphabet: the PDFA's alphabet (default the tree's).
    """
    R, K = delta.shape
    state = run_tree(fpta, delta)
    on = state[fpta.parent[1:]] >= 0
    counts = np.zeros((R, K), dtype=np.int64)
    np.add.at(counts, (state[fpta.parent[1:]][on], fpta.sym[1:][on]), fpta.count[1:][on])
    stops = np.zeros(R, dtype=np.int64)
    arrived = state >= 0
    np.add.at(stops, state[arrived], fpta.stops[arrived])
    if (fpta.count[~arrived] > 0).any():
        raise ValueError("an accepted trace leaves the DFA's transitions")
    targets = np.where(counts > 0, delta, -1)
    # Keep the states the accepted traces reach: those of the nodes they arrive at.
    keep = np.zeros(R, dtype=bool)
    keep[0] = True
    keep[state[fpta.count > 0]] = True
    index = np.cumsum(keep) - 1
    targets = np.where(targets >= 0, index[np.maximum(targets, 0)], -1)[keep]
    return pdfa_from_counts(fpta.alphabet, counts[keep], targets, stops[keep], alphabet)
