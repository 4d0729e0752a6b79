"""EDSM (automata.edsm): the compiled kernel against a plain reference, identification of known
DFAs from a complete sample, and the guarantee on rejected training traces."""

import copy
import itertools
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from automata import Algo, SearchConfig, build_fpta, learn_pdfa
from automata.edsm import edsm_dfa, edsm_run, run_tree

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))


def reference(accepted, rejected, eps=None, choices=(), stats=None, sinks=False, lr=None):
    """Blue-fringe EDSM written plainly (nodes are prefixes; every candidate merge is made on a
    deep copy): returns ``(red prefixes in the order they turned red, delta as {(i, x): j})``, or
    None when a decision ``t`` has at most ``choices[t]`` consistent merges.

    ``choices[t]``: merge decision ``t`` makes the ``choices[t]``-th best consistent merge (by
    score, highest first; ties in the scan's order) instead of the best (automata.edsm_search).
    ``stats``, a dict: gets ``"merges"``, the run's merge decisions.

    With ``eps``, ``edsm-hoeffding``: every state also holds the accepted traces that arrive
    (``n``), end (``f``) and take each symbol (``e``), added up as states fold; a folded pair
    whose counts are both above 0 must pass ALERGIA's Hoeffding test, and adds the smaller
    count to the score.

    ``sinks``: a state that no accepted trace reaches (its ``n``, added up as states fold, is 0)
    is never a blue state, and the DFA has no transition to it.

    ``lr``, a level: ``edsm-lr``: the pair's counts pass the likelihood-ratio test instead
    (``2 * sum c log(c / E) <= chi2.isf(lr, d)`` over the outcomes either side has, ``d`` their
    number less one), and the score takes off, for each symbol one side took and the other did
    not, the other's count times the first's frequency of it."""
    acc, rej = set(map(tuple, accepted)), set(map(tuple, rejected))
    mult = Counter(map(tuple, accepted))
    arrive, end, take = Counter(), Counter(), Counter()
    for t, k in mult.items():
        end[t] += k
        for j in range(len(t) + 1):
            arrive[t[:j]] += k
        for j in range(len(t)):
            take[t[:j], t[j]] += k
    bound = None if eps is None else math.sqrt(0.5 * math.log(2 / eps))
    if lr is not None:
        from scipy.stats import chi2
    alphabet = sorted({x for t in acc | rej for x in t})
    xi = {x: i for i, x in enumerate(alphabet)}
    kids, label = {(): {}}, {}
    for t in list(acc) + list(rej):
        for j in range(len(t)):
            kids.setdefault(t[: j + 1], {})
            kids[t[:j]][t[j]] = t[: j + 1]
    for t in acc:
        label[t] = 1
    for t in rej:
        label.setdefault(t, 2)
    key = {p: (len(p), tuple(xi[x] for x in p)) for p in kids}

    def merge(A, r, b, p, x):
        """Fold ``b`` (``p``'s ``x``-child) into ``r`` in ``A``; the score, or None on a conflict."""
        kd, lab, cn = A
        kd[p][x] = r
        stack, score = [(r, b)], 0
        while stack:
            q, n = stack.pop()
            n1, n2 = cn["n"][q], cn["n"][n]
            pairs = [(cn["f"][q], cn["f"][n])] + [(cn["e"][q, y], cn["e"][n, y]) for y in alphabet]
            if lr is not None and n1 > 0 and n2 > 0:
                seen = [(f1, f2) for f1, f2 in pairs if f1 + f2 > 0]
                g = 0.0
                for f1, f2 in seen:  # observed against expected under one distribution
                    for f, m in ((f1, n1), (f2, n2)):
                        if f > 0:
                            g += f * math.log(f / (m * (f1 + f2) / (n1 + n2)))
                if len(seen) > 1 and 2 * g > chi2.isf(lr, len(seen) - 1):
                    return None
                for f1, f2 in pairs[1:]:
                    if f1 > 0 and f2 == 0:
                        score -= n2 * f1 / n1
                    elif f2 > 0 and f1 == 0:
                        score -= n1 * f2 / n2
                score += min(n1, n2)
            elif bound is not None and n1 > 0 and n2 > 0:
                tol = bound * (1 / math.sqrt(n1) + 1 / math.sqrt(n2))
                if any(abs(f1 / n1 - f2 / n2) > tol for f1, f2 in pairs):
                    return None
                score += min(n1, n2)
            cn["n"][q] += n2
            cn["f"][q] += cn["f"][n]
            for y in alphabet:
                cn["e"][q, y] += cn["e"][n, y]
            if n in lab:
                if q not in lab:
                    lab[q] = lab[n]
                elif lab[q] != lab[n]:
                    return None
                else:
                    score += 1
            for y in alphabet:  # in symbol order, as the kernel
                if y not in kd[n]:
                    continue
                c = kd[n][y]
                if y in kd[q]:
                    stack.append((kd[q][y], c))
                else:
                    kd[q][y] = c
        return score

    A = (kids, label, {"n": arrive, "f": end, "e": take})
    red, decision = [()], 0
    while True:
        blues = []
        for r in red:
            for y in alphabet:
                c = A[0][r].get(y)
                sink = sinks and c is not None and A[2]["n"][c] == 0
                if c is not None and c not in red and c not in [b for b, _, _ in blues] and not sink:
                    blues.append((c, r, y))
        if not blues:
            break
        blues.sort(key=lambda t: key[t[0]])
        candidates, promoted = [], False
        for b, p, y in blues:
            scores = [merge(copy.deepcopy(A), r, b, p, y) for r in red]
            if all(s is None for s in scores):
                red.append(b)
                promoted = True
                break
            candidates += [(s, r, b, p, y) for r, s in zip(red, scores) if s is not None]
        if not promoted:
            rank = choices[decision] if decision < len(choices) else 0
            if rank >= len(candidates):
                return None
            # sorted() is stable: equal scores keep the scan's order
            _, r, b, p, y = sorted(candidates, key=lambda c: -c[0])[rank]
            decision += 1
            merge(A, r, b, p, y)
    index = {q: i for i, q in enumerate(red)}
    delta = {(i, xi[y]): index[c] for i, q in enumerate(red) for y, c in A[0][q].items() if c in index}
    if stats is not None:
        stats["merges"] = decision
    return red, delta


