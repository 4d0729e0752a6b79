"""Passive learning of PDFAs from traces: native ALERGIA and MDI, and aalpy's learners.

ALERGIA: R. C. Carrasco and J. Oncina, "Learning stochastic regular grammars by
means of a state merging method", ICGI 1994. aalpy: E. Muskardin, B. K. Aichernig,
I. Pill, A. Pferscher and M. Tappler, "AALpy: an active automata learning
library", Innovations in Systems and Software Engineering 18, 2022.

**How trace ends are encoded.** aalpy's ``run_Alergia(data, "mc")`` learns a
Markov chain over *outputs*; every sequence must start with the same initial
output, and nothing says when a sequence stops. Without help a learned chain
can loop with probability 1 where the data had traces of several lengths (a
test pins this down). So each trace ``x1 ... xn`` is given to aalpy as
``<init> x1 ... xn <stop>``. In the learned chain, a state's transitions to
states with output ``x`` become the PDFA's emissions ``P(q, x)`` and
``delta(q, x)``, the transition to a ``<stop>`` state becomes ``F(q)``, and the
``<stop>`` states (which have no successors) are dropped. The chain's states
with output ``<init>`` are the PDFA's initial state.

Learners (:class:`Algo`):

* ``alergia`` (the default): the native ALERGIA of :mod:`automata.alergia`,
  which learns the same PDFA as aalpy's ``run_Alergia`` on this encoding, with
  memory linear in the input and no recursion.
* ``alergia-aalpy``: aalpy's ``run_Alergia`` (Hoeffding test with ``eps``).
* ``alergia-gsm``: aalpy's ``run_Alergia_GSM``, ALERGIA on its generalized
  state-merging framework.
* ``alergia-edsm``: the same with EDSM (evidence-driven) scoring of merges.
* ``mdi``: MDI (:mod:`automata.mdi`), merges judged by the Kullback-Leibler
  divergence to the training sample per state removed; ``eps`` is its ``alpha``.
* ``alergia-negative``: the native ALERGIA that also learns from *rejected* traces
  (``learn_pdfa(traces, rejected=...)``): a merge that would make the automaton
  accept a rejected training trace is refused (:mod:`automata.merging`, "Rejected
  traces"), so the learned PDFA gives every rejected training trace probability 0.
  The probabilities are ALERGIA's frequencies of the accepted traces. Symbols that
  occur in rejected traces only are in the alphabet with probability 0 everywhere
  (known, and never accepted), unlike symbols no trace shows, which are outside it
  (:meth:`~automata.pdfa.PDFA.with_unseen` smooths the latter only). Without
  rejected traces it learns exactly what ``alergia`` learns.
* ``edsm``: evidence-driven state merging of the accepted and rejected traces
  (:mod:`automata.edsm`; Lang, Pearlmutter and Price, ICGI 1998): the DFA that the
  merges with the most agreeing labels give (not the first consistent merge, as in
  RPNI and ``alergia-negative``), with the accepted traces' frequencies on it. It
  generalises from far fewer traces than ``alergia-negative`` on random targets
  (README, "Accepted and rejected traces"); every rejected training trace has
  probability 0. It has no parameter: ``eps`` must be None.
* ``edsm-hoeffding``: ``edsm`` whose merges must also pass ALERGIA's Hoeffding test on the
  accepted traces' counts (``eps``, default 0.05) and whose evidence also counts the accepted
  traces a merge folds together (:mod:`automata.edsm`, "edsm-hoeffding"; the frequencies are
  ALERGIA's evidence, Carrasco and Oncina, ICGI 1994). On the known targets it meets the check
  on more of them than ``edsm`` at 1,000 and at 10,000 traces per label, in about 2 and 3 times
  ``edsm``'s time; on the gridworld's demonstrations the Hoeffding test keeps ALERGIA's states
  (the demonstrations' lengths) where ``edsm`` learns two (README, "Accepted and rejected traces"). With ``eps="auto"``, ALERGIA's held-out curve on the
  accepted traces chooses it, as for ``alergia-negative``.
* ``edsm-search``: ``edsm-hoeffding`` (``eps``, default 0.05, or ``auto``) with a local search
  over its merge decisions for a DFA with fewer states (:mod:`automata.edsm_search`; Bugalho
  and Oliveira, Pattern Recognition 2005): every run of the search is an EDSM run, so every
  rejected training trace has probability 0. Its bounds are ``search``
  (:class:`automata.edsm_search.SearchConfig`: at most 300 runs of EDSM by default), and it costs
  up to that many times ``edsm-hoeffding``'s time (README, "Accepted and rejected traces").
  ``SearchConfig(sinks=True, lr=True)`` makes every run ``edsm-lr``'s with rejecting sinks
  (:mod:`automata.edsm`: a likelihood-ratio test instead of the Hoeffding test, ``eps`` must be None),
  the learner that meets the issue's check on the most known targets at 1,000 traces per label.
* ``dfasat``: exact identification (:mod:`automata.dfasat`; Heule and Verwer, ICGI 2010):
  the *smallest* DFA consistent with the accepted and rejected traces, found by a SAT
  solver on a growing part of the prefix tree, with the accepted traces' frequencies on
  it; EDSM's DFA when the solver's conflict budget runs out. Slower than ``edsm``, and
  it generalises where EDSM's greedy merges go wrong (README, "Accepted and rejected
  traces"). No parameter either; its search's bounds are ``sat``
  (:class:`automata.dfasat.SatConfig`), such as a larger conflict budget.

The learners other than ``alergia-negative``, ``edsm``, ``edsm-hoeffding``, ``edsm-search`` and ``dfasat`` refuse rejected
traces rather than ignore them.

``eps="auto"`` chooses the parameter by k-fold held-out log-likelihood on the
given traces only (:func:`automata.select.select_eps`).

aalpy merges recursively: a trace of about 1,500 symbols exceeds Python's default
recursion limit, so :func:`learn_pdfa` raises the limit for its calls; aalpy also
keeps each node's whole prefix, so its memory grows with the square of the
trace length (the native learners' does not).
"""

