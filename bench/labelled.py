"""Labelled problems with known targets: random DFAs and PDFAs, accepted and rejected traces,
and the STAMINA competition's score.

After the STAMINA competition: N. Walkinshaw, B. Lambeau, C. Damas, K. Bogdanov and
P. Dupont, "STAMINA: a competition to encourage the development and assessment of software
model inference techniques", Empirical Software Engineering 18, 2013. Everything is seeded:
the same :class:`LabelledSpec` gives the same target, training set and test set.

**Targets** (:func:`make_target`), over the symbols ``a0, a1, ...``:

* ``dfa``: a random DFA (:func:`random_dfa`). Reachability first (every state ``q >= 1``
  gets one incoming transition from an earlier state, on a symbol it does not use yet, as in
  :func:`pautomac.random_dpfa`), then every other (state, symbol) pair a transition with
  probability ``sparsity`` to a uniformly drawn state; a missing transition goes to a
  rejecting sink. Each state accepts with probability ``p_accept`` (at least one does).
  Accepted traces are random walks (:func:`walk_pdfa`): in a state, uniformly one of the
  symbols that keep an accepting state reachable, or stop with probability ``p_stop`` where
  the state accepts (so a walk never enters a state that cannot accept).
* ``pdfa``: a random DPFA of :func:`pautomac.random_dpfa` (every state may stop); its
  language is its support (the traces of probability > 0), and the accepted traces are its
  samples.

**Rejected traces** are near misses, as in STAMINA: an accepted trace drawn from the target
with one edit (a uniformly chosen substitution, insertion or deletion of a uniformly chosen
symbol at a uniformly chosen place), kept if the target rejects it.

**The data** (:func:`make_problem`): ``n_train`` accepted and ``n_train`` rejected training
traces (with repeats), and ``n_test`` of each for testing, drawn the same way but never a
trace of the training set (so that a learner that only remembers its training data scores
no better than chance on what it has not seen). A target whose language (or its near misses)
is too small for that at the largest training size (``capacity``; :class:`TooFewTraces`) is
replaced by the next one drawn from the same generator, so every seed gives a target, the same
one whatever the training size.

**The score** (:func:`rates`): the accepted-trace rate (the held-out accepted traces the
model accepts), the rejected-trace rate (the held-out rejected ones it rejects) and their
mean, the balanced classification rate (BCR), STAMINA's score.

**What the data show** (:func:`ceiling`): the score of a learner that found the target's states
exactly and took from the training traces everything else, as the learners here do: the
target restricted to the transitions the training traces take and to the states where accepted
training traces end. With only the transitions that *accepted* traces take (``support``), it is
the PDFA that ``edsm`` and ``dfasat`` build (:func:`automata.edsm.pdfa_on_dfa`) on the target's
own DFA; with those of rejected traces as well, up to where they leave the prefixes of the
target's language (``any_trace``), more. Both reject every held-out rejected trace (they accept
part of the target's language); what they miss of the held-out accepted traces are those that
need a transition or a final state no accepted training trace showed (for ``any_trace``: a
transition no training trace took). Where ``support`` is below 99%, ``edsm`` and ``dfasat`` miss
the check even if they find the target's states exactly (the support of their PDFA comes from
the accepted traces); where ``any_trace`` is, so does any learner that finds them and keeps only
the transitions the training traces take and the stops accepted ones make. A learner that finds
other states, or guesses beyond the data, may do better or worse.

**Whether the data single the target out** (:func:`rival`): the solver alone
(:func:`automata.dfasat.consistent_dfas`) asked for the DFAs with at most the target's states
that are consistent with every training trace, up to a number of them, told apart by the part
accepted traces take (what the PDFA is built on). The target is one, so the answer is one DFA
or more, or a budget that ran out; when the solver proves that none is left, the list is all of
them. A DFA found that misses the check is a rival: as small as the target, as consistent with
the data, and wrong on held-out traces. Where one exists, a learner that only keeps to the data
and prefers fewer states (``dfasat``'s Occam choice) is not sure to find the target, whatever
its search; DFAs that all meet the check settle nothing unless the list is complete (one of
them is the target).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pautomac import random_dpfa

from automata import DFA, PDFA


@dataclass(frozen=True)
class LabelledSpec:
    """One target.

    Attributes:
        name: a short label.
        kind: ``dfa`` or ``pdfa`` (module docstring).
        n_states, n_symbols: the target's size.
        sparsity: probability of a transition on a (state, symbol) pair beyond the spanning tree.
        seed: seeds the target, the training set and the test set.
        p_accept: (``dfa``) probability that a state accepts.
        p_stop: (``dfa``) probability that a walk stops in an accepting state.
    """

    name: str
    kind: str
    n_states: int
    n_symbols: int
    sparsity: float
    seed: int
    p_accept: float = 0.5
    p_stop: float = 0.1


def _spanning(n_states: int, n_symbols: int, sparsity: float, rng: np.random.Generator) -> np.ndarray:
    delta = np.full((n_states, n_symbols), -1, dtype=np.int64)
    for q in range(1, n_states):
        while True:
            p = int(rng.integers(q))
            free = np.flatnonzero(delta[p] < 0)
            if free.size:
                delta[p, int(rng.choice(free))] = q
                break
    extra = (delta < 0) & (rng.random(delta.shape) < sparsity)
    delta[extra] = rng.integers(n_states, size=int(extra.sum()))
    return delta


def random_dfa(
    n_states: int, n_symbols: int, sparsity: float, rng: np.random.Generator, p_accept: float = 0.5
) -> DFA:
    """A random DFA (module docstring): ``n_states`` states plus a rejecting sink (the last)."""
    if n_states < 1 or n_symbols < 1 or not 0 <= sparsity <= 1 or not 0 <= p_accept <= 1:
        raise ValueError(f"bad target: {n_states} states, {n_symbols} symbols, sparsity {sparsity}")
    delta = _spanning(n_states, n_symbols, sparsity, rng)
    delta[delta < 0] = n_states  # the sink
    delta = np.vstack([delta, np.full((1, n_symbols), n_states, dtype=np.int64)])
    accepting = np.append(rng.random(n_states) < p_accept, False)
    accepting[int(rng.integers(n_states))] = True
    return DFA(tuple(f"a{i}" for i in range(n_symbols)), delta, accepting, 0)


def walk_pdfa(dfa: DFA, p_stop: float = 0.1) -> PDFA:
    """Random walks on ``dfa`` (module docstring) as a PDFA; its support is ``dfa``'s language."""
    if not 0 < p_stop <= 1:
        raise ValueError(f"p_stop must be in (0, 1], got {p_stop}")
    live = dfa.live()
    if not live[dfa.q0]:
        raise ValueError("the DFA accepts no trace")
    keep = np.flatnonzero(live)
    new = np.full(dfa.n_states, -1, dtype=np.int64)
    new[keep] = np.arange(len(keep))
    K = len(dfa.alphabet)
    P, F = np.zeros((len(keep), K)), np.zeros(len(keep))
    delta = np.full((len(keep), K), -1, dtype=np.int64)
    for i, q in enumerate(keep):
        ok = live[dfa.delta[q]]
        f = (p_stop if ok.any() else 1.0) if dfa.accepting[q] else 0.0
        F[i] = f
        P[i, ok] = (1 - f) / ok.sum() if ok.any() else 0.0
        delta[i, ok] = new[dfa.delta[q, ok]]
    return PDFA(dfa.alphabet, delta, P, F, int(new[dfa.q0]))


