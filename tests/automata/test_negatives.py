"""ALERGIA with rejected traces (``alergia-negative``) against a brute-force reference, and its
guarantee: every rejected training trace gets probability 0, every accepted one more than 0."""

import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from automata import Algo, build_fpta, isomorphic, learn_fpta, learn_pdfa
from automata.merging import HOEFFDING, run_red_blue

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))


# --- the reference: the same procedure, written plainly on prefixes --------------------------
def reference(accepted, rejected, eps, same_symbol=True):
    """Red-blue merging of :mod:`automata.merging` with the constraint, written directly:
    nodes are prefixes, every merge is tried on a deep copy of the automaton, and a merge is
    refused when some block holds both the end of an accepted and of a rejected trace. Returns
    ``(red prefixes, counts, targets, stops)`` as :func:`run_red_blue` does."""
    import copy

    acc, rej = Counter(map(tuple, accepted)), Counter(map(tuple, rejected))
    alphabet = sorted({x for t in list(acc) + list(rej) for x in t})
    xi = {x: i for i, x in enumerate(alphabet)}
    count, stop0, neg0, kids0 = Counter(), Counter(), Counter(), {}
    order = list(acc) + list(rej)  # insertion: accepted first, in order of first occurrence

    def node(p):
        kids0.setdefault(p, [])
        return p

    node(())
    for t in order:
        w, r = acc.get(t, 0), rej.get(t, 0)
        count[()] += w
        for j in range(len(t)):
            p, c = t[:j], t[: j + 1]
            if c not in kids0:
                node(c)
                kids0[p].append(c)
            count[c] += w
        stop0[t] += w
        neg0[t] += r
    key = {p: (len(p), tuple(xi[x] for x in p)) for p in kids0}  # canonical id order
    log_term = math.sqrt(0.5 * math.log(2 / eps))

    def compatible(u, v):  # aalpy's test on the original tree; nodes of rejected traces count 0
        n1, n2 = count[u], count[v]
        bound = (math.sqrt(1 / n1) + math.sqrt(1 / n2)) * log_term
        if (stop0[u] or stop0[v]) and abs(stop0[u] / n1 - stop0[v] / n2) > bound:
            return False
        cu = {c[-1]: c for c in kids0[u]}
        cv = {c[-1]: c for c in kids0[v]}
        for x in set(cu) | set(cv):
            a = count[cu[x]] / n1 if x in cu else 0.0
            b = count[cv[x]] / n2 if x in cv else 0.0
            if abs(a - b) > bound:
                return False
            if x in cu and x in cv and count[cu[x]] > 0 and count[cv[x]] > 0 and not compatible(cu[x], cv[x]):
                return False
        return True

    # The automaton: per node an ordered list of [symbol, edge count, child].
    A = {
        "kids": {p: [[c[-1], count[c], c] for c in kids0[p]] for p in kids0},
        "stop": dict(stop0),
        "total": dict(count),
        "rej": dict(neg0),
        "dead": set(),
    }
    red = [()]

    def fold(A, t, c):
        A["stop"][t] = A["stop"].get(t, 0) + A["stop"].get(c, 0)
        A["total"][t] = A["total"].get(t, 0) + A["total"].get(c, 0)
        A["rej"][t] = A["rej"].get(t, 0) + A["rej"].get(c, 0)
        A["dead"].add(c)
        for x, cnt, child in list(A["kids"][c]):
            e = next((e for e in A["kids"][t] if e[0] == x), None)
            if e is None:
                A["kids"][t].append([x, cnt, child])
            elif e[1] == 0 and cnt > 0:  # the child of accepted traces survives
                old = e[2]
                e[1], e[2] = cnt, child
                fold(A, child, old)
            else:
                e[1] += cnt
                fold(A, e[2], child)

    while True:
        blues = [
            e[2]
            for r in red
            for e in A["kids"][r]
            if e[2] not in red and e[2] not in A["dead"] and A["total"].get(e[2], 0) > 0
        ]
        if not blues:
            break
        b = min(blues, key=key.__getitem__)
        # with same_symbol, only red states reached by b's last symbol (never the root)
        group = [r for r in red if r and r[-1] == b[-1]] if same_symbol else red
        cands = sorted(group, key=key.__getitem__)
        for r in cands:
            if not compatible(r, b):
                continue
            B = copy.deepcopy(A)
            for q in red:  # redirect the edge into b (it leaves a red state)
                for e in B["kids"][q]:
                    if e[2] == b:
                        e[2] = r
            fold(B, r, b)
            if not any(B["stop"].get(p, 0) > 0 and B["rej"].get(p, 0) > 0 for p in B["stop"]):
                A = B
                break
        else:
            red.append(b)
    red.sort(key=key.__getitem__)
    index = {p: i for i, p in enumerate(red)}
    K = max(len(alphabet), 1)
    counts = np.zeros((len(red), K), dtype=np.int64)
    targets = np.full((len(red), K), -1, dtype=np.int64)
    for i, p in enumerate(red):
        for x, cnt, child in A["kids"][p]:
            if cnt > 0:
                counts[i, xi[x]] = cnt
                targets[i, xi[x]] = index[child]
    stops = np.array([A["stop"].get(p, 0) for p in red], dtype=np.int64)
    return red, counts, targets, stops


