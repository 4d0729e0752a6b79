"""Model selection on training data only: a learner's parameter by k-fold held-out likelihood.

:func:`select_eps` splits the given traces into ``k`` folds (a seeded random
permutation, fold sizes differing by at most one), learns a PDFA on ``k - 1``
folds for grid values, and scores the remaining fold by its mean held-out
log-likelihood per symbol (natural log, the end of each trace counted as one
symbol, so ``exp(-score)`` is the perplexity). An unsmoothed PDFA gives ``-inf``
to any trace outside its support, which would rule out every value that
generalises at all, so folds are scored with
:class:`~automata.smoothing.SmoothedPDFA` (default
:class:`~automata.smoothing.Smoothing`). The PDFA finally learned on all traces
with the chosen value is not smoothed. Nothing but the traces given is read: the
held-out folds are parts of them.

**The scan.** Grid values are tried from the one that merges most (the smallest
``eps`` for ALERGIA, the largest ``alpha`` for MDI) to the one that merges
least, because models grow, and learning slows down, in that direction. The scan
stops early (later values are reported as ``skipped``) when

* ``patience`` values in a row score below the best so far (ties do not count), or
* a model on some fold would have more than ``state_factor`` times the states of
  the largest model of the best value so far (plus ``state_slack``); the
  learner stops as soon as it exceeds that (``capped``).

By default only the state cap applies; ``patience=None, state_factor=None``
scores every value.

**Choice.** The value with the highest mean over folds. Ties (means equal to
within ``1e-12`` relative) go to the value that merges more: the simpler model.
A fold score of ``-inf`` (only possible with a background that gives some
outcome probability 0) makes that value's mean ``-inf``; such a value is chosen
only if no value scores better.

**MDI's alpha** is a divergence per training trace, and the log-likelihood a
correct merge loses does not grow with the sample, so the right alpha falls as
``1 / N`` for ``N`` traces. Each grid value is the alpha for all ``N`` traces
given; on a fold of ``N'`` training traces it is applied as ``alpha * N / N'``.
The default MDI grid is ``c / N`` for ``c`` in :data:`MDI_NATS_GRID` (nats per
state removed).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from itertools import chain

import numpy as np

from automata.fpta import fpta_from_codes, sorted_alphabet
from automata.learn import PARAMETERLESS, Algo, check_eps, curve_algo, learn_fpta, learn_pdfa
from automata.merging import TooManyStates
from automata.smoothing import SmoothedPDFA, Smoothing

#: Default ALERGIA grid. Its bound grows like ``sqrt(log(2 / eps))``, so the grid is
#: geometric towards 0.
ALERGIA_GRID = (1e-9, 1e-6, 1e-4, 1e-3, 0.01, 0.03, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0, 1.4, 2.0)
#: Default MDI grid, as ``alpha * N`` (nats of log-likelihood per state removed).
MDI_NATS_GRID = (32.0, 22.6, 16.0, 11.3, 8.0, 5.66, 4.0, 2.83, 2.0, 1.41, 1.0, 0.71, 0.5)


def default_grid(algo: Algo | str, n_traces: int) -> tuple[float, ...]:
    """:data:`ALERGIA_GRID`, or for MDI ``c / n_traces`` over :data:`MDI_NATS_GRID`."""
    if Algo(algo) is Algo.mdi:
        return tuple(c / n_traces for c in MDI_NATS_GRID)
    return ALERGIA_GRID


def merges_more_first(algo: Algo | str, grid: Sequence[float]) -> list[int]:
    """Indices of ``grid`` from the value that merges most to the one that merges least."""
    if Algo(algo) is Algo.mdi:
        return sorted(range(len(grid)), key=lambda i: -grid[i])
    return sorted(range(len(grid)), key=lambda i: grid[i])


@dataclass(frozen=True)
class Selection:
    """The result of :func:`select_eps` (rules in the module docstring).

    Attributes:
        algo: the learner.
        grid: the candidate values, as given.
        status: ``[len(grid)]`` ``"ok"`` (scored), ``"capped"`` (a model exceeded the
            state cap) or ``"skipped"`` (not tried: the scan had stopped).
        mean: ``[len(grid)]`` mean over folds of the held-out log-likelihood per
            symbol (nats); NaN unless ``ok``.
        se: ``[len(grid)]`` its standard error (sample standard deviation over folds / sqrt(k)).
        fold_scores: ``[len(grid)][k]`` the score of every fold (NaN unless ``ok``).
        n_states: ``[len(grid)][k]`` states learned on each training split (0 unless ``ok``).
        chosen: the selected value.
        k: the number of folds.
        seed: the seed of the fold assignment.
        n_traces: the number of traces given.
        smoothing: how folds were scored.
    """

    algo: Algo
    grid: tuple[float, ...]
    status: tuple[str, ...]
    mean: tuple[float, ...]
    se: tuple[float, ...]
    fold_scores: tuple[tuple[float, ...], ...]
    n_states: tuple[tuple[int, ...], ...]
    chosen: float
    k: int
    seed: int
    n_traces: int
    smoothing: Smoothing = field(default_factory=Smoothing)

    #: How the value is chosen (also in the module docstring and in :meth:`to_dict`).
    RULE = (
        "highest mean held-out log-likelihood per symbol over the folds; ties (equal within 1e-12 "
        "relative) go to the value that merges more (smaller eps for ALERGIA, larger alpha for MDI); "
        "values not scored (capped or skipped) are never chosen; a mean of -inf is chosen only if "
        "no value scores better"
    )

    @property
    def perplexity(self) -> tuple[float, ...]:
        """Held-out perplexity per grid value, ``exp(-mean)`` (NaN where not scored)."""
        return tuple(math.exp(-m) if not math.isnan(m) else math.nan for m in self.mean)

    def to_dict(self) -> dict:
        def num(x):
            return None if math.isnan(x) else x

        return {
            "algo": self.algo.value,
            "grid": list(self.grid),
            "status": list(self.status),
            "mean_loglik_per_symbol": [num(m) for m in self.mean],
            "se": [num(x) for x in self.se],
            "perplexity": [num(p) for p in self.perplexity],
            "n_states": [list(r) for r in self.n_states],
            "chosen": self.chosen,
            "rule": self.RULE,
            "k": self.k,
            "seed": self.seed,
            "n_traces": self.n_traces,
            "smoothing": {
                "weight": self.smoothing.weight,
                "kind": self.smoothing.kind.value,
                "floor": self.smoothing.floor,
            },
        }


def fold_assignment(n: int, k: int, seed: int) -> np.ndarray:
    """``[n]`` fold of each trace, ``0 .. k-1``: a seeded permutation cut into near-equal parts."""
    folds = np.empty(n, dtype=np.int64)
    folds[np.random.default_rng(seed).permutation(n)] = np.arange(n) % k
    return folds


def choose(grid: Sequence[float], mean: Sequence[float], algo: Algo | str) -> float:
    """The rule of the module docstring; NaN means were not scored and are never chosen."""
    order = merges_more_first(algo, grid)
    scored = [i for i in order if not math.isnan(mean[i])]
    if not scored:
        raise ValueError("no grid value was scored")
    best = max(mean[i] for i in scored)
    if best == -math.inf:
        return grid[scored[0]]
    tol = 1e-12 * max(abs(best), 1.0)
    return grid[next(i for i in scored if mean[i] >= best - tol)]


def select_eps(
    traces: Iterable[Sequence[str]],
    grid: Sequence[float] | None = None,
    k: int = 5,
    seed: int = 0,
    algo: Algo | str = Algo.alergia,
    smoothing: Smoothing | None = None,
    patience: int | None = None,
    state_factor: float | None = 4.0,
    state_slack: int = 50,
) -> Selection:
    """Choose a learner's parameter by ``k``-fold held-out log-likelihood (module docstring).

    Args:
        traces: the training traces; nothing else is read.
        grid: candidate values (default :func:`default_grid`).
        k: folds, ``2 <= k <= len(traces)``.
        seed: seeds the fold assignment (same seed, same result).
        algo: the learner (:class:`~automata.learn.Algo`); native learners build
            one prefix tree per fold for the whole grid. For ``alergia-negative``,
            ``edsm-hoeffding`` and ``edsm-search``, whose ``eps`` is ALERGIA's and which :func:`learn_pdfa` gives
            ALERGIA's choice with ``eps="auto"``, it is ALERGIA's curve
            (:func:`~automata.learn.curve_algo`; the result's ``algo`` says ``alergia``).
        smoothing: how held-out folds are scored (default :class:`~automata.smoothing.Smoothing`).
        patience: stop after this many values in a row below the best (None, the
            default: never; ALERGIA's curve is not unimodal on small samples).
        state_factor, state_slack: stop at a value whose model would exceed
            ``state_factor * (states of the best value) + state_slack`` states on a
            fold (None: never). Only native learners can stop a run early; others
            are checked after learning.
    """
    from automata import kernels

    algo = Algo(algo)
    if algo in PARAMETERLESS:
        raise ValueError(f"{algo.value} has no parameter to select")
    algo = curve_algo(algo)
    smoothing = smoothing or Smoothing()
    traces = [t if isinstance(t, list) else list(t) for t in traces]
    n = len(traces)
    if not 2 <= k <= n:
        raise ValueError(f"k-fold selection needs 2 <= k <= number of traces ({n}), got k={k}")
    if patience is not None and patience < 1:
        raise ValueError(f"patience must be >= 1 or None, got {patience}")
    grid = tuple(check_eps(algo, v) for v in (default_grid(algo, n) if grid is None else grid))
    if not grid:
        raise ValueError("empty grid")
    alphabet = sorted_alphabet(chain.from_iterable(traces))
    codes, offsets = _encode_each(traces, alphabet)
    lens = np.diff(offsets)
    folds = fold_assignment(n, k, seed)
    native = algo in (Algo.alergia, Algo.mdi)
    splits = []
    for f in range(k):
        train_idx = np.flatnonzero(folds != f)
        held_idx = np.flatnonzero(folds == f)
        held = kernels.gather(codes, offsets, held_idx)
        n_sym = int(lens[held_idx].sum()) + len(held_idx)
        if native:
            tc, to = kernels.gather(codes, offsets, train_idx)
            train = fpta_from_codes(alphabet, tc, to, np.ones(len(train_idx), dtype=np.int64))
        else:
            train = [traces[i] for i in train_idx]
        # MDI's alpha is per trace: keep alpha * (number of training traces) fixed.
        scale = n / len(train_idx) if algo is Algo.mdi else 1.0
        splits.append((train, held, n_sym, scale))

    G = len(grid)
    status = ["skipped"] * G
    scores = np.full((G, k), math.nan)
    n_states = np.zeros((G, k), dtype=np.int64)
    best, best_states, below = -math.inf, 0, 0
    for g in merges_more_first(algo, grid):
        cap = None
        if state_factor is not None and best > -math.inf:
            cap = int(state_factor * best_states) + state_slack
        status[g] = "ok"
        for f, (train, held, n_sym, scale) in enumerate(splits):
            v = grid[g] * scale
            try:
                if native:
                    A = learn_fpta(train, algo, v, alphabet, max_states=cap)
                else:
                    A = learn_pdfa(train, algo, v, alphabet)
                    if cap is not None and A.n_states > cap:
                        raise TooManyStates(f"more than {cap} states")
            except TooManyStates:
                status[g] = "capped"
                break
            scores[g, f] = SmoothedPDFA(A, smoothing).log_prob_codes(*held).sum() / n_sym
            n_states[g, f] = A.n_states
        if status[g] == "capped":
            scores[g] = math.nan
            n_states[g] = 0
            break
        m = float(scores[g].mean())
        if m > best:
            best, best_states, below = m, int(n_states[g].max()), 0
        elif m < best:  # a tie (the same model, typically) is not a decline
            below += 1
            if patience is not None and below >= patience:
                break
    mean = scores.mean(axis=1)
    with np.errstate(invalid="ignore"):
        se = scores.std(axis=1, ddof=1) / math.sqrt(k)
    se = np.where(np.isfinite(mean), se, math.nan)
    chosen = choose(grid, mean.tolist(), algo)
    return Selection(
        algo=algo,
        grid=grid,
        status=tuple(status),
        mean=tuple(float(m) for m in mean),
        se=tuple(float(x) for x in se),
        fold_scores=tuple(tuple(float(x) for x in row) for row in scores),
        n_states=tuple(tuple(int(x) for x in row) for row in n_states),
        chosen=chosen,
        k=k,
        seed=seed,
        n_traces=n,
        smoothing=smoothing,
    )


def _encode_each(traces: list[list[str]], alphabet: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Per-trace codes (not deduplicated): ``codes[offsets[i]:offsets[i + 1]]`` is trace ``i``."""
    idx = {s: i for i, s in enumerate(alphabet)}
    lens = np.fromiter(map(len, traces), dtype=np.int64, count=len(traces))
    offsets = np.zeros(len(traces) + 1, dtype=np.int64)
    np.cumsum(lens, out=offsets[1:])
    codes = np.fromiter(
        map(idx.__getitem__, chain.from_iterable(traces)), dtype=np.int64, count=int(offsets[-1])
    )
    return codes, offsets