def make_target(spec: LabelledSpec, rng: np.random.Generator) -> PDFA:
    """The target's sampler, a PDFA whose support is the target language."""
    if spec.kind == "dfa":
        dfa = random_dfa(spec.n_states, spec.n_symbols, spec.sparsity, rng, spec.p_accept)
        return walk_pdfa(dfa, spec.p_stop)
    if spec.kind == "pdfa":
        return random_dpfa(spec.n_states, spec.n_symbols, spec.sparsity, rng)
    raise ValueError(f"kind must be dfa or pdfa, got {spec.kind!r}")


def accepts(target: PDFA, traces: list[list[str]]) -> np.ndarray:
    """``[n]`` bool: which traces are in the target's language (probability > 0)."""
    return np.isfinite(target.log_prob(traces)) if traces else np.zeros(0, dtype=bool)


def perturb(trace: list[str], alphabet: tuple[str, ...], rng: np.random.Generator) -> list[str]:
    """One uniformly chosen edit of ``trace`` (module docstring); insertion if it is empty."""
    t = list(trace)
    op = int(rng.integers(3)) if t else 1
    x = alphabet[int(rng.integers(len(alphabet)))]
    if op == 0:
        t[int(rng.integers(len(t)))] = x
    elif op == 1:
        t.insert(int(rng.integers(len(t) + 1)), x)
    else:
        del t[int(rng.integers(len(t)))]
    return t