def random_labelled(seed):
    """Random accepted and rejected strings over 1-3 symbols (no string in both sets)."""
    rng = np.random.default_rng(seed)
    syms = ["a", "b", "10"][: int(rng.integers(1, 4))]
    acc = [list(rng.choice(syms, size=int(rng.integers(0, 6)))) for _ in range(int(rng.integers(1, 60)))]
    rej = [list(rng.choice(syms, size=int(rng.integers(0, 7)))) for _ in range(int(rng.integers(1, 60)))]
    seen = set(map(tuple, acc))
    rej = [r for r in rej if tuple(r) not in seen]
    return acc, rej or [[*acc[0], syms[0], syms[0], syms[0], syms[0], syms[0], syms[0]]]


@pytest.mark.parametrize("seed", range(60))
def test_same_automaton_as_the_reference(seed):
    acc, rej = random_labelled(seed)
    eps = [1e-4, 0.05, 0.5, 2.0][seed % 4]
    same_symbol = seed % 3 != 0
    f = build_fpta(acc, rej)
    red, counts, targets, stops = run_red_blue(f, HOEFFDING, eps, same_symbol)
    ref_red, ref_counts, ref_targets, ref_stops = reference(acc, rej, eps, same_symbol)
    assert [tuple(f.prefix(n)) for n in red] == ref_red
    assert np.array_equal(counts, ref_counts)
    assert np.array_equal(targets, ref_targets)
    assert np.array_equal(stops, ref_stops)


@pytest.mark.parametrize("seed", range(60))
def test_rejected_training_traces_get_probability_zero(seed):
    acc, rej = random_labelled(seed)
    eps = [1e-4, 0.05, 0.5, 2.0][seed % 4]
    A = learn_pdfa(acc, Algo.alergia_negative, eps=eps, rejected=rej)
    assert np.isneginf(A.log_prob(rej)).all()
    assert np.isfinite(A.log_prob(acc)).all()
    # the counts are ALERGIA's: the accepted traces' frequencies (total mass 1 per state)
    assert np.allclose(A.P.sum(axis=1) + A.F, 1)


def test_rejected_traces_change_the_merges():
    """ALERGIA alone merges ``a^n`` into a loop that accepts every length; the rejected ``aaa``
    refuses the merges that would accept it."""
    acc = [["a"] * n for n in (1, 2, 4, 5, 6)] * 20
    plain = learn_pdfa(acc, "alergia")
    assert plain.prob(["a"] * 3) > 0
    A = learn_pdfa(acc, "alergia-negative", rejected=[["a"] * 3])
    assert A.prob(["a"] * 3) == 0
    assert all(A.prob(t) > 0 for t in acc)
    assert A.n_states > plain.n_states


@pytest.mark.parametrize("seed", range(8))
def test_without_rejected_traces_it_is_alergia(seed):
    acc, _ = random_labelled(seed)
    for eps in (0.05, 0.5):
        assert isomorphic(learn_pdfa(acc, "alergia-negative", eps=eps), learn_pdfa(acc, "alergia", eps=eps))
        assert isomorphic(
            learn_pdfa(acc, "alergia-negative", eps=eps, rejected=[]), learn_pdfa(acc, "alergia", eps=eps)
        )


def test_rejected_only_symbols_are_known_and_forbidden():
    """``lava`` occurs in rejected traces only: it is in the alphabet with probability 0 (so
    smoothing of unseen labels leaves it alone), unlike a label no trace shows."""
    acc = [["empty"] * 3 + ["atGoal"]] * 10
    rej = [["empty", "lava"], ["empty"] * 5]
    A = learn_pdfa(acc, "alergia-negative", rejected=rej)
    assert A.alphabet == ("atGoal", "empty", "lava")
    assert (A.P[:, A.symbol_index["lava"]] == 0).all()
    S = A.with_unseen(["empty", "atGoal", "lava", "a"], 0.01)
    assert S.prob(["empty", "a", "empty", "empty", "atGoal"]) > 0
    assert S.prob(["empty", "lava", "empty", "empty", "atGoal"]) == 0


