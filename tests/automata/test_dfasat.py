"""DFASAT (automata.dfasat): the smallest consistent DFA against brute force, and the fallback to
EDSM (identification from a complete sample and the guarantee on rejected training traces are in
tests/automata/test_edsm.py, for both learners)."""

import itertools
import sys
from pathlib import Path

import numpy as np
import pytest

from automata import Algo, build_fpta, learn_pdfa
from automata.dfasat import (
    SatConfig,
    consistent_dfa,
    consistent_dfas,
    dfasat,
    dfasat_dfa,
    greedy_clique,
    recorded,
)
from automata.edsm import edsm, edsm_dfa
from tests.automata.test_edsm import _target, random_labelled

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))


def consistent_dfa_exists(acc, rej, alphabet, n):
    """Brute force: some DFA of ``n`` states (partial: a missing transition rejects) puts no
    accepted and rejected trace in one state and keeps every accepted trace on its transitions."""
    K = len(alphabet)
    xi = {x: i for i, x in enumerate(alphabet)}
    acc = [[xi[x] for x in t] for t in acc]
    rej = [[xi[x] for x in t] for t in rej]

    def end(delta, t):
        q = 0
        for x in t:
            q = delta[q * K + x]
            if q < 0:
                return -1
        return q

    for delta in itertools.product(range(-1, n), repeat=n * K):
        ends = {end(delta, t) for t in acc}
        if -1 in ends:
            continue
        if not any(end(delta, t) in ends for t in rej):
            return True
    return False


def small_problem(seed):
    """Traces of up to 5 symbols over ``a, b`` labelled by a random 3-state DFA."""
    dfa = _target(seed, n=3, k=2)
    rng = np.random.default_rng(seed)
    words = {tuple(rng.choice(dfa.alphabet, size=int(rng.integers(0, 6)))) for _ in range(30)}
    words = sorted(words)
    acc = [list(w) for w in words if dfa.accepts(list(w))]
    rej = [list(w) for w in words if not dfa.accepts(list(w))]
    return acc, rej


#: One trace of each label at first, one more per round, a clique of the root alone: the
#: counter-example rounds, not the first encoding, must find the answer.
STINGY = SatConfig(start=1, add=1, clique_scan=1)


@pytest.mark.parametrize("config", [None, STINGY], ids=["default", "stingy"])
@pytest.mark.parametrize("seed", range(12))
def test_it_is_the_smallest_consistent_dfa(seed, config):
    """Brute force over every DFA with one state fewer: none is consistent with the traces."""
    acc, rej = small_problem(seed)
    if not acc or not rej:
        pytest.skip("one label only")
    f = build_fpta(acc, rej)
    res = dfasat_dfa(f, config)
    if config is STINGY:
        assert res.delta.shape[0] == dfasat_dfa(f).delta.shape[0]
    assert res.exact
    k = res.delta.shape[0]
    assert len(greedy_clique(f)) <= k <= len(edsm_dfa(f)[1])
    if k > 1:
        assert not consistent_dfa_exists(acc, rej, list(f.alphabet), k - 1)
    A = dfasat(f, config=config)
    assert np.isfinite(A.log_prob(acc)).all() and np.isneginf(A.log_prob(rej)).all()


def test_the_stingy_search_needs_its_rounds():
    """With one trace of each label to start, most of the small problems need counter-example
    rounds (so the test above checks the loop, not just the first encoding)."""
    rounds = []
    for seed in range(12):
        acc, rej = small_problem(seed)
        if acc and rej:
            rounds.append(dfasat_dfa(build_fpta(acc, rej), STINGY).rounds)
    assert sum(r > 1 for r in rounds) >= len(rounds) // 2, rounds


def test_when_edsm_is_already_smallest_it_is_edsm():
    """Accepted ``a``, ``a a``; rejected the empty trace and ``b``: EDSM has two states (the root
    rejects, ``a`` loops in an accepting one) and the solver refutes one state, so the result is
    EDSM's DFA, proved the smallest."""
    f = build_fpta([["a"], ["a", "a"]], [[], ["b"]])
    res = dfasat_dfa(f, SatConfig(clique_scan=1))
    assert len(edsm_dfa(f)[1]) == 2 and res.exact and res.rounds == 1 and res.nodes > 0
    assert np.array_equal(res.delta, edsm_dfa(f)[1])


@pytest.mark.parametrize("seed", range(40))
def test_never_more_states_than_edsm(seed):
    """EDSM's DFA bounds the search, so the PDFA is never larger (its guarantee on the rejected
    training traces is tested with EDSM's, in tests/automata/test_edsm.py)."""
    acc, rej = random_labelled(seed)
    A = learn_pdfa(acc, "dfasat", rejected=rej)
    assert A.n_states <= learn_pdfa(acc, "edsm", rejected=rej).n_states