def sample_labelled(
    target: PDFA,
    n_accepted: int,
    n_rejected: int,
    rng: np.random.Generator,
    exclude: frozenset = frozenset(),
    max_len: int = 10_000,
    attempts: int = 50,
) -> tuple[list[list[str]], list[list[str]]]:
    """``n_accepted`` samples of the target and ``n_rejected`` near misses (module docstring),
    none of them in ``exclude`` (a set of tuples), from at most ``attempts`` batches of each;
    :class:`TooFewTraces` if that is not enough."""
    acc: list[list[str]] = []
    for _ in range(attempts):
        if len(acc) >= n_accepted:
            break
        acc += [t for t in target.sample(n_accepted, rng, max_len=max_len) if tuple(t) not in exclude]
    rej: list[list[str]] = []
    for _ in range(attempts):
        if len(rej) >= n_rejected:
            break
        cand = [perturb(t, target.alphabet, rng) for t in target.sample(n_rejected, rng, max_len=max_len)]
        ok = ~accepts(target, cand)
        rej += [t for t, o in zip(cand, ok) if o and tuple(t) not in exclude]
    if len(acc) < n_accepted or len(rej) < n_rejected:
        raise TooFewTraces(f"could not draw {n_accepted} accepted and {n_rejected} rejected traces")
    return acc[:n_accepted], rej[:n_rejected]


class TooFewTraces(ValueError):
    """The target's language, or its near misses, has too few traces for the set asked for."""


@dataclass(frozen=True, eq=False)
class Problem:
    """A target with its labelled training and test traces."""

    spec: LabelledSpec
    target: PDFA
    train_accepted: list[list[str]]
    train_rejected: list[list[str]]
    test_accepted: list[list[str]]
    test_rejected: list[list[str]]

    @property
    def mean_length(self) -> float:
        return float(np.mean([len(t) for t in self.train_accepted]))


def make_problem(
    spec: LabelledSpec, n_train: int = 1000, n_test: int = 1000, capacity: int = 10_000
) -> Problem:
    """The target of ``spec`` with ``n_train`` and ``n_test`` traces of each label (module docstring).

    The target does not depend on ``n_train``: it is the first one drawn from ``spec.seed`` that
    can give ``capacity`` training traces of each label and ``n_test`` held-out ones besides; the
    data are then drawn from a generator of their own (``[spec.seed, 1]``)."""
    if n_train > capacity:
        raise ValueError(f"n_train={n_train} exceeds capacity={capacity}")
    rng = np.random.default_rng(spec.seed)
    for _ in range(100):
        target = make_target(spec, rng)
        try:
            acc, rej = sample_labelled(target, capacity, capacity, rng)
            sample_labelled(target, n_test, n_test, rng, exclude=frozenset(map(tuple, acc + rej)))
        except TooFewTraces:
            continue  # a language too small for held-out traces: the next target
        break
    else:
        raise TooFewTraces(f"{spec.name}: 100 targets in a row had too small a language")
    rng = np.random.default_rng([spec.seed, 1])
    acc, rej = sample_labelled(target, n_train, n_train, rng)
    seen = frozenset(map(tuple, acc + rej))
    tacc, trej = sample_labelled(target, n_test, n_test, rng, exclude=seen)
    return Problem(spec, target, acc, rej, tacc, trej)