def test_same_data_same_result():
    acc, rej = random_labelled(5)
    a = learn_pdfa(acc, "alergia-negative", rejected=rej)
    b = learn_pdfa(list(acc), "alergia-negative", rejected=list(rej))
    assert a.to_dict() == b.to_dict()


def test_bad_input():
    with pytest.raises(ValueError, match="labelled both accepted and rejected"):
        learn_pdfa([["a"], ["b"]], "alergia-negative", rejected=[["b"]])
    with pytest.raises(ValueError, match="use alergia-negative"):
        learn_pdfa([["a"]], "alergia", rejected=[["b"]])
    with pytest.raises(ValueError, match="use alergia-negative"):
        learn_pdfa([["a"]], "mdi", rejected=[["b"]])
    with pytest.raises(ValueError, match="holds 1 rejected"):
        learn_fpta(build_fpta([["a"]], [["b"]]), "alergia")
    with pytest.raises(ValueError, match="no traces"):
        learn_pdfa([], "alergia-negative", rejected=[["b"]])
    with pytest.raises(ValueError, match="outside the given alphabet"):
        learn_pdfa([["a"]], "alergia-negative", alphabet=["a"], rejected=[["b"]])


def test_the_prefix_tree_counts_rejected_ends():
    f = build_fpta([["a", "b"], ["a"]], [["a", "c"], ["a", "c"], ["d"]])
    prefixes = [tuple(f.prefix(n)) for n in range(f.n_nodes)]
    at = dict(zip(prefixes, range(f.n_nodes)))
    assert f.n_traces == 2 and f.n_rejected == 3
    assert f.count[at[("a", "c")]] == 0 and f.rejected[at[("a", "c")]] == 2
    assert f.count[at[("d",)]] == 0 and f.rejected[at[("d",)]] == 1
    assert f.count[at[("a",)]] == 2 and f.stops[at[("a",)]] == 1 and f.rejected[at[("a",)]] == 0
    assert build_fpta([["a"]]).rejected is None and build_fpta([["a"]], []).rejected is None


# --- known targets (issue 19, item 5; bench/labelled.py, bench/study_negatives.py) ----------------
def test_walk_pdfa_support_is_the_dfa_language():
    """The sampler of a random DFA target gives probability > 0 exactly to the DFA's language
    (every string of up to 6 symbols)."""
    import itertools

    from labelled import random_dfa, walk_pdfa

    for seed in range(5):
        dfa = random_dfa(6, 2, 0.5, np.random.default_rng(seed))
        walk = walk_pdfa(dfa, p_stop=0.2)
        words = [list(w) for n in range(7) for w in itertools.product(dfa.alphabet, repeat=n)]
        assert [dfa.accepts(w) for w in words] == list(np.isfinite(walk.log_prob(words)))


def test_labelled_problem_is_labelled_by_the_target():
    from labelled import LabelledSpec, accepts, make_problem

    p = make_problem(LabelledSpec("t", "dfa", 8, 3, 0.5, seed=3), n_train=300, n_test=200, capacity=300)
    assert accepts(p.target, p.train_accepted).all() and accepts(p.target, p.test_accepted).all()
    assert not accepts(p.target, p.train_rejected).any() and not accepts(p.target, p.test_rejected).any()
    train = set(map(tuple, p.train_accepted + p.train_rejected))
    assert not train & set(map(tuple, p.test_accepted + p.test_rejected))
    q = make_problem(LabelledSpec("t", "dfa", 8, 3, 0.5, seed=3), n_train=300, n_test=200, capacity=300)
    assert q.train_rejected == p.train_rejected  # same seed, same data


