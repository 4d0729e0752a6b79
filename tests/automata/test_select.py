"""Model selection: k-fold held-out likelihood on the given traces only."""

import itertools
import math
from collections import Counter

import numpy as np
import pytest

from automata import Algo, SmoothedPDFA, canonical, learn_pdfa, select_eps
from automata import select as select_mod
from automata.select import choose, fold_assignment

from .test_mdi import TRUTH


@pytest.fixture(scope="module")
def train():
    return TRUTH.sample(1500, np.random.default_rng(8))


def test_folds_partition_the_traces():
    f = fold_assignment(103, 5, 0)
    assert set(f) == set(range(5)) and max(Counter(f).values()) - min(Counter(f).values()) <= 1
    assert np.array_equal(f, fold_assignment(103, 5, 0)) and not np.array_equal(f, fold_assignment(103, 5, 1))


def test_scores_exactly_the_given_traces(train, monkeypatch):
    """Every held-out fold is a part of the given traces: over the k folds of one grid
    value, the traces scored are the given ones, each exactly once, and nothing else."""
    scored = []
    real = SmoothedPDFA.log_prob_codes

    def spy(self, codes, offsets):
        scored.append(
            [tuple(self.pdfa.alphabet[c] for c in codes[a:b]) for a, b in itertools.pairwise(offsets)]
        )
        return real(self, codes, offsets)

    monkeypatch.setattr(SmoothedPDFA, "log_prob_codes", spy)
    sel = select_eps(train, grid=(0.05, 0.5), k=4, patience=None, state_factor=None)
    assert sel.status == ("ok", "ok") and len(scored) == 8
    given = Counter(map(tuple, train))
    for g in range(2):
        per_value = Counter()
        for fold in scored[g * 4 : (g + 1) * 4]:
            per_value.update(fold)
        assert per_value == given


def test_reads_only_what_it_is_given():
    """An iterable of traces is read once, in one pass; the selection is that of the list."""

    class OnePass:
        def __init__(self, traces):
            self.traces, self.passes = traces, 0

        def __iter__(self):
            self.passes += 1
            yield from self.traces

    traces = TRUTH.sample(400, 3)
    src = OnePass(traces)
    a = select_eps(src, grid=(0.01, 0.3), k=3)
    assert src.passes == 1
    assert a.to_dict() == select_eps(list(traces), grid=(0.01, 0.3), k=3).to_dict()


def test_deterministic(train):
    a, b = select_eps(train, algo="mdi", seed=3), select_eps(train, algo="mdi", seed=3)
    assert a.to_dict() == b.to_dict() and a.status.count("ok") >= 5


def test_auto_in_learn_pdfa_uses_the_selection(train):
    for algo in (Algo.alergia, Algo.mdi):
        sel = select_eps(train, algo=algo)
        auto = learn_pdfa(train, algo=algo, eps="auto")
        assert auto.to_dict() == learn_pdfa(train, algo=algo, eps=sel.chosen).to_dict()
    assert canonical(learn_pdfa(train, algo="mdi", eps="auto")).n_states == 3


def test_mdi_alpha_is_rescaled_per_fold(train, monkeypatch):
    seen = []
    real = select_mod.learn_fpta

    def spy(fpta, algo, eps, alphabet, max_states=None):
        seen.append((fpta.n_traces, eps))
        return real(fpta, algo, eps, alphabet, max_states)

    monkeypatch.setattr(select_mod, "learn_fpta", spy)
    select_eps(train, grid=(1e-3,), k=5, algo="mdi")
    assert [n for n, _ in seen] == [1200] * 5
    assert all(eps == pytest.approx(1e-3 * 1500 / 1200) for _, eps in seen)


def test_full_scan_and_early_stop(train):
    grid = (1e-6, 0.01, 0.05, 0.3, 0.7, 1.0, 2.0)
    full = select_eps(train, grid=grid, patience=None, state_factor=None)
    assert set(full.status) == {"ok"} and all(math.isfinite(m) for m in full.mean)
    assert full.chosen == choose(grid, full.mean, "alergia")
    early = select_eps(train, grid=grid, patience=1, state_factor=1.0, state_slack=1)
    assert early.status[0] == "ok" and "ok" in early.status and set(early.status) > {"ok"}
    first_stop = min(i for i, s in enumerate(early.status) if s != "ok")
    assert all(s == "skipped" for s in early.status[first_stop + 1 :])
    # What was scored is scored identically.
    for i, s in enumerate(early.status):
        if s == "ok":
            assert early.mean[i] == full.mean[i]
        else:
            assert math.isnan(early.mean[i])


def test_choice_rule():
    # Ties go to the value that merges more: smaller eps for ALERGIA, larger alpha for MDI.
    assert choose((0.5, 0.05, 0.1), (-1.0, -1.0, -2.0), "alergia") == 0.05
    assert choose((1e-4, 1e-3), (-1.0, -1.0), "mdi") == 1e-3
    # NaN (not scored) is never chosen; -inf only when nothing scores better.
    assert choose((0.01, 0.1), (math.nan, -3.0), "alergia") == 0.1
    assert choose((0.01, 0.1), (-math.inf, -3.0), "alergia") == 0.1
    assert choose((0.01, 0.1), (-math.inf, -math.inf), "alergia") == 0.01
    with pytest.raises(ValueError):
        choose((0.01,), (math.nan,), "alergia")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(k=1), "2 <= k"),
        (dict(grid=()), "empty grid"),
        (dict(grid=(3.0,)), r"\(0, 2\]"),
        (dict(patience=0), "patience"),
        (dict(algo="edsm"), "edsm has no parameter to select"),
        (dict(algo="dfasat"), "dfasat has no parameter to select"),
    ],
)
def test_bad_arguments(train, kwargs, match):
    with pytest.raises(ValueError, match=match):
        select_eps(train, **kwargs)


def test_reserved_symbols_are_refused(train):
    with pytest.raises(ValueError, match="reserved"):
        select_eps([*train, ["a", "<stop>"]])
    with pytest.raises(ValueError, match="reserved"):
        learn_pdfa([*train, ["<init>"]], eps="auto")