def random_labelled(seed):
    rng = np.random.default_rng(seed)
    syms = ["a", "b", "c"][: int(rng.integers(1, 4))]
    acc = [list(rng.choice(syms, size=int(rng.integers(0, 6)))) for _ in range(int(rng.integers(1, 40)))]
    rej = [list(rng.choice(syms, size=int(rng.integers(0, 7)))) for _ in range(int(rng.integers(1, 40)))]
    seen = set(map(tuple, acc))
    rej = [r for r in rej if tuple(r) not in seen]
    return acc, rej or [[*acc[0], syms[0], syms[0], syms[0], syms[0], syms[0], syms[0]]]


@pytest.mark.parametrize(
    ("seed", "eps"),
    [(s, e) for e in (None, 0.05) for s in range(40)] + [(s, e) for e in (0.5, 2.0) for s in range(10)],
)
def test_kernel_is_the_reference(seed, eps):
    """Plain EDSM (eps None) and edsm-hoeffding (eps 0.05 on as many seeds; 0.5, and 2, where
    the frequencies must be equal, on fewer)."""
    acc, rej = random_labelled(seed)
    f = build_fpta(acc, rej)
    red, delta = edsm_dfa(f, eps)
    _same_as_reference(f, red, delta, reference(acc, rej, eps))


@pytest.mark.parametrize(("seed", "eps"), [(s, e) for e in (None, 0.05) for s in range(40)])
def test_kernel_with_sinks_is_the_reference(seed, eps):
    """With rejecting sinks (automata.edsm_search), plain EDSM keeps which states accepted
    traces reach through its folds, edsm-hoeffding has it in its counts: both as the reference."""
    acc, rej = random_labelled(seed)
    f = build_fpta(acc, rej)
    red, delta, valid, _ = edsm_run(f, eps, sinks=True)
    assert valid
    _same_as_reference(f, red, delta, reference(acc, rej, eps, sinks=True))
    # no red state is one that no accepted trace reaches, and every accepted trace stays on
    state = run_tree(f, delta)
    assert (state[f.count > 0] >= 0).all()
    assert set(state[f.count > 0].tolist()) == set(range(len(red)))


@pytest.mark.parametrize(
    ("seed", "lr", "sinks"), [(s, a, k) for a in (0.001, 0.3) for k in (False, True) for s in range(12)]
)
def test_kernel_lr_is_the_reference(seed, lr, sinks):
    """edsm-lr (the likelihood-ratio test, and the score's penalty for transitions one side
    lacks), with and without rejecting sinks, at the default level and at one that refuses more."""
    acc, rej = random_labelled(seed)
    f = build_fpta(acc, rej)
    red, delta, valid, _ = edsm_run(f, None, sinks=sinks, lr=lr)
    assert valid
    _same_as_reference(f, red, delta, reference(acc, rej, sinks=sinks, lr=lr))