def test_a_known_target_where_edsm_fails():
    """The study's 10-state, 4-symbol PDFA target (seed 2) from 1,000 traces of each label: EDSM
    misses the issue's check (>= 99% of held-out accepted traces accepted and of rejected ones
    rejected) with more states than the target; the smallest consistent DFA has the target's 10,
    proved, and scores higher. (Whether it meets the check depends on which of several smallest
    DFAs the solver returns: three versions of the solver's encoding returned ones scoring
    0.993 / 0.994, 0.995 / 0.995 and 0.987 / 0.987.)"""
    from labelled import make_problem, pdfa_accepts, rates
    from study_negatives import suite

    p = make_problem({s.name: s for s in suite()}["pdfa-10x4-s2"], n_train=1000)
    scores = {}
    for algo in ("edsm", "dfasat"):
        A = learn_pdfa(p.train_accepted, algo, rejected=p.train_rejected)
        scores[algo] = (A.n_states, rates(pdfa_accepts(A, p.test_accepted), pdfa_accepts(A, p.test_rejected)))
    (ne, re), (ns, rs) = scores["edsm"], scores["dfasat"]
    assert min(re["accepted_rate"], re["rejected_rate"]) < 0.99, re
    assert dfasat_dfa(build_fpta(p.train_accepted, p.train_rejected)).exact
    assert ns == 10 < ne
    assert rs["bcr"] > re["bcr"] + 0.03, (rs, re)


def test_when_the_budget_runs_out_it_is_edsm(caplog):
    """One conflict per call is too few for the 10-state target: EDSM's PDFA, and a warning."""
    from labelled import make_problem
    from study_negatives import suite

    p = make_problem({s.name: s for s in suite()}["pdfa-10x4-s2"], n_train=1000)
    f = build_fpta(p.train_accepted, p.train_rejected)
    with caplog.at_level("WARNING", logger="automata.dfasat"):
        res = dfasat_dfa(f, SatConfig(conflicts=1))
    assert not res.exact and "budget" in caplog.text
    assert np.array_equal(res.delta, edsm_dfa(f)[1])
    a, b = dfasat(f, config=SatConfig(conflicts=1)), edsm(f)
    assert np.array_equal(a.delta, b.delta) and np.array_equal(a.P, b.P) and np.array_equal(a.F, b.F)


def test_learn_pdfa_takes_the_solvers_bounds():
    """``learn_pdfa(..., sat=SatConfig(...))`` reaches dfasat (and ``recorded`` collects its results): one conflict per call on the
    10-state target gives EDSM's PDFA (17 states), the default budget the 10-state DFA; the other
    learners refuse ``sat``."""
    from labelled import make_problem
    from study_negatives import suite

    p = make_problem({s.name: s for s in suite()}["pdfa-10x4-s2"], n_train=1000)
    acc, rej = p.train_accepted, p.train_rejected
    low = learn_pdfa(acc, "dfasat", rejected=rej, sat=SatConfig(conflicts=1))
    e = learn_pdfa(acc, "edsm", rejected=rej)
    assert low.n_states == e.n_states == 17
    assert np.array_equal(low.delta, e.delta) and np.array_equal(low.P, e.P) and np.array_equal(low.F, e.F)
    assert learn_pdfa(acc, "dfasat", rejected=rej, sat=SatConfig(conflicts=20_000)).n_states == 10
    with recorded() as outer:
        with recorded() as inner:
            learn_pdfa(acc, "dfasat", rejected=rej, sat=SatConfig(conflicts=1))
        learn_pdfa(acc, "dfasat", rejected=rej)
        learn_pdfa(acc, "edsm", rejected=rej)  # not recorded: no solver
    assert [r.exact for r in inner] == [False] and [r.exact for r in outer] == [False, True]
    # EDSM's DFA, then the proved one (the 17-state PDFA drops a state no accepted trace reaches)
    assert [len(r.delta) for r in outer] == [18, 10] and outer[0] is inner[0]
    learn_pdfa(acc, "dfasat", rejected=rej, sat=SatConfig(conflicts=1))
    assert len(outer) == 2  # closed blocks record nothing more
    with pytest.raises(ValueError, match=r"sat \(.*\) is for dfasat, not edsm"):
        learn_pdfa(acc, "edsm", rejected=rej, sat=SatConfig())
    with pytest.raises(ValueError, match=r"must be an automata\.dfasat\.SatConfig"):
        learn_pdfa(acc, "dfasat", rejected=rej, sat={"conflicts": 5})


