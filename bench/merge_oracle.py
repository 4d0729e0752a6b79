"""EDSM told which merges are right: how far the learners' merge order is from the target's.

On a known target (:mod:`labelled`) every node of the prefix tree lies in one state of the target
(the state its prefix reaches; its minimal DFA's, so that two states with one language count as
one), or in the target's sink when the prefix leaves the target's transitions. A merge of a blue
node into a red one is *right* when both lie in the same state. This script runs
``edsm-hoeffding`` (:func:`automata.kernels.edsm`, the same folds) with one change: at each merge
decision it makes the highest-scored right merge among the consistent ones, and EDSM's own only
when none is right. It reports the DFA that run ends with, scored as the study scores the
learners (:mod:`study_negatives`), and the *rank* of each merge it made among the consistent ones
(0: EDSM's own; the order of :func:`automata.edsm.edsm_run`'s ``choices``, so the ranks replayed
as choices give the same DFA, which :func:`oracle_run` checks).

The oracle's DFA tells the data and the learner's constraints apart from its merge order: if it
meets the issue's check, the traces, the labels' consistency and ALERGIA's Hoeffding test allow
a DFA that does, and what the learner lacks is the order; the ranks say how far its search
(:mod:`automata.edsm_search`: ranks 1 and 2 at the first 40 decisions) is from it.

Run: ``.venv/bin/python bench/merge_oracle.py dfa-50x8-s0 dfa-50x8-s1 dfa-50x8-s2`` (``--n-train``,
default 1000; ``--sinks`` for rejecting sinks; ``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))

from automata.kernels import _edsm_blues, _edsm_delta, _edsm_fold_h, _edsm_setup


def target_classes(target) -> np.ndarray:
    """``[n]``: the class of each of the target PDFA's states under language equivalence (Moore's
    refinement on its support: a state accepts where it may stop, a transition is one of
    probability > 0)."""
    delta = np.where(target.P > 0, target.delta, -1)
    cls = (target.F > 0).astype(np.int64)
    while True:
        succ = np.where(delta >= 0, cls[np.maximum(delta, 0)], -1)
        _, new = np.unique(np.column_stack([cls, succ]), axis=0, return_inverse=True)
        new = new.reshape(-1)
        if np.unique(new).size == np.unique(cls).size:
            return new
        cls = new


def node_states(fpta, target) -> np.ndarray:
    """``[M]``: each tree node's target class (:func:`target_classes`), -1 in the target's sink."""
    from automata.edsm import run_tree

    delta = np.where(target.P > 0, target.delta, -1)
    state = run_tree(fpta, delta)
    cls = target_classes(target)
    return np.where(state >= 0, cls[np.maximum(state, 0)], -1)


@njit(cache=True)
def _oracle(first_child, n_children, sym, stops, neg, K, count, log_term, sinks, T):
    """``edsm-hoeffding`` (``automata.kernels.edsm`` with ``log_term >= 0``) whose merge at each
    decision is the highest-scored consistent one between nodes of one target class ``T`` (EDSM's
    own when there is none); returns ``(red, delta, ranks, right, lone)`` per decision (``lone``:
    EDSM's own merge was wrong, and its blue state's class had no red state)."""
    M = first_child.shape[0]
    C, lab, live, cnt, stp, ec, log_n, log_e, stack, log_c, log_l = _edsm_setup(
        first_child, n_children, sym, stops, neg, K, count, True
    )
    is_red = np.zeros(M, dtype=np.bool_)
    red = np.empty(M, dtype=np.int64)
    is_red[0] = True
    red[0] = 0
    R = 1
    seen = np.full(M, -1, dtype=np.int64)
    blues = np.empty((M, 3), dtype=np.int64)
    cand = np.empty((M * 4 + 16, 6), dtype=np.int64)  # (unused), b, r, p, y, right
    cand_s = np.empty(cand.shape[0])  # their scores
    no_lr = np.zeros(0)
    ranks = np.empty(M, dtype=np.int64)
    right = np.empty(M, dtype=np.bool_)
    lone = np.zeros(M, dtype=np.bool_)
    n_dec = 0
    it = 0
    while True:
        it += 1
        nb = _edsm_blues(C, red, R, is_red, seen, it, blues, sinks, True, cnt, live)
        if nb == 0:
            break
        order = np.argsort(blues[:nb, 0])
        promoted = False
        n_cand = 0
        for k in range(nb):
            b = blues[order[k], 0]
            p = blues[order[k], 1]
            y = blues[order[k], 2]
            b_best = -np.inf
            for i in range(R):
                s = _edsm_fold_h(
                    red[i],
                    b,
                    p,
                    y,
                    C,
                    lab,
                    stack,
                    log_c,
                    log_l,
                    False,
                    cnt,
                    stp,
                    ec,
                    log_n,
                    log_e,
                    log_term,
                    no_lr,
                )
                if s > b_best:
                    b_best = s
                if s > -np.inf:
                    if n_cand == cand.shape[0]:
                        grown = np.empty((2 * n_cand, 6), dtype=np.int64)
                        grown[:n_cand] = cand
                        cand = grown
                        grown_s = np.empty(2 * n_cand)
                        grown_s[:n_cand] = cand_s
                        cand_s = grown_s
                    cand_s[n_cand] = s
                    cand[n_cand, 1] = b
                    cand[n_cand, 2] = red[i]
                    cand[n_cand, 3] = p
                    cand[n_cand, 4] = y
                    cand[n_cand, 5] = 1 if T[red[i]] == T[b] else 0
                    n_cand += 1
            if b_best == -np.inf:
                is_red[b] = True
                red[R] = b
                R += 1
                promoted = True
                break
        if promoted:
            continue
        rank = np.argsort(-cand_s[:n_cand], kind="mergesort")  # the kernel's ranking
        pick = 0
        for j in range(n_cand):
            if cand[rank[j], 5] == 1:
                pick = j
                break
        ranks[n_dec] = pick
        right[n_dec] = cand[rank[pick], 5] == 1
        if pick > 0:  # EDSM's own is wrong: is its blue state's target state without a red one?
            b0 = cand[rank[0], 1]
            lone[n_dec] = True
            for i in range(R):
                if T[red[i]] == T[b0]:
                    lone[n_dec] = False
                    break
        n_dec += 1
        j = rank[pick]
        _edsm_fold_h(
            cand[j, 2],
            cand[j, 1],
            cand[j, 3],
            cand[j, 4],
            C,
            lab,
            stack,
            log_c,
            log_l,
            True,
            cnt,
            stp,
            ec,
            log_n,
            log_e,
            log_term,
            no_lr,
        )
    delta = _edsm_delta(C, red, R)
    return red[:R].copy(), delta, ranks[:n_dec].copy(), right[:n_dec].copy(), lone[:n_dec].copy()


def oracle_run(fpta, T: np.ndarray, eps: float = 0.05, sinks: bool = False):
    """The oracle's run (module docstring) on a labelled prefix tree whose nodes lie in the target
    classes ``T`` (:func:`node_states`): ``(delta, ranks, right, lone)``, the DFA, the rank of
    each decision's merge, whether it was right, and whether EDSM's own merge there was a wrong one
    of a blue state whose target class had no red state yet (which should have turned red). Checked: the ranks, replayed as
    :func:`automata.edsm.edsm_run`'s choices, give the same DFA."""
    from automata.edsm import edsm_run, kernel_tree

    log_term = math.sqrt(0.5 * math.log(2 / eps))
    _, delta, ranks, right, lone = _oracle(*kernel_tree(fpta), log_term, sinks, np.asarray(T, dtype=np.int64))
    _, again, valid, n = edsm_run(fpta, eps, ranks, sinks)
    if not (valid and n == len(ranks) and np.array_equal(again, delta)):
        raise RuntimeError("the oracle's ranks replayed as choices give another DFA (a bug)")
    return delta, ranks, right, lone