def test_lr_refuses_what_hoeffding_lets_through():
    """The case edsm-lr is for: 20 traces through one state never take the symbol that 300
    through the other take a third of the time. The Hoeffding test (eps 0.05) lets the merge
    through; the likelihood-ratio test refuses it, so the two states stay apart."""
    acc = [["a", "x"]] * 100 + [["a", "y"]] * 100 + [["a", "z"]] * 100 + [["b", "x"]] * 10 + [["b", "y"]] * 10
    f = build_fpta(acc, [[], ["a"], ["b"]])
    after = slice(f.first_child[0], f.first_child[0] + f.n_children[0])  # the nodes "a" and "b"
    states = {}
    for name, eps, lr in (("hoeffding", 0.05, None), ("lr", None, 0.001)):
        delta = edsm_run(f, eps, lr=lr)[1]
        states[name] = run_tree(f, delta)[after].tolist()
    assert states == {"hoeffding": [1, 1], "lr": [1, 2]}
    # with 15 traces each through "b" x and y, the Hoeffding test refuses it too
    acc15 = acc[:300] + [["b", "x"]] * 15 + [["b", "y"]] * 15
    assert run_tree(f15 := build_fpta(acc15, [[], ["a"], ["b"]]), edsm_run(f15, 0.05)[1])[after].tolist() == [
        1,
        2,
    ]
    with pytest.raises(ValueError, match="not both"):
        edsm_run(f, 0.05, lr=0.001)
    with pytest.raises(ValueError, match="level"):
        edsm_run(f, None, lr=1.5)


def _same_as_reference(f, red, delta, ref):
    ref_red, ref_delta = ref
    assert [tuple(f.prefix(int(n))) for n in red] == ref_red
    got = {
        (i, x): int(delta[i, x])
        for i in range(delta.shape[0])
        for x in range(delta.shape[1])
        if delta[i, x] >= 0
    }
    assert got == ref_delta


@pytest.mark.parametrize("algo", ["edsm", "edsm-hoeffding", "edsm-search", "edsm-search+sinks", "dfasat"])
@pytest.mark.parametrize("seed", range(40))
def test_rejected_training_traces_get_probability_zero(seed, algo):
    acc, rej = random_labelled(seed)
    search = SearchConfig(sinks=True) if algo.endswith("+sinks") else None
    A = learn_pdfa(acc, algo.removesuffix("+sinks"), rejected=rej, search=search)
    assert np.isneginf(A.log_prob(rej)).all()
    assert np.isfinite(A.log_prob(acc)).all()


def _target(seed, n=5, k=2):
    from labelled import random_dfa

    return random_dfa(n, k, 0.5, np.random.default_rng(seed))


@pytest.mark.parametrize("algo", ["edsm", "dfasat"])
@pytest.mark.parametrize("seed", range(8))
def test_a_complete_sample_identifies_the_target(seed, algo):
    """Every string of up to 7 symbols, labelled by a random 5-state DFA: the learned PDFA's
    support is the target's language on every string of up to 10 symbols (brute force); for EDSM
    and for the smallest consistent DFA (tests/automata/test_dfasat.py)."""
    dfa = _target(seed)
    words = [list(w) for n in range(8) for w in itertools.product(dfa.alphabet, repeat=n)]
    acc = [w for w in words if dfa.accepts(w)]
    rej = [w for w in words if not dfa.accepts(w)]
    A = learn_pdfa(acc, algo, rejected=rej)
    test = [list(w) for n in range(11) for w in itertools.product(dfa.alphabet, repeat=n)]
    assert list(np.isfinite(A.log_prob(test))) == [dfa.accepts(w) for w in test]


def test_known_targets_where_first_consistent_merging_fails():
    """The study's 10-state, 4-symbol DFA target (seed 0) and 20-state one (seed 1) from 1,000
    traces of each label: the issue's check (>= 99% of held-out accepted traces accepted, >= 99%
    of held-out rejected ones rejected) holds with EDSM, where alergia-negative misses it."""
    from labelled import make_problem, pdfa_accepts, rates
    from study_negatives import suite

    specs = {s.name: s for s in suite()}
    for name in ("dfa-10x4-s0", "dfa-20x4-s1"):
        p = make_problem(specs[name], n_train=1000)
        E = learn_pdfa(p.train_accepted, "edsm", rejected=p.train_rejected)
        r = rates(pdfa_accepts(E, p.test_accepted), pdfa_accepts(E, p.test_rejected))
        assert r["accepted_rate"] >= 0.99 and r["rejected_rate"] >= 0.99, (name, r)
        N = learn_pdfa(p.train_accepted, "alergia-negative", rejected=p.train_rejected)
        rn = rates(pdfa_accepts(N, p.test_accepted), pdfa_accepts(N, p.test_rejected))
        assert min(rn["accepted_rate"], rn["rejected_rate"]) < 0.99, (name, rn)