def test_same_data_same_result_and_bad_input():
    acc, rej = random_labelled(5)
    a, b = learn_pdfa(acc, "dfasat", rejected=rej), learn_pdfa(acc, "dfasat", rejected=rej)
    assert np.array_equal(a.delta, b.delta) and np.array_equal(a.P, b.P) and np.array_equal(a.F, b.F)
    with pytest.raises(ValueError, match="dfasat has no parameter"):
        learn_pdfa(acc, Algo.dfasat, eps=0.05, rejected=rej)
    with pytest.raises(ValueError, match=r"SatConfig\.conflicts"):
        SatConfig(conflicts=0)
    with pytest.raises(ValueError, match=r"SatConfig\.conflicts must be at most 9223372036854775807"):
        SatConfig(conflicts=2**63)  # the solver takes a C long


def test_without_rejected_traces_it_learns_one_state_and_says_so(caplog):
    with caplog.at_level("WARNING", logger="automata.learn"):
        A = learn_pdfa([["a", "b"], ["b"], ["a", "a", "b"]], "dfasat")
    assert A.n_states == 1 and "without rejected traces" in caplog.text


def dfa_end(delta, alphabet, t) -> int:
    """The state ``delta`` (``[q, a]``, state 0 initial, symbols in ``alphabet``'s order) ends
    ``t`` in, -1 where a transition is missing."""
    q = 0
    for x in t:
        q = int(delta[q, alphabet.index(x)])
        if q < 0:
            return -1
    return q


def _consistent(acc, rej, alphabet, delta) -> bool:
    """Every accepted trace stays on ``delta``'s transitions, and no rejected trace ends in a
    state where an accepted one does (a missing transition rejects)."""
    ends = {dfa_end(delta, alphabet, t) for t in acc}
    return -1 not in ends and not any(dfa_end(delta, alphabet, t) in ends for t in rej)


@pytest.mark.parametrize("seed", range(12))
def test_consistent_dfa_answers_as_brute_force(seed):
    """For every size up to 3: a DFA exists exactly when brute force finds one, and the DFA
    returned is consistent with the traces and no larger than asked."""
    acc, rej = small_problem(seed)
    if not acc or not rej:
        pytest.skip("one label only")
    f = build_fpta(acc, rej)
    for n in (1, 2, 3):
        ok, delta = consistent_dfa(f, n, STINGY)
        assert ok is consistent_dfa_exists(acc, rej, list(f.alphabet), n), n
        if ok:
            assert delta.shape[0] <= n and _consistent(acc, rej, list(f.alphabet), delta)
        else:
            assert delta is None


def _prefix_classes(delta, alphabet, acc) -> frozenset:
    """The accepted traces' prefixes grouped by the state ``delta`` takes them to: two DFAs
    have the same part that accepted traces take exactly when these are the same."""
    groups: dict[int, set] = {}
    for w in {tuple(t[:i]) for t in acc for i in range(len(t) + 1)}:
        groups.setdefault(dfa_end(delta, alphabet, w), set()).add(w)
    return frozenset(frozenset(g) for g in groups.values())


def test_consistent_dfas_are_every_consistent_dfa():
    """On few traces (so that many DFAs fit), for every size up to 3: the DFAs listed are
    distinct, and they are, up to the part accepted traces take, every DFA brute force finds
    consistent; the list is complete, with the default and the stingy rounds, blocking each
    DFA's renamings of the free colours (the default) or the DFA alone, and the renamings save
    solver calls."""
    import automata.dfasat as D

    calls = {1: 0, D.RENAMINGS: 0}
    solve = D._Encoding.solve
    most = 0
    for seed in range(12):
        dfa = _target(seed, n=3, k=2)
        rng = np.random.default_rng(seed)
        words = sorted({tuple(rng.choice(dfa.alphabet, size=int(rng.integers(0, 5)))) for _ in range(8)})
        acc = [list(w) for w in words if dfa.accepts(list(w))]
        rej = [list(w) for w in words if not dfa.accepts(list(w))]
        if not acc or not rej:
            continue
        f = build_fpta(acc, rej)
        al = list(f.alphabet)
        for n in (1, 2, 3):
            brute = set()
            for d in itertools.product(range(-1, n), repeat=n * len(al)):
                delta = np.asarray(d).reshape(n, len(al))
                if _consistent(acc, rej, al, delta):
                    brute.add(_prefix_classes(delta, al, acc))
            for config, r in itertools.product((None, STINGY), calls):

                def counted(self, budget, r=r):
                    calls[r] += 1
                    return solve(self, budget)

                D._Encoding.solve = counted
                try:
                    parts, status = consistent_dfas(f, n, config, limit=10_000, renamings=r)
                finally:
                    D._Encoding.solve = solve
                got = [_prefix_classes(p, al, acc) for p in parts]
                assert status == "complete" and len(set(got)) == len(got) and set(got) == brute, (seed, n, r)
                assert all(_consistent(acc, rej, al, p) and len(p) <= n for p in parts)
            most = max(most, len(brute))
    assert most >= 5  # some problem admits several DFAs, so the blocking is exercised
    assert calls[D.RENAMINGS] < calls[1], calls


