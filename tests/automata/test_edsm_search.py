"""edsm-search (automata.edsm_search): the kernel's merge choices against the plain reference, the
search's descent checked on its neighbours, the guarantee on rejected traces, and a known target
where EDSM's greedy merges miss the issue's check and the search meets it."""

import sys
from pathlib import Path

import numpy as np
import pytest

from automata import SearchConfig, build_fpta, learn_pdfa
from automata.edsm import edsm_dfa, edsm_run, pdfa_on_dfa
from automata.edsm_search import edsm_search_dfa, live_states, recorded
from tests.automata.test_edsm import random_labelled, reference

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))


def _as_dict(delta):
    return {
        (i, x): int(delta[i, x])
        for i in range(delta.shape[0])
        for x in range(delta.shape[1])
        if delta[i, x] >= 0
    }


@pytest.mark.parametrize("sinks", [False, True])
@pytest.mark.parametrize(
    ("seed", "eps", "lr"),
    [(s, e, None) for e in (None, 0.05) for s in range(30)]
    + [(s, None, a) for a in (0.001, 0.3) for s in range(10)],
)
def test_kernel_choices_are_the_reference(seed, eps, lr, sinks):
    """Random choice sequences (ranks 0 to 3, one to four decisions): the compiled kernel's run
    is the plain reference's, with as many merge decisions, and both say when a rank has no
    merge; with and without rejecting sinks, for plain EDSM, edsm-hoeffding and edsm-lr (whose
    float scores, below 0 too, rank the candidates)."""
    acc, rej = random_labelled(seed)
    f = build_fpta(acc, rej)
    rng = np.random.default_rng(1000 + seed)
    for _ in range(4):
        choices = [int(c) for c in rng.integers(0, 4, size=int(rng.integers(1, 5)))]
        red, delta, valid, merges = edsm_run(f, eps, choices, sinks, lr)
        stats = {}
        ref = reference(acc, rej, eps, choices, stats, sinks, lr)
        assert valid is (ref is not None), choices
        if valid:
            ref_red, ref_delta = ref
            assert [tuple(f.prefix(int(n))) for n in red] == ref_red, choices
            assert _as_dict(delta) == ref_delta, choices
            assert merges == stats["merges"], choices


@pytest.mark.parametrize("eps", [None, 0.05])
def test_rank_zero_is_edsm(eps):
    acc, rej = random_labelled(7)
    f = build_fpta(acc, rej)
    _, d = edsm_dfa(f, eps)
    n = edsm_run(f, eps)[3]
    # ranks beyond the run's last decision are not used
    for choices in ((), (0,), (0, 0, 0, 0, 0, 0), (0,) * n + (1,)):
        _, d2, valid, _ = edsm_run(f, eps, choices)
        assert valid and np.array_equal(d, d2)
    with pytest.raises(ValueError, match="ranks"):
        edsm_run(f, eps, (0, -1))
    with pytest.raises(ValueError, match="sinks must be True or False"):
        edsm_run(f, eps, (), "no")


@pytest.mark.parametrize(("sinks", "lr"), [(False, False), (True, False), (False, True), (True, True)])
@pytest.mark.parametrize("seed", range(12))
def test_the_search_descends_to_a_dfa_no_neighbour_improves(seed, sinks, lr):
    """Small bounds (width 3, depth 4): the result is its choices' run, it has at most EDSM's
    states (those accepted traces reach: its PDFA's), it is consistent with every trace, and when
    the budget did not run out no neighbour of its choices (every rank 1..2 at every decision
    0..3, EDSM's own after) is smaller. With ``sinks`` every run is one with rejecting sinks,
    with ``lr`` edsm-lr's (at automata.edsm.LR_ALPHA, the 0.05 given is not used)."""
    from automata.edsm import LR_ALPHA

    acc, rej = random_labelled(seed)
    f = build_fpta(acc, rej)
    cfg = SearchConfig(width=3, depth=4, runs=10_000, sinks=sinks, lr=lr)
    r = edsm_search_dfa(f, 0.05, cfg)
    eps, alpha = (None, LR_ALPHA) if lr else (0.05, None)
    greedy = edsm_run(f, eps, sinks=sinks, lr=alpha)[1]
    assert r.greedy_states == live_states(f, greedy) == pdfa_on_dfa(f, greedy).n_states
    assert r.states == live_states(f, r.delta) == pdfa_on_dfa(f, r.delta).n_states <= r.greedy_states
    _, again, valid, _ = edsm_run(f, eps, r.choices, sinks, alpha)
    assert valid and np.array_equal(again, r.delta)
    assert not r.exhausted
    for t in range(cfg.depth):
        for a in range(1, cfg.width):
            choices = (*r.choices[:t], *(0,) * (t - len(r.choices)), a)
            _, d, ok, _ = edsm_run(f, eps, choices, sinks, alpha)
            assert not ok or live_states(f, d) >= r.states, choices
    A = pdfa_on_dfa(f, r.delta)
    assert np.isneginf(A.log_prob(rej)).all() and np.isfinite(A.log_prob(acc)).all()