from __future__ import annotations

import logging
import math
import sys
import warnings
from collections.abc import Iterable, Sequence
from contextlib import contextmanager
from enum import Enum

import numpy as np

from automata.alergia import alergia
from automata.dfasat import SatConfig, dfasat
from automata.edsm import edsm
from automata.edsm_search import SearchConfig, edsm_search
from automata.fpta import FPTA, build_fpta
from automata.mdi import mdi
from automata.pdfa import PDFA
from automata.traces import RESERVED

log = logging.getLogger(__name__)
INIT, STOP = RESERVED


class Algo(str, Enum):
    """The learners (module docstring); the values are the CLI's ``--algo`` names."""

    alergia = "alergia"
    alergia_aalpy = "alergia-aalpy"
    alergia_gsm = "alergia-gsm"
    alergia_edsm = "alergia-edsm"
    mdi = "mdi"
    alergia_negative = "alergia-negative"
    edsm = "edsm"
    edsm_hoeffding = "edsm-hoeffding"
    edsm_search = "edsm-search"
    dfasat = "dfasat"


NATIVE = (
    Algo.alergia,
    Algo.mdi,
    Algo.alergia_negative,
    Algo.edsm,
    Algo.edsm_hoeffding,
    Algo.edsm_search,
    Algo.dfasat,
)
#: The learners that use rejected traces.
NEGATIVE = (Algo.alergia_negative, Algo.edsm, Algo.edsm_hoeffding, Algo.edsm_search, Algo.dfasat)
#: Their names, for messages.
NEGATIVE_NAMES = ", ".join(a.value for a in NEGATIVE[:-1]) + " or " + NEGATIVE[-1].value
#: The learners without a parameter (``eps`` must be None; :func:`default_eps` gives them 0).
PARAMETERLESS = (Algo.edsm, Algo.dfasat)
#: MDI's default ``alpha * n_traces``: the log-likelihood (nats) a merge may lose per state removed.
MDI_NATS_PER_STATE = 2.0


def default_eps(algo: Algo | str, n_traces: int) -> float:
    """The parameter used when ``eps`` is None: ALERGIA's ``eps = 0.05`` (EDSM has none; 0); MDI's
    ``alpha = MDI_NATS_PER_STATE / n_traces``. (A correct merge loses a bounded
    number of nats of training log-likelihood whatever the sample size, while
    alpha is a divergence per trace, so a fixed alpha would merge more and more
    loosely as traces are added.)"""
    if Algo(algo) is Algo.mdi:
        return MDI_NATS_PER_STATE / max(n_traces, 1)
    if Algo(algo) in PARAMETERLESS:
        return 0
    return 0.05


def encode_for_aalpy(traces: Iterable[Sequence[str]]) -> list[list[str]]:
    """``[<init>, x1, ..., xn, <stop>]`` per trace (see the module docstring)."""
    traces = list(traces)
    bad = set().union(*traces) & set(RESERVED) if traces else set()
    if bad:
        raise ValueError(f"symbol {sorted(bad)[0]!r} is reserved")
    return [[INIT, *t, STOP] for t in traces]