@pytest.mark.slow
def test_renamings_of_three_free_colours_list_the_same_dfas():
    """Beyond the brute force's sizes: on the 5-state target from 100 traces per label, at 7
    states (a clique of 4, so 3 free colours and partial renamings), blocking the renamings lists
    the same 128 DFAs as blocking each DFA alone, in fewer solver calls (about 9 s and 34 s)."""
    from labelled import make_problem
    from study_negatives import suite

    import automata.dfasat as D

    p = make_problem({s.name: s for s in suite()}["dfa-5x2-s0"], n_train=100)
    f = build_fpta(p.train_accepted, p.train_rejected)
    assert len(greedy_clique(f)) == 4
    solve, lists, calls = D._Encoding.solve, {}, {}
    for r in (D.RENAMINGS, 1):
        calls[r] = 0

        def counted(self, budget, r=r):
            calls[r] += 1
            return solve(self, budget)

        D._Encoding.solve = counted
        try:
            parts, status = consistent_dfas(f, 7, limit=10_000, renamings=r)
        finally:
            D._Encoding.solve = solve
        assert status == "complete"
        lists[r] = {q.tobytes() + str(q.shape).encode() for q in parts}
        assert len(lists[r]) == len(parts)
    assert lists[D.RENAMINGS] == lists[1] and len(lists[1]) == 128
    assert calls[D.RENAMINGS] < calls[1], calls


def test_consistent_dfas_limit_budget_and_bad_input():
    """On the 10-state target at 1,000: the first DFA listed is consistent_dfa's (the same
    search), ``limit`` stops the list, one conflict per call runs out."""
    from labelled import make_problem
    from study_negatives import suite

    from automata.dfasat import accepted_part

    p = make_problem({s.name: s for s in suite()}["pdfa-10x4-s2"], n_train=1000)
    f = build_fpta(p.train_accepted, p.train_rejected)
    parts, status = consistent_dfas(f, 10, limit=3)
    assert status == "limit" and len(parts) == 3
    assert np.array_equal(parts[0], accepted_part(f, consistent_dfa(f, 10)[1]))
    assert consistent_dfas(f, 10, SatConfig(conflicts=1)) == ([], "budget")
    assert consistent_dfas(f, len(greedy_clique(f)) - 1) == ([], "complete")
    for kwargs in (
        dict(n_states=0),
        dict(n_states=10, limit=0),
        dict(n_states=10, limit=True),
        dict(n_states=10, renamings=0),
    ):
        with pytest.raises(ValueError, match="must be an int >= 1"):
            consistent_dfas(f, **kwargs)


def test_consistent_dfa_budget_and_bad_input():
    from labelled import make_problem
    from study_negatives import suite

    p = make_problem({s.name: s for s in suite()}["pdfa-10x4-s2"], n_train=1000)
    f = build_fpta(p.train_accepted, p.train_rejected)
    assert consistent_dfa(f, 9, SatConfig(conflicts=1)) == (None, None)
    clique = len(greedy_clique(f))
    assert consistent_dfa(f, clique - 1) == (False, None)  # the clique's nodes need distinct states
    ok, delta = consistent_dfa(f, 10)
    assert ok and _consistent(p.train_accepted, p.train_rejected, list(f.alphabet), delta)
    for bad in (0, True, 2.0):
        with pytest.raises(ValueError, match="n_states"):
            consistent_dfa(f, bad)
    with pytest.raises(ValueError, match=r"SatConfig\.incremental"):
        SatConfig(incremental=1)


@pytest.mark.parametrize("seed", range(12))
def test_one_incremental_solver_per_size_finds_what_new_solvers_find(seed):
    """The rounds on one incremental solver and on a new solver each: the same smallest size,
    proved, from the same counter-example rounds' start."""
    acc, rej = small_problem(seed)
    if not acc or not rej:
        pytest.skip("one label only")
    f = build_fpta(acc, rej)
    import automata.dfasat as D

    made = []

    class Counted(D._Encoding):
        def __init__(self, *args):
            made.append(args[3])  # k
            super().__init__(*args)

    D_Encoding = D._Encoding
    D._Encoding = Counted
    try:
        a = dfasat_dfa(f, STINGY)
        sizes_a, made[:] = list(made), []
        b = dfasat_dfa(f, SatConfig(start=1, add=1, clique_scan=1, incremental=False))
        sizes_b = list(made)
    finally:
        D._Encoding = D_Encoding
    assert a.exact and b.exact and a.delta.shape == b.delta.shape
    # one solver per size tried (consecutive sizes), against one per round
    assert sizes_a == list(range(sizes_a[0], sizes_a[0] + len(sizes_a))) and len(sizes_b) == b.rounds