def test_the_budget_bounds_the_runs_and_one_run_is_edsm_hoeffding():
    acc, rej = random_labelled(3)
    f = build_fpta(acc, rej)
    for budget in (1, 2, 5):
        r = edsm_search_dfa(f, 0.05, SearchConfig(runs=budget))
        assert r.runs <= budget
    one = learn_pdfa(acc, "edsm-search", rejected=rej, search=SearchConfig(runs=1))
    h = learn_pdfa(acc, "edsm-hoeffding", rejected=rej)
    assert np.array_equal(one.delta, h.delta) and np.array_equal(one.P, h.P) and np.array_equal(one.F, h.F)
    r = edsm_search_dfa(f, 0.05, SearchConfig(runs=1))
    assert r.exhausted and r.runs == 1 and r.choices == ()


def test_no_run_is_made_twice():
    """Neighbours at decisions the current run does not make, and the current sequence itself,
    are the current run: the search does not spend its budget on them (it ran 81 runs on a
    one-state result). Nothing is smaller than one state: no search then."""
    acc = [["a", "b"], ["b"], ["a", "a", "b"]]
    f = build_fpta(acc, [["a"], ["b", "a"]])
    r = edsm_search_dfa(f, 0.05, SearchConfig(runs=1000))
    merges = edsm_run(f, 0.05)[3]
    assert 1 <= r.runs <= 1 + merges * 2 and not r.exhausted
    one = edsm_search_dfa(build_fpta(acc), 0.05, SearchConfig(runs=1000))
    assert one.states == 1 and one.runs == 1


def test_same_data_same_result_and_bad_input():
    acc, rej = random_labelled(5)
    a, b = (learn_pdfa(acc, "edsm-search", rejected=rej) for _ in range(2))
    assert np.array_equal(a.delta, b.delta) and np.array_equal(a.P, b.P) and np.array_equal(a.F, b.F)
    for bad in (
        {"width": 1},
        {"depth": 0},
        {"runs": 0},
        {"runs": True},
        {"runs": 2.0},
        {"runs": 10**10},
        {"sinks": 1},
        {"sinks": "yes"},
        {"lr": 1},
    ):
        with pytest.raises(ValueError, match="SearchConfig"):
            SearchConfig(**bad)
    with pytest.raises(ValueError, match="for edsm-search, not edsm-hoeffding"):
        learn_pdfa(acc, "edsm-hoeffding", rejected=rej, search=SearchConfig())
    with pytest.raises(ValueError, match="SearchConfig"):
        learn_pdfa(acc, "edsm-search", rejected=rej, search={"runs": 3})
    for bad in (0, 2.5):
        with pytest.raises(ValueError, match=r"\(0, 2\]"):
            learn_pdfa(acc, "edsm-search", eps=bad, rejected=rej)
        # the library's search ignores eps with lr, but still refuses one that is no level
        with pytest.raises(ValueError, match=r"\(0, 2\]"):
            edsm_search_dfa(build_fpta(acc, rej), bad, SearchConfig(lr=True))


def test_lr_takes_no_eps():
    """SearchConfig(lr=True): learn_pdfa refuses an eps (a number, or auto, which would choose a
    level the runs never use), as the CLI refuses --eps with --lr; without one it learns what the
    search with any eps learns (edsm_search_dfa ignores it)."""
    acc, rej = random_labelled(0)
    lr = SearchConfig(lr=True)
    for eps in (0.05, "auto"):
        with pytest.raises(ValueError, match=r"search\.lr replaces"):
            learn_pdfa(acc, "edsm-search", eps=eps, rejected=rej, search=lr)
    f = build_fpta(acc, rej)
    A = learn_pdfa(acc, "edsm-search", rejected=rej, search=lr)
    for eps in (None, 0.05, 2.0):
        assert np.array_equal(edsm_search_dfa(f, eps, lr).delta, edsm_search_dfa(f, None, lr).delta)
    assert A.n_states == live_states(f, edsm_search_dfa(f, None, lr).delta)


def test_recorded_collects_each_search():
    acc, rej = random_labelled(2)
    with recorded() as outer:
        learn_pdfa(acc, "edsm-search", rejected=rej)
        with recorded() as inner:
            learn_pdfa(acc, "edsm-search", rejected=rej, search=SearchConfig(runs=1))
    assert len(outer) == 2 and len(inner) == 1 and inner[0] is outer[1] and inner[0].runs == 1