def test_known_target_held_out_rates():
    """The study's 10-state, 3-symbol DFA target (seed 0) from 1,000 traces of each label: the
    issue's check (>= 99% of held-out accepted traces accepted, >= 99% of held-out rejected ones
    rejected) holds, where ALERGIA on the accepted traces alone rejects few near misses."""
    from labelled import dfa_accepts, make_problem, pdfa_accepts, rates, rpni_data
    from study_negatives import suite

    spec = suite(seeds=(0,))[1]
    assert (spec.kind, spec.n_states, spec.n_symbols) == ("dfa", 10, 3)
    p = make_problem(spec, n_train=1000)
    A = learn_pdfa(p.train_accepted, "alergia-negative", rejected=p.train_rejected)
    r = rates(pdfa_accepts(A, p.test_accepted), pdfa_accepts(A, p.test_rejected))
    assert r["accepted_rate"] >= 0.99 and r["rejected_rate"] >= 0.99, r
    assert not pdfa_accepts(A, p.train_rejected).any()
    B = learn_pdfa(p.train_accepted, "alergia")
    assert rates(pdfa_accepts(B, p.test_accepted), pdfa_accepts(B, p.test_rejected))["rejected_rate"] < 0.5
    # aalpy's RPNI on the same data, the DFA it returns read as it is (the study reports it beside)
    from aalpy.learning_algs import run_RPNI

    R = run_RPNI(rpni_data(p.train_accepted, p.train_rejected), "dfa", print_info=False)
    assert dfa_accepts(R, p.train_accepted).all() and not dfa_accepts(R, p.train_rejected).any()


def test_ceiling_by_hand():
    """What the training traces show (labelled.ceiling) on a two-state target, ``a* b`` with the
    empty trace too: an accepted ``b`` shows one transition and one final state; a rejected ``a``
    shows the ``a`` loop as well, and a rejected ``b a`` nothing more than ``b`` (it leaves the
    language at its ``a``). The empty trace ends in a final state no training trace ended in."""
    from labelled import LabelledSpec, Problem, ceiling

    from automata import PDFA

    ab = ("a", "b")
    start0 = PDFA(ab, np.array([[0, 1], [-1, -1]]), np.array([[0.4, 0.4], [0, 0]]), np.array([0.2, 1.0]), 0)
    start1 = PDFA(ab, np.array([[-1, -1], [1, 0]]), np.array([[0, 0], [0.4, 0.4]]), np.array([1.0, 0.2]), 1)
    spec = LabelledSpec("hand", "pdfa", 2, 2, 0.5, seed=0)
    test = [["b"], ["a", "b"], ["a", "a", "b"], []]
    for target in (start0, start1):  # the same target, its initial state numbered 0 or 1
        p = Problem(spec, target, [["b"]], [["b", "a"]], test, [])
        assert ceiling(p) == {"support": 0.25, "any_trace": 0.25}
        p = Problem(spec, target, [["b"]], [["b", "a"], ["a"]], test, [])
        assert ceiling(p) == {"support": 0.25, "any_trace": 0.75}
        p = Problem(spec, target, [["b"], []], [["a"]], test, [])
        assert ceiling(p) == {"support": 0.5, "any_trace": 1.0}


def test_ceiling_support_is_edsm_pdfa_on_the_target():
    """The ``support`` ceiling is the held-out accepted-trace rate of the PDFA that edsm and
    dfasat build (automata.edsm.pdfa_on_dfa) on the target's own DFA, from the prefix tree of the
    training traces: an independent construction. That PDFA rejects every held-out rejected
    trace, and the ``any_trace`` ceiling is at least the ``support`` one."""
    from labelled import LabelledSpec, ceiling, make_problem, pdfa_accepts

    from automata.edsm import pdfa_on_dfa

    seen = []
    for seed, (kind, n, k) in enumerate([("dfa", 8, 3), ("pdfa", 12, 4), ("pdfa", 20, 5)]):
        p = make_problem(LabelledSpec("t", kind, n, k, 0.4, seed=seed), n_train=60, n_test=300, capacity=300)
        T = p.target
        f = build_fpta(p.train_accepted, p.train_rejected)
        order = [T.q0] + [q for q in range(T.n_states) if q != T.q0]  # pdfa_on_dfa starts in state 0
        perm = np.full(T.n_states + 1, -1)
        perm[order] = np.arange(T.n_states)
        delta = perm[T.delta[order]][:, [T.alphabet.index(a) for a in f.alphabet]]
        model = pdfa_on_dfa(f, delta)
        c = ceiling(p)
        assert c["support"] == pytest.approx(pdfa_accepts(model, p.test_accepted).mean())
        assert not pdfa_accepts(model, p.test_rejected).any()
        assert c["support"] <= c["any_trace"] <= 1
        seen.append(c["support"])
    assert min(seen) < 1  # so that the comparison above is not only of ones