@contextmanager
def _recursion_limit(n: int):
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, n))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def run_aalpy(data: list[list[str]], algo: Algo = Algo.alergia_aalpy, eps: float = 0.05):
    """Call aalpy's learner on already encoded data; returns its ``MarkovChain``."""
    from aalpy.learning_algs import run_Alergia, run_Alergia_GSM

    longest = max((len(d) for d in data), default=0)
    with _recursion_limit(4 * longest + 2000), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Automaton is not input-complete")
        if algo in (Algo.alergia, Algo.alergia_aalpy):
            return run_Alergia(data, "mc", eps=eps, print_info=False)
        return run_Alergia_GSM(data, "mc", eps=eps, edsm=algo is Algo.alergia_edsm, print_info=False)


def mc_to_pdfa(mc, alphabet: Sequence[str] | None = None) -> PDFA:
    """Convert aalpy's Markov chain over ``<init> x1 ... xn <stop>`` into a :class:`PDFA`.

    ``alphabet`` fixes the symbol order (default: sorted symbols of the chain).
    """
    states = [s for s in mc.states if s.output != STOP]
    if alphabet is None:
        alphabet = sorted({t.output for s in states for t, _ in s.transitions if t.output != STOP})
    alphabet = tuple(alphabet)
    sidx = {s: i for i, s in enumerate(alphabet)}
    # The initial state first, then the others in aalpy's order.
    states.sort(key=lambda s: s is not mc.initial_state)
    qidx = {id(s): i for i, s in enumerate(states)}
    Q, K = len(states), len(alphabet)
    P = np.zeros((Q, K))
    delta = np.full((Q, K), -1, dtype=np.int64)
    F = np.zeros(Q)
    for s in states:
        q = qidx[id(s)]
        for t, p in s.transitions:
            if t.output == STOP:
                F[q] += p
            else:
                if t.output not in sidx:
                    raise ValueError(f"symbol {t.output!r} is not in the given alphabet")
                x = sidx[t.output]
                if delta[q, x] >= 0 and delta[q, x] != qidx[id(t)]:
                    raise ValueError("aalpy returned a nondeterministic chain")
                P[q, x] += p
                delta[q, x] = qidx[id(t)]
    # Renormalise the rounding of aalpy's frequencies.
    tot = P.sum(axis=1) + F
    P, F = P / tot[:, None], F / tot
    return PDFA(alphabet=alphabet, delta=delta, P=P, F=F, q0=0)


def check_eps(algo: Algo, eps: float) -> float:
    """Validate a learner's parameter: ALERGIA's ``eps`` in ``(0, 2]``, MDI's ``alpha >= 0``
    (EDSM has none: :func:`default_eps` gives it 0)."""
    if isinstance(eps, bool) or not isinstance(eps, (int, float)) or not math.isfinite(eps):
        raise ValueError(f"eps must be a number or 'auto', got {eps!r}")
    if algo in PARAMETERLESS:
        if eps != 0:
            raise ValueError(f"{algo.value} has no parameter; got eps={eps}")
        return 0.0
    if algo is Algo.mdi:
        if eps < 0:
            raise ValueError(f"mdi's eps (alpha) must be >= 0, got {eps}")
    elif not 0 < eps <= 2:
        raise ValueError(f"eps must be in (0, 2], got {eps}")
    return float(eps)


def learn_fpta(
    fpta: FPTA,
    algo: Algo | str,
    eps: float | None = None,
    alphabet: Sequence[str] | None = None,
    max_states: int | None = None,
    sat: SatConfig | None = None,
    search: SearchConfig | None = None,
) -> PDFA:
    """A native learner (``alergia``, ``mdi``, ``alergia-negative``, ``edsm``, ``edsm-hoeffding``,
    ``edsm-search`` or ``dfasat``) on an already built prefix tree.

    ``eps``, ``sat`` and ``search`` as in :func:`learn_pdfa` (``eps`` None: :func:`default_eps`);
    ``max_states`` raises :class:`~automata.merging.TooManyStates` beyond that many states. A tree
    with rejected traces (``build_fpta(traces, rejected)``) needs one of :data:`NEGATIVE`.
    """
    algo = Algo(algo)
    _check_sat(algo, sat)
    _check_search(algo, search)
    if _lr(algo, search):
        _check_no_eps(eps)
    else:
        eps = check_eps(algo, default_eps(algo, fpta.n_traces) if eps is None else eps)
    if fpta.rejected is not None and algo not in NEGATIVE:
        raise ValueError(
            f"{algo.value} learns from accepted traces only; this prefix tree holds "
            f"{fpta.n_rejected} rejected ones (use {NEGATIVE_NAMES})"
        )
    if algo is Algo.edsm:
        return edsm(fpta, alphabet=alphabet)
    if algo is Algo.edsm_hoeffding:
        return edsm(fpta, alphabet=alphabet, eps=eps)
    if algo is Algo.edsm_search:
        return edsm_search(fpta, alphabet=alphabet, eps=eps, config=search)
    if algo is Algo.dfasat:
        return dfasat(fpta, alphabet=alphabet, config=sat)
    if algo in (Algo.alergia, Algo.alergia_negative):
        return alergia(fpta, eps, same_symbol=True, alphabet=alphabet, max_states=max_states)
    if algo is Algo.mdi:
        return mdi(fpta, eps, alphabet=alphabet, max_states=max_states)
    raise ValueError(f"{algo.value} is not a native learner; use learn_pdfa")