def test_hoeffding_evidence_meets_the_check_where_edsm_misses_it():
    """The study's 20-state DFA target (seed 0) and 10-state PDFA target (seed 2) from 1,000
    traces of each label: edsm misses the issue's check, edsm-hoeffding (eps 0.05) meets it, with
    every rejected training trace at probability 0."""
    from labelled import make_problem, pdfa_accepts, rates
    from study_negatives import suite

    specs = {s.name: s for s in suite()}
    for name in ("dfa-20x4-s0", "pdfa-10x4-s2"):
        p = make_problem(specs[name], n_train=1000)
        got = {}
        for algo in ("edsm", "edsm-hoeffding"):
            A = learn_pdfa(p.train_accepted, algo, rejected=p.train_rejected)
            r = rates(pdfa_accepts(A, p.test_accepted), pdfa_accepts(A, p.test_rejected))
            got[algo] = r["accepted_rate"] >= 0.99 and r["rejected_rate"] >= 0.99
            assert not pdfa_accepts(A, p.train_rejected).any()
        assert got == {"edsm": False, "edsm-hoeffding": True}, name


def test_hoeffding_refuses_merges_of_different_frequencies():
    """Without rejected traces plain EDSM merges everything into one state; edsm-hoeffding keeps
    the root, where 90 of 100 accepted traces take ``a``, apart from its ``a``-child, where 90
    of the 90 stop: the two stop rates differ far beyond the Hoeffding bound."""
    acc = [["a"]] * 90 + [["b"]] * 10
    assert learn_pdfa(acc, "edsm").n_states == 1
    A = learn_pdfa(acc, "edsm-hoeffding", eps=0.05)
    assert A.n_states == 2  # the root, and the state where a or b leads and every trace stops
    assert A.prob(["a"]) == pytest.approx(0.9) and A.prob(["a", "a"]) == 0


def test_probabilities_are_the_accepted_frequencies():
    """``a`` 3 times and ``a a`` once accepted, ``b`` and ``a b`` rejected: merging ``a`` into the
    root has the most evidence (``a a`` with ``a``, ``a b`` with ``b``), then ``b`` cannot merge
    with the accepting root and turns red; only rejected traces take ``b``, so the PDFA is one
    state looping on ``a``: 5 emissions of ``a`` and 4 stops, ``P(a) = 5/9``, ``F = 4/9``."""
    A = learn_pdfa([["a"]] * 3 + [["a", "a"]], "edsm", rejected=[["b"], ["a", "b"]])
    assert A.n_states == 1 and A.alphabet == ("a", "b")
    assert A.P[0] == pytest.approx([5 / 9, 0.0]) and A.F[0] == pytest.approx(4 / 9)
    assert A.delta[0, 0] == 0 and A.delta[0, 1] == -1
    red, delta = edsm_dfa(build_fpta([["a"]] * 3 + [["a", "a"]], [["b"], ["a", "b"]]))
    assert len(red) == 2 and delta[0, 0] == 0 and delta[0, 1] == 1  # the DFA keeps the rejecting state


def test_same_data_same_result_and_bad_input():
    acc, rej = random_labelled(3)
    a, b = learn_pdfa(acc, "edsm", rejected=rej), learn_pdfa(acc, "edsm", rejected=rej)
    assert np.array_equal(a.delta, b.delta) and np.array_equal(a.P, b.P) and np.array_equal(a.F, b.F)
    with pytest.raises(ValueError, match="no parameter"):
        learn_pdfa(acc, Algo.edsm, eps=0.05, rejected=rej)
    h = [learn_pdfa(acc, "edsm-hoeffding", eps=0.3, rejected=rej) for _ in range(2)]
    assert np.array_equal(h[0].delta, h[1].delta) and np.array_equal(h[0].P, h[1].P)
    for bad in (0, 2.5, -1):
        with pytest.raises(ValueError, match=r"\(0, 2\]"):
            learn_pdfa(acc, "edsm-hoeffding", eps=bad, rejected=rej)
    with pytest.raises(ValueError, match="both accepted and rejected"):
        learn_pdfa([["a"]], "edsm", rejected=[["a"]])


def test_without_rejected_traces_it_learns_one_state_and_says_so(caplog):
    with caplog.at_level("WARNING", logger="automata.learn"):
        A = learn_pdfa([["a", "b"], ["b"], ["a", "a", "b"]], "edsm")
    assert A.n_states == 1 and "without rejected traces" in caplog.text
    assert np.isfinite(A.log_prob([["b", "a", "b", "b"]]))
