"""EDSM with search: a local search over EDSM's merge decisions for a smaller consistent DFA.

M. Bugalho and A. L. Oliveira, "Inference of regular languages using state merging algorithms
with search", Pattern Recognition 38(9), 2005, report that how well a state-merging result
generalises is highly correlated with its number of states, and compare ways of searching the
tree of possible merges instead of committing EDSM's greedy choice at every step (Lang,
Pearlmutter and Price, ICGI 1998; :mod:`automata.edsm`). This module searches that tree
locally, with EDSM itself (by default ``edsm-hoeffding``'s, ``eps = 0.05``) as the move.

**A run and its choices.** A run of EDSM is fixed by its merge decisions (the rounds that end in a
merge rather than in turning a blue state red). A *choice sequence* ``c_0 c_1 ... c_{n-1}`` makes
decision ``t < n`` take the ``c_t``-th best consistent merge (0 is EDSM's own, the highest score;
ties in EDSM's scan order) and EDSM's own afterwards (:func:`automata.edsm.edsm_run`). The empty
sequence is EDSM's run.

**The search** (steepest descent on the number of states). A DFA's size here is the number of
its states that accepted traces reach: the states of its PDFA (:func:`automata.edsm.pdfa_on_dfa`
drops the others, which only rejected traces reach). The current sequence starts empty. Each step
runs, to the end, every neighbour ``s[:t] + [a]`` of the current ``s``, for decisions ``t <
depth`` that the current run makes and ranks ``1 <= a < width``, in that order (``t`` first;
``s`` itself is not run again); the neighbour whose DFA is the smallest (the first of them in
that order) becomes current if it is smaller than the current one's. (Counting every state of the DFA instead, the search met the check on the same targets
of up to 20 states, but on ``dfa-20x4-s0`` only just: it went from EDSM's 41 states to 25, whose
PDFA, 25 states, scored 0.991 / 0.990, where counting the PDFA's states gives 22, 1.000 / 1.000.)

The search stops when no neighbour is smaller (or the PDFA has one state), or when ``runs``
runs of EDSM have been made (a count, so the result does not depend on the machine's speed).
The result is the current DFA. Every run is an EDSM run, whose merges are all consistent, so the
DFA is consistent with every trace: as with ``edsm``, every rejected training trace gets probability 0 and every
accepted one more than 0.

**Rejecting sinks** (``SearchConfig(sinks=True)``, ``lfd spec learn --algo edsm-search --sinks``;
off by default). In every run, a state that no accepted trace reaches (in the automaton merged so
far) is never a blue state, the candidate of a merge or of turning red: it stays out of the DFA,
whose transition to it is missing, so it rejects as a sink would (a merge of its parents may still
fold it into another state, whose labels it then shares). This is FlexFringe's rejecting sink (S. Verwer and C. A.
Hammerschmidt, "flexfringe: a passive automaton learning package", ICSME 2017: a state with only
rejected traces is not a merge candidate). Near misses mostly leave the target's transitions, so
their tails are in the target's sink; without sinks EDSM merges those tails into live states
(on ``dfa-20x4-s0`` from 1,000 traces per label, 56 of the 57 merges of ``edsm-hoeffding`` that
join two of the target's states fold in a node of its sink; with sinks it makes none, and keeps
the same 23 states, in 23 red states instead of 41). The runs are shorter: on the
known targets of up to 20 states at 1,000 traces per label the search with sinks meets the check
on the same 18 of 21, with as many states or fewer on each, in 18 s against 261 s side by side
(README, "Accepted and rejected traces"). Every
rejected training trace still gets probability 0: it ends in a state where no accepted trace
ends, or leaves the transitions accepted traces take (a sink is never one of them).

**Cost.** At most ``runs`` times EDSM's time (each neighbour is a whole run; nothing is shared
between runs). From 1,000 traces of each label, one ``edsm-hoeffding`` run took 0.015 to 0.06 s
on the study's 20-state DFA targets and 0.8 to 2.9 s on its 50-state ones (``bench/
study_negatives.py``; README, "Accepted and rejected traces", for what the search gains and
costs on the known targets).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass

import numpy as np

from automata.edsm import LR_ALPHA, check_level, edsm_run, pdfa_on_dfa, run_tree
from automata.fpta import FPTA
from automata.pdfa import PDFA
from automata.recording import Recorder

log = logging.getLogger(__name__)

#: The largest budget of runs (:class:`SearchConfig`).
MAX_RUNS = 10**9

#: The results :func:`recorded` collects.
_RECORDER: Recorder[SearchResult] = Recorder("edsm_search_recorders")


@dataclass(frozen=True)
class SearchConfig:
    """The bounds of :func:`edsm_search` (module docstring).

    Attributes:
        width: the ranks tried at a decision: ``1 .. width - 1`` besides EDSM's own (>= 2).
        depth: the first merge decisions of the current run where another rank is tried (>= 1).
        runs: the most runs of EDSM the search makes, the first (EDSM's own) included (1 to
            :data:`MAX_RUNS`; 1 is EDSM alone).
        sinks: every run keeps the states that no accepted trace reaches out of its merges
            (rejecting sinks, module docstring); off by default.
        lr: every run is ``edsm-lr``'s (:mod:`automata.edsm`: the likelihood-ratio test at
            :data:`automata.edsm.LR_ALPHA` instead of the Hoeffding test, and the score takes off
            the traces expected on the transitions one side lacks); ``eps`` is then not used.
            Off by default.
    """

    width: int = 3
    depth: int = 40
    runs: int = 300
    sinks: bool = False
    lr: bool = False

    def __post_init__(self) -> None:
        for name, low in (("width", 2), ("depth", 1), ("runs", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not low <= v <= MAX_RUNS:
                raise ValueError(f"SearchConfig.{name} must be an integer in {low}..{MAX_RUNS}, got {v!r}")
        for name in ("sinks", "lr"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"SearchConfig.{name} must be True or False, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class SearchResult:
    """What :func:`edsm_search_dfa` found.

    Attributes:
        delta: ``[R, |Sigma|]``, the DFA (state 0 initial, -1 for no transition).
        states: its size: the states that accepted traces reach (:func:`live_states`).
        choices: the choice sequence of its run (module docstring; empty: EDSM's own DFA).
        greedy_states: the size of EDSM's own DFA (:func:`live_states`).
        runs: the runs of EDSM made.
        exhausted: True when the search stopped because ``runs`` ran out, False when no neighbour
            was smaller.
    """

    delta: np.ndarray
    states: int
    choices: tuple[int, ...]
    greedy_states: int
    runs: int
    exhausted: bool


def live_states(fpta: FPTA, delta: np.ndarray) -> int:
    """The number of states of the DFA ``delta`` that accepted traces reach (the initial state
    included): the states of its PDFA (:func:`automata.edsm.pdfa_on_dfa`)."""
    state = run_tree(fpta, delta)
    return int(np.unique(np.concatenate([[0], state[fpta.count > 0]])).size)


def recorded() -> AbstractContextManager[list[SearchResult]]:
    """Collect the :class:`SearchResult` of every :func:`edsm_search_dfa` call made inside the
    block, in order, for a caller of ``learn_pdfa(..., "edsm-search")``, which returns only the
    PDFA (as :func:`automata.dfasat.recorded`). Blocks nest; the record is per context."""
    return _RECORDER.recorded()


def edsm_search_dfa(fpta: FPTA, eps: float | None = 0.05, config: SearchConfig | None = None) -> SearchResult:
    """The DFA of the search (module docstring) on a labelled prefix tree.

    Args:
        fpta: from ``build_fpta(accepted, rejected)``.
        eps: the EDSM of the runs: a number in ``(0, 2]`` for ``edsm-hoeffding``'s (default 0.05),
            None for plain ``edsm``; with ``config.lr`` not used (its default is ignored;
            :func:`automata.learn_pdfa` and ``lfd spec learn`` refuse one given with it).
        config: the bounds (:class:`SearchConfig`; default ``SearchConfig()``).

    The result is also added to every open :func:`recorded` list.
    """
    return _RECORDER.add(_search(fpta, eps, config))


def _search(fpta: FPTA, eps: float | None, config: SearchConfig | None) -> SearchResult:
    cfg = config or SearchConfig()
    if not isinstance(cfg, SearchConfig):
        raise ValueError(f"config must be an automata.SearchConfig, got {cfg!r}")
    sinks = bool(cfg.sinks)
    lr = LR_ALPHA if cfg.lr else None
    if lr is not None:
        check_level(eps)  # not used, but never a wrong one
        eps = None  # edsm-lr's test replaces the Hoeffding test
    _, delta, _, merges = edsm_run(fpta, eps, sinks=sinks, lr=lr)
    best, current, runs = delta, (), 1
    greedy = size = live_states(fpta, delta)
    exhausted = False
    while size > 1:  # one state cannot get smaller
        step = None  # (states, choices, delta, merges) of the smallest neighbour so far
        # a decision the current run does not make has no other rank to try, and the current
        # sequence with its own last rank is the current run: neither is run
        for t in range(min(cfg.depth, merges)):
            for a in range(1, cfg.width):
                if t == len(current) - 1 and a == current[-1]:
                    continue
                if runs >= cfg.runs:
                    exhausted = True
                    break
                choices = (*current[:t], *(0,) * (t - len(current)), a)
                _, d, valid, m = edsm_run(fpta, eps, choices, sinks, lr)
                runs += 1
                if not valid:
                    continue
                n = live_states(fpta, d)
                if n < (step[0] if step else size):
                    step = (n, choices, d, m)
            if exhausted:
                break
        if step is not None:  # also when the budget ran out part-way: it is a smaller DFA
            size, current, best, merges = step
        if step is None or exhausted:
            break
    log.info(
        "edsm-search: %d states (EDSM's own %d) in %d runs%s",
        size,
        greedy,
        runs,
        ", the budget spent" if exhausted else "",
    )
    return SearchResult(best, size, tuple(int(c) for c in current), greedy, runs, exhausted)


def edsm_search(
    fpta: FPTA,
    alphabet: Sequence[str] | None = None,
    eps: float | None = 0.05,
    config: SearchConfig | None = None,
) -> PDFA:
    """The PDFA of :func:`edsm_search_dfa`'s DFA with the accepted traces' frequencies
    (:func:`automata.edsm.pdfa_on_dfa`)."""
    return pdfa_on_dfa(fpta, edsm_search_dfa(fpta, eps, config).delta, alphabet)