def rates(accepts_accepted: np.ndarray, accepts_rejected: np.ndarray) -> dict:
    """The accepted-trace rate, the rejected-trace rate and the BCR (module docstring), from what
    a model accepts among the held-out accepted and the held-out rejected traces."""
    a = float(np.mean(accepts_accepted))
    r = float(np.mean(~np.asarray(accepts_rejected, dtype=bool)))
    return {"accepted_rate": a, "rejected_rate": r, "bcr": (a + r) / 2}


def ceiling(prob: Problem) -> dict:
    """The held-out accepted-trace rate of the target restricted to what the training traces show
    (module docstring, "What the data show"): ``{"support": ..., "any_trace": ...}``."""
    T = prob.target
    index = {a: i for i, a in enumerate(T.alphabet)}
    delta = T.delta  # -1 where P = 0 (PDFA.__post_init__)
    shown = {"support": np.zeros(delta.shape, dtype=bool), "any_trace": np.zeros(delta.shape, dtype=bool)}
    final = np.zeros(len(delta), dtype=bool)
    for traces, accepted in ((prob.train_accepted, True), (prob.train_rejected, False)):
        for t in traces:
            q = T.q0
            for x in t:
                a = index.get(x, -1)
                if a < 0 or delta[q, a] < 0:
                    break  # it left the target's language: nothing further is shown
                shown["any_trace"][q, a] = True
                shown["support"][q, a] |= accepted
                q = delta[q, a]
            else:
                final[q] |= accepted  # an accepted trace ends where the target can stop
    out = {}
    for name, on in shown.items():
        ok = 0
        for t in prob.test_accepted:
            q = T.q0
            for x in t:
                a = index[x]
                if not on[q, a]:
                    break
                q = delta[q, a]
            else:
                ok += bool(final[q])
        out[name] = ok / max(len(prob.test_accepted), 1)
    return out


def rival_pdfas(prob: Problem, conflicts: int = 1_000_000, limit: int = 1) -> tuple[list[PDFA], str]:
    """DFAs with at most the target's states consistent with the training traces (module
    docstring, "Whether the data single the target out"; :func:`automata.dfasat.consistent_dfas`),
    up to ``limit``, each as the PDFA of :func:`automata.edsm.pdfa_on_dfa` (the accepted traces'
    support and frequencies on it, as ``dfasat`` gives). Returns ``(pdfas, status)``, ``status``
    ``complete`` (no other exists), ``limit`` or ``budget`` (a solver call used ``conflicts``
    conflicts)."""
    from automata import build_fpta
    from automata.dfasat import SatConfig, consistent_dfas
    from automata.edsm import pdfa_on_dfa

    fpta = build_fpta(prob.train_accepted, prob.train_rejected)
    parts, status = consistent_dfas(fpta, prob.target.n_states, SatConfig(conflicts=conflicts), limit)
    if status == "complete" and not parts:  # the target itself is consistent with its own traces
        raise RuntimeError(f"{prob.spec.name}: no DFA of the target's size fits its traces")
    return [pdfa_on_dfa(fpta, d, prob.target.alphabet) for d in parts], status