@pytest.mark.slow
def test_the_search_meets_the_check_where_edsm_hoeffding_misses_it():
    """The study's 20-state DFA target (seed 2) from 1,000 traces of each label: edsm-hoeffding's
    greedy merges give more states than the target's and miss the issue's check; the search
    finds a smaller DFA that meets it, with every rejected training trace at probability 0; so
    does the search with rejecting sinks."""
    from labelled import make_problem, pdfa_accepts, rates
    from study_negatives import suite

    p = make_problem({s.name: s for s in suite()}["dfa-20x4-s2"], n_train=1000)
    met, states = {}, {}
    for algo, search in (
        ("edsm-hoeffding", None),
        ("edsm-search", None),
        ("edsm-search", SearchConfig(sinks=True)),
    ):
        A = learn_pdfa(p.train_accepted, algo, rejected=p.train_rejected, search=search)
        r = rates(pdfa_accepts(A, p.test_accepted), pdfa_accepts(A, p.test_rejected))
        key = algo + ("+sinks" if search else "")
        met[key] = r["accepted_rate"] >= 0.99 and r["rejected_rate"] >= 0.99
        states[key] = A.n_states
        assert not pdfa_accepts(A, p.train_rejected).any()
    assert met == {"edsm-hoeffding": False, "edsm-search": True, "edsm-search+sinks": True}
    assert states["edsm-search"] < states["edsm-hoeffding"]
    assert states["edsm-search+sinks"] < states["edsm-hoeffding"]


@pytest.mark.slow
def test_lr_runs_meet_the_check_where_the_hoeffding_runs_miss_it():
    """The study's 20-state PDFA target pdfa-20x5-s1 from 1,000 traces of each label, where the
    traces show enough (README) and EDSM's merge order is what fails: the search with sinks misses
    the issue's check with edsm-hoeffding's runs and meets it with edsm-lr's, with every rejected
    training trace at probability 0."""
    from labelled import make_problem, pdfa_accepts, rates
    from study_negatives import suite

    p = make_problem({s.name: s for s in suite()}["pdfa-20x5-s1"], n_train=1000)
    met = {}
    for lr in (False, True):
        A = learn_pdfa(
            p.train_accepted, "edsm-search", rejected=p.train_rejected, search=SearchConfig(sinks=True, lr=lr)
        )
        r = rates(pdfa_accepts(A, p.test_accepted), pdfa_accepts(A, p.test_rejected))
        met[lr] = r["accepted_rate"] >= 0.99 and r["rejected_rate"] >= 0.99
        assert not pdfa_accepts(A, p.train_rejected).any()
    assert met == {False: False, True: True}


@pytest.mark.parametrize("sinks", [False, True])
def test_the_merge_oracle_replays_as_choices_and_its_states_are_the_targets(sinks):
    """bench/merge_oracle.py on the study's dfa-10x4-s2 (1,000 traces per label), where
    edsm-hoeffding's own merges go wrong: the oracle's ranks, replayed as edsm_run's
    choices, give its DFA (oracle_run raises otherwise); when it made no wrong merge, every state
    of its DFA holds the nodes of one target state only (run_tree, against the target itself);
    and its DFA meets the check, where edsm-hoeffding's own (without sinks) does not. With sinks,
    edsm-hoeffding's own merges are all right there: the oracle is its run."""
    from labelled import make_problem, pdfa_accepts, rates
    from merge_oracle import node_states, oracle_run
    from study_negatives import suite

    from automata.edsm import run_tree

    p = make_problem({s.name: s for s in suite()}["dfa-10x4-s2"], n_train=1000)
    f = build_fpta(p.train_accepted, p.train_rejected)
    T = node_states(f, p.target)
    delta, ranks, right, _ = oracle_run(f, T, 0.05, sinks)
    assert right.all()
    # without sinks EDSM's best-scored merge is a wrong one at some decisions; with sinks never
    assert (ranks > 0).any() != sinks
    state = run_tree(f, delta)
    on = (state >= 0) & (f.count > 0)
    for q in np.unique(state[on]):
        assert np.unique(T[on & (state == q)]).size == 1
    A = pdfa_on_dfa(f, delta)
    r = rates(pdfa_accepts(A, p.test_accepted), pdfa_accepts(A, p.test_rejected))
    assert r["accepted_rate"] >= 0.99 and r["rejected_rate"] >= 0.99
    if not sinks:  # edsm-hoeffding's own merges miss it there (with sinks they meet it)
        own = pdfa_on_dfa(f, edsm_run(f, 0.05)[1])
        r_own = rates(pdfa_accepts(own, p.test_accepted), pdfa_accepts(own, p.test_rejected))
        assert r_own["accepted_rate"] < 0.99 or r_own["rejected_rate"] < 0.99