def test_rivals_are_consistent_and_no_larger_than_the_target():
    """labelled.rival_pdfas: DFAs with at most the target's states that give every accepted
    training trace probability > 0 and every rejected one 0 (on generated problems of both kinds),
    and rival's row: the counts, the first DFA that misses the check (else the first), and the
    status when a solver call runs out of conflicts."""
    from labelled import LabelledSpec, make_problem, pdfa_accepts, rates, rival, rival_pdfas

    for seed, (kind, n, k) in enumerate([("dfa", 8, 3), ("pdfa", 10, 4)]):
        p = make_problem(LabelledSpec("t", kind, n, k, 0.4, seed=seed), n_train=200, n_test=100, capacity=300)
        models, status = rival_pdfas(p, limit=50)
        assert models and status in ("complete", "limit")
        for model in models:
            assert model.n_states <= p.target.n_states
            assert (
                pdfa_accepts(model, p.train_accepted).all()
                and not pdfa_accepts(model, p.train_rejected).any()
            )
        scores = [rates(pdfa_accepts(m, p.test_accepted), pdfa_accepts(m, p.test_rejected)) for m in models]
        miss = [i for i, s in enumerate(scores) if min(s["accepted_rate"], s["rejected_rate"]) < 0.99]
        r = rival(p, limit=50)
        assert (r["status"], r["dfas"], r["missing_check"]) == (status, len(models), len(miss))
        votes = np.mean([pdfa_accepts(m, p.test_accepted) for m in models], axis=0)
        assert r["vote_accepted_rate"] == np.mean(votes > 0.5)
        ll = [m.log_prob(p.train_accepted).sum() for m in models]
        likeliest = next(i for i, v in enumerate(ll) if v == max(ll))
        ranked = sorted(range(len(ll)), key=lambda i: -ll[i])
        assert r["likeliest_margin"] == (ll[ranked[0]] - ll[ranked[1]] if len(ll) > 1 else None)
        run = next((j for j, i in enumerate(ranked) if i in miss), len(ranked))
        assert r["likeliest_run"] == run
        assert r["likeliest_states"] == models[likeliest].n_states
        assert r["likeliest_accepted_rate"] == scores[likeliest]["accepted_rate"]
        assert r["likeliest_rejected_rate"] == scores[likeliest]["rejected_rate"]
        shown = models[miss[0] if miss else 0]
        assert r["states"] == shown.n_states and r["delta"] == shown.delta.tolist()
        assert r["accepted_rate"] == pdfa_accepts(shown, p.test_accepted).mean()
        assert rival(p)["dfas"] == 1 and np.array_equal(rival_pdfas(p)[0][0].delta, models[0].delta)
    p = make_problem(LabelledSpec("t", "dfa", 20, 4, 0.5, seed=0), n_train=300, n_test=100, capacity=300)
    assert rival(p, conflicts=1) == {
        "status": "budget",
        "dfas": 0,
        "missing_check": 0,
        "vote_accepted_rate": None,
        "vote_rejected_rate": None,
        "likeliest_states": None,
        "likeliest_accepted_rate": None,
        "likeliest_rejected_rate": None,
        "likeliest_margin": None,
        "likeliest_run": None,
        "states": None,
        "accepted_rate": None,
        "rejected_rate": None,
        "bcr": None,
        "delta": None,
    }


def test_the_readme_rivals_fit_the_traces_and_miss_the_check():
    """The rivals the README cites (bench/rivals.json, found by study_negatives.py --rivals),
    checked without the solver: each DFA has at most its target's states, takes every accepted
    training trace to a state where accepted traces end and no rejected one there, and accepts
    and rejects the held-out traces at the stored rates, below the issue's 99%."""
    import json

    from labelled import make_problem
    from study_negatives import suite

    from tests.automata.test_dfasat import dfa_end

    specs = {s.name: s for s in suite()}
    stored = json.loads((Path(__file__).resolve().parents[2] / "bench" / "rivals.json").read_text())
    assert {r["target"] for r in stored} == {"dfa-20x4-s2", "pdfa-20x5-s1", "pdfa-10x4-s2"}
    for r in stored:
        p = make_problem(specs[r["target"]], n_train=r["n_train"])
        delta = np.asarray(r["delta"])

        def end(t, delta=delta, alphabet=r["alphabet"]):
            return dfa_end(delta, alphabet, t)

        final = {end(t) for t in p.train_accepted}
        assert -1 not in final and delta.shape[0] <= p.target.n_states
        assert not any(end(t) in final for t in p.train_rejected)
        acc = np.mean([end(t) in final for t in p.test_accepted])
        rej = np.mean([end(t) not in final for t in p.test_rejected])
        assert (acc, rej) == (r["accepted_rate"], r["rejected_rate"]) and min(acc, rej) < 0.99