def rival(prob: Problem, conflicts: int = 1_000_000, limit: int = 1) -> dict:
    """:func:`rival_pdfas` scored like the learners: ``{"status", "dfas", "missing_check",
    "vote_accepted_rate", "vote_rejected_rate", "likeliest_states", "likeliest_accepted_rate",
    "likeliest_rejected_rate", "likeliest_margin", "likeliest_run", "states", "accepted_rate",
    "rejected_rate", "bcr", "delta"}``:
    ``dfas`` how many were found, ``missing_check`` how many of them miss the issue's check (< 99%
    of the held-out accepted or rejected traces), the ``vote`` rates those of their majority (a
    trace is accepted when more than half of the DFAs accept it; not a DFA itself), the
    ``likeliest`` ones those of the PDFA that gives the accepted training traces the highest
    likelihood (the first found among equals: a choice a learner could make without held-out
    data), ``likeliest_margin`` its log-likelihood (nats, summed over the accepted training traces)
    above the next one's (None for one DFA), ``likeliest_run`` how many DFAs, from the likeliest
    down, meet the check before the first that misses it (``dfas`` when none misses), and the rest of the first DFA that misses the check, else of the first found (None when none
    was); ``delta`` its transitions as lists (``[q][a]``, symbols in the target's order, -1: none),
    so that it can be checked without the solver."""
    models, status = rival_pdfas(prob, conflicts, limit)
    if not models:
        keys = (
            "vote_accepted_rate",
            "vote_rejected_rate",
            "likeliest_states",
            "likeliest_accepted_rate",
            "likeliest_rejected_rate",
            "likeliest_margin",
            "likeliest_run",
            "states",
            "accepted_rate",
            "rejected_rate",
            "bcr",
        )
        return {"status": status, "dfas": 0, "missing_check": 0} | dict.fromkeys((*keys, "delta"))
    acc = np.array([pdfa_accepts(m, prob.test_accepted) for m in models])
    rej = np.array([pdfa_accepts(m, prob.test_rejected) for m in models])
    scores = [rates(a, r) for a, r in zip(acc, rej, strict=True)]
    missing = [i for i, s in enumerate(scores) if min(s["accepted_rate"], s["rejected_rate"]) < 0.99]
    row = {"status": status, "dfas": len(models), "missing_check": len(missing)}
    vote = rates(acc.mean(0) > 0.5, rej.mean(0) > 0.5)
    row |= {"vote_accepted_rate": vote["accepted_rate"], "vote_rejected_rate": vote["rejected_rate"]}
    ll = np.array([m.log_prob(prob.train_accepted).sum() for m in models])
    ranked = np.argsort(-ll, kind="stable")  # the likeliest first, the first found among equals
    best = int(ranked[0])
    meets = np.array([i not in missing for i in ranked])
    row |= {
        "likeliest_states": models[best].n_states,
        "likeliest_accepted_rate": scores[best]["accepted_rate"],
        "likeliest_rejected_rate": scores[best]["rejected_rate"],
        "likeliest_margin": float(ll[best] - ll[ranked[1]]) if len(models) > 1 else None,
        "likeliest_run": int(len(models) if meets.all() else np.argmin(meets)),
    }
    i = missing[0] if missing else 0
    return row | {"states": models[i].n_states, **scores[i], "delta": models[i].delta.tolist()}


def pdfa_accepts(model: PDFA, traces: list[list[str]]) -> np.ndarray:
    """``[n]`` bool: the traces a learned PDFA gives probability > 0."""
    return np.isfinite(model.log_prob(traces))


def rpni_data(accepted: list[list[str]], rejected: list[list[str]]) -> list:
    """aalpy's RPNI input: ``[(tuple of symbols, label), ...]``."""
    return [(tuple(t), True) for t in accepted] + [(tuple(t), False) for t in rejected]


def dfa_accepts(model, traces: list[list[str]]) -> np.ndarray:
    """``[n]`` bool: the traces an aalpy ``Dfa`` accepts (a missing transition rejects)."""
    out = np.zeros(len(traces), dtype=bool)
    for i, t in enumerate(traces):
        s = model.initial_state
        for x in t:
            s = s.transitions.get(x)
            if s is None:
                break
        out[i] = s is not None and bool(s.is_accepting)
    return out