def curve_algo(algo: Algo | str) -> Algo:
    """The learner whose held-out curve on the accepted traces chooses ``algo``'s ``eps="auto"``:
    ALERGIA's for ``alergia-negative``, ``edsm-hoeffding`` and ``edsm-search``, whose ``eps`` is
    ALERGIA's (held-out accepted traces cannot score the rejected ones), else ``algo`` itself."""
    algo = Algo(algo)
    return Algo.alergia if algo in (Algo.alergia_negative, Algo.edsm_hoeffding, Algo.edsm_search) else algo


def resolve_eps(traces: Sequence[Sequence[str]], algo: Algo | str, eps: float | str | None) -> float:
    """The number :func:`learn_pdfa` learns with: ``eps`` itself (a numeric string read as a
    number), :func:`default_eps` for None, or for ``"auto"`` the value :func:`automata.select.select_eps`
    chooses on ``traces`` (5-fold, fewer for fewer traces; the default for a single trace, with a
    warning). Validated by :func:`check_eps`."""
    algo = Algo(algo)
    if isinstance(eps, str) and eps != "auto":
        try:
            eps = float(eps)
        except ValueError:
            raise ValueError(f"eps must be a number or 'auto', got {eps!r}") from None
    if eps is None:
        eps = default_eps(algo, len(traces))
    elif eps == "auto":
        from automata.select import select_eps

        if len(traces) < 2:
            # nothing can be held out of one trace: fall back to the default
            eps = default_eps(algo, len(traces))
            log.warning("%s: eps=auto needs 2 traces to hold one out; 1 given, using eps=%g", algo.value, eps)
        else:
            sel = select_eps(traces, k=min(5, len(traces)), algo=curve_algo(algo))
            log.info("%s: eps=auto chose %g", algo.value, sel.chosen)
            eps = sel.chosen
    return check_eps(algo, eps)