def study(name: str, n_train: int = 1000, sinks: bool = False) -> dict:
    from labelled import make_problem, pdfa_accepts, rates
    from study_negatives import suite

    from automata import build_fpta
    from automata.edsm import edsm_run, pdfa_on_dfa
    from automata.edsm_search import live_states

    specs = {s.name: s for s in suite()}
    if name not in specs:
        raise SystemExit(f"unknown target {name!r}; known: {', '.join(specs)}")
    p = make_problem(specs[name], n_train=n_train)
    f = build_fpta(p.train_accepted, p.train_rejected)
    T = node_states(f, p.target)
    out = {
        "target": name,
        "n_train": n_train,
        "sinks": sinks,
        "target_states": int(np.unique(T[T >= 0]).size),
    }
    own = edsm_run(f, 0.05, (), sinks)[1]
    delta, ranks, right, lone = oracle_run(f, T, 0.05, sinks)
    for key, d in (("edsm_hoeffding", own), ("oracle", delta)):
        A = pdfa_on_dfa(f, d)
        r = rates(pdfa_accepts(A, p.test_accepted), pdfa_accepts(A, p.test_rejected))
        out[key] = {"states": live_states(f, d), **{k: round(v, 4) for k, v in r.items()}}
    out["oracle"].update(
        decisions=len(ranks),
        departures=int((ranks > 0).sum()),
        first_departure=int(np.argmax(ranks > 0)) if (ranks > 0).any() else None,
        departures_in_first_40=int((ranks[:40] > 0).sum()),
        largest_rank=int(ranks.max()) if len(ranks) else 0,
        departures_without_red=int(lone.sum()),
        wrong_merges=int((~right).sum()),
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("targets", nargs="+", help="names from study_negatives.suite(), e.g. dfa-50x8-s0")
    ap.add_argument("--n-train", type=int, default=1000)
    ap.add_argument("--sinks", action="store_true", help="rejecting sinks in both runs")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    rows = [study(t, a.n_train, a.sinks) for t in a.targets]
    if a.json:
        print(json.dumps(rows, indent=2))
        return
    for r in rows:
        e, o = r["edsm_hoeffding"], r["oracle"]
        print(
            f"{r['target']} N={r['n_train']}{' sinks' if r['sinks'] else ''} ({r['target_states']} target states): "
            f"edsm-hoeffding {e['states']} states {e['accepted_rate']:.3f} / {e['rejected_rate']:.3f}; "
            f"oracle {o['states']} states {o['accepted_rate']:.3f} / {o['rejected_rate']:.3f}, "
            f"{o['departures']} of {o['decisions']} decisions off EDSM's own (first at {o['first_departure']}, "
            f"{o['departures_in_first_40']} in the first 40, rank up to {o['largest_rank']}; "
            f"at {o['departures_without_red']} EDSM's blue state had no red state of its target state), "
            f"{o['wrong_merges']} wrong merges"
        )


if __name__ == "__main__":
    main()