def learn_pdfa(
    traces: Iterable[Sequence[str]],
    algo: Algo | str = Algo.alergia,
    eps: float | str | None = None,
    alphabet: Sequence[str] | None = None,
    rejected: Iterable[Sequence[str]] | None = None,
    sat: SatConfig | None = None,
    search: SearchConfig | None = None,
) -> PDFA:
    """Learn a PDFA from traces (lists of symbols).

    Args:
        traces: the (accepted) traces, following :mod:`automata.traces`' convention.
        algo: the learner (:class:`Algo`).
        eps: the learner's parameter: ALERGIA's Hoeffding-test confidence in
            ``(0, 2]`` (smaller merges more), MDI's ``alpha >= 0`` (larger merges
            more); None for :func:`default_eps`; ``"auto"`` to choose it by
            5-fold (fewer for fewer than 5 traces) held-out log-likelihood on
            ``traces`` with :func:`automata.select.select_eps` (its default grid
            and smoothing; for ``alergia-negative``, ALERGIA's curve on the accepted
            traces, and for ``edsm-hoeffding`` and ``edsm-search``); with a single trace nothing can be held out and the default is
            used (with a warning). A numeric string is read as a number. None with
            ``search=SearchConfig(lr=True)``, whose runs have no Hoeffding test (a
            ``ValueError`` otherwise).
        alphabet: the PDFA's alphabet (default: the symbols seen, in accepted and
            rejected traces). Symbols given here but never seen get probability 0
            everywhere.
        rejected: traces that must get probability 0, for the learners of :data:`NEGATIVE`
            (the module docstring); the other learners raise ``ValueError`` if any
            is given. A trace both in ``traces`` and in ``rejected`` raises
            ``ValueError``.
        sat: ``dfasat``'s search bounds (:class:`automata.dfasat.SatConfig`; None: its
            defaults, 20,000 conflicts per solver call); ``ValueError`` for the other learners.
        search: ``edsm-search``'s bounds (:class:`automata.edsm_search.SearchConfig`; None: its
            defaults, at most 300 runs of EDSM); ``ValueError`` for the other learners.
    """
    algo = Algo(algo)
    _check_sat(algo, sat)
    _check_search(algo, search)
    traces = [t if isinstance(t, list) else list(t) for t in traces]
    rejected = [t if isinstance(t, list) else list(t) for t in (rejected or [])]
    if not traces:
        raise ValueError("no traces to learn from")
    if rejected and algo not in NEGATIVE:
        raise ValueError(
            f"{algo.value} learns from accepted traces only; "
            f"use {NEGATIVE_NAMES} to learn from the {len(rejected)} rejected ones"
        )
    if eps is not None and algo in PARAMETERLESS:
        raise ValueError(f"{algo.value} has no parameter; eps={eps!r} is for the learners that have one")
    if algo in PARAMETERLESS and not rejected:
        log.warning(
            "%s without rejected traces: one state that accepts them all is consistent, so it learns one state",
            algo.value,
        )
    if _lr(algo, search):
        _check_no_eps(eps)  # edsm-lr has its own test, and "auto" would choose a level it never uses
    else:
        eps = resolve_eps(traces, algo, eps)
    if algo in NATIVE:
        fpta = build_fpta(traces, rejected if algo in NEGATIVE else None)
        if alphabet is not None:
            missing = set(fpta.alphabet) - set(alphabet)
            if missing:
                raise ValueError(f"traces use symbols outside the given alphabet: {sorted(missing)}")
        pdfa = learn_fpta(fpta, algo, eps, alphabet, sat=sat, search=search)
        if rejected:
            _check_rejected(pdfa, rejected)
        log.info(
            "%s learned %d states from %d traces%s (%s)",
            algo.value,
            pdfa.n_states,
            len(traces),
            f" and {len(rejected)} rejected ones" if rejected else "",
            "likelihood-ratio runs" if eps is None else f"eps={eps:g}",
        )
        return pdfa
    data = encode_for_aalpy(traces)
    mc = run_aalpy(data, algo, eps)
    seen = sorted(set().union(*traces))
    if alphabet is not None:
        missing = set(seen) - set(alphabet)
        if missing:
            raise ValueError(f"traces use symbols outside the given alphabet: {sorted(missing)}")
    pdfa = mc_to_pdfa(mc, alphabet if alphabet is not None else seen)
    log.info("%s learned %d states from %d traces (eps=%g)", algo.value, pdfa.n_states, len(data), eps)
    return pdfa


def _check_bounds(algo: Algo, value, name: str, what: str, owner: Algo, kind: type) -> None:
    """A learner's bounds (``sat=``, ``search=``): None, or a ``kind`` given to ``owner``."""
    if value is None:
        return
    if algo is not owner:
        raise ValueError(f"{name} ({what}) is for {owner.value}, not {algo.value}")
    if not isinstance(value, kind):
        raise ValueError(f"{name} must be an {kind.__module__}.{kind.__name__}, got {value!r}")


def _check_sat(algo: Algo, sat: SatConfig | None) -> None:
    _check_bounds(algo, sat, "sat", "the SAT solver's bounds", Algo.dfasat, SatConfig)


def _check_search(algo: Algo, search: SearchConfig | None) -> None:
    _check_bounds(algo, search, "search", "the search's bounds", Algo.edsm_search, SearchConfig)


def _lr(algo: Algo, search: SearchConfig | None) -> bool:
    """Whether ``edsm-search``'s runs are ``edsm-lr``'s (``SearchConfig(lr=True)``), which take
    no ``eps``."""
    return algo is Algo.edsm_search and search is not None and bool(search.lr)


def _check_no_eps(eps) -> None:
    if eps is not None:
        raise ValueError(
            f"eps={eps!r} is the level of edsm-search's Hoeffding test, which search.lr replaces; give one of them"
        )


def _check_rejected(pdfa: PDFA, rejected: list[list[str]]) -> None:
    """The guarantee of ``alergia-negative``: every rejected training trace has probability 0
    (by construction; checked, so that a bug is an error and never a silent wrong spec)."""
    distinct = [list(t) for t in dict.fromkeys(map(tuple, rejected))]
    ok = np.isneginf(pdfa.log_prob(distinct))
    if not ok.all():
        bad = distinct[int(np.flatnonzero(~ok)[0])]
        raise RuntimeError(f"the learner accepted the rejected trace {bad} (a bug; please report it)")
