"""Learning from accepted and rejected traces: ``alergia-negative``, ``edsm``, ``edsm-hoeffding`` and
``dfasat`` against aalpy's RPNI called directly on the same data.

* *ours*: ``learn_pdfa(accepted, algo, rejected=rejected)`` with ``algo`` ``alergia-negative``
  (``eps = 0.05``), ``edsm``, ``edsm-hoeffding`` (``eps = 0.05``) and ``dfasat`` (encoding, the prefix tree of both labels, the
  compiled merging or the SAT search, the PDFA, and the check that every rejected trace has
  probability 0);
* *aalpy*: ``run_RPNI(data, "dfa", print_info=False)`` with ``data = [(tuple(trace), label),
  ...]`` built before the clock starts (its default GSM implementation).

Data, the same list of traces for both sides:

* **gridworld**: DistShift1, the exact optimal policy's episodes (accepted) and the failing
  episodes (rejected) of the same policy with 30% random actions (the policy of
  :class:`lfd.demos.NoisyPolicy`, as a Markov table), sampled on the tabular model;
* **random DFA**: the 10-state, 3-symbol target ``dfa-10x3-s0`` of ``study_negatives.py``
  (:mod:`labelled`: random walks and near-miss rejected traces),

with ``10^3`` and ``10^4`` traces of each label. Times are CPU seconds of this process
(``time.process_time``), after a collection, the collector running as usual during the call (the
target) and, beside it, off (as ``timeit`` does); interleaved, best of at least ``repeats`` runs and
of about 2 s per side, after a warm-up call of each. (A forced collection after each call, as
``bench_models`` does, would add the traversal of the whole heap, about 0.06 s here, to both sides.)
Target: ours at most 20% slower than aalpy (``ratio <= 1.2``) for ``alergia-negative``, ``edsm`` and
``edsm-hoeffding``;
``dfasat`` solves an NP-hard problem exactly and its ratio is reported. Run: ``make bench BENCH=negatives``.
:func:`sat_solvers` (``make bench BENCH=dfasat``) times ``dfasat``'s incremental solver against a new
solver per round.
"""

from __future__ import annotations

import gc
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

DS1 = "SlipperyDistShift1-v0"


def _timed(f, gc_off: bool = False) -> float:
    """CPU seconds of one call of ``f``, after a collection; the collector runs as usual during
    the call (``gc_off``: it is off, as ``timeit`` does)."""
    gc.collect()
    if gc_off:
        gc.disable()
    try:
        t0 = time.process_time()
        f()
        return time.process_time() - t0
    finally:
        gc.enable()


def gridworld(n: int, seed: int = 0, epsilon: float = 0.3) -> tuple[list, list]:
    """``n`` accepted and ``n`` rejected label traces of DistShift1 (module docstring)."""
    import envs
    from lfd.policies import TabularPolicy
    from lfd.rollout import model_traces

    mdp = envs.make_mdp(DS1)
    opt = np.asarray(mdp.optimal[1])  # [H, S] actions
    H, S, A = opt.shape[0], mdp.n_states, mdp.n_actions
    noisy = np.full((H, S, A), epsilon / A)
    noisy[np.arange(H)[:, None], np.arange(S)[None, :], opt] += 1 - epsilon
    acc = [list(t) for t in model_traces(TabularPolicy(opt), mdp, n, seed)]
    rej: list = []
    k = 0
    while len(rej) < n:
        batch = model_traces(TabularPolicy(noisy), mdp, 4 * n, seed + 1 + k)
        rej += [list(t) for t in batch if t[-1] != "atGoal"]
        k += 1
    return acc, rej[:n]


def random_dfa(n: int) -> tuple[list, list]:
    from labelled import make_problem
    from study_negatives import suite

    spec = suite(seeds=(0,))[1]  # dfa-10x3-s0
    p = make_problem(spec, n_train=n, n_test=1)
    return p.train_accepted, p.train_rejected


LEARNERS = ("alergia-negative", "edsm", "edsm-hoeffding", "dfasat")


def ours(acc, rej, algo: str = "alergia-negative"):
    from automata import learn_pdfa

    eps = 0.05 if algo in ("alergia-negative", "edsm-hoeffding") else None  # edsm, dfasat: none
    return learn_pdfa(acc, algo, eps=eps, rejected=rej)


def aalpy_rpni(data):
    from aalpy.learning_algs import run_RPNI

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore")
        return run_RPNI(list(data), "dfa", print_info=False)


def main(sizes=(1_000, 10_000), repeats: int = 3) -> dict:
    from labelled import rpni_data

    out = []
    for name, make in (("gridworld", gridworld), ("random DFA", random_dfa)):
        for n in sizes:
            acc, rej = make(n)
            data = rpni_data(acc, rej)
            R = aalpy_rpni(data)  # warm-up (imports)
            once = _timed(lambda data=data: aalpy_rpni(data))
            # at least `repeats` runs, and about 2 s per side: small sizes take milliseconds
            runs = max(repeats, int(2.0 / max(once, 1e-3)))
            for algo in LEARNERS:
                A = ours(acc, rej, algo)  # warm-up (compiled kernels)
                t = {"ours": [], "aalpy": [], "ours_gc_off": [], "aalpy_gc_off": []}
                for _ in range(runs):  # interleaved: noise hits both sides alike
                    t["ours"].append(_timed(lambda acc=acc, rej=rej, algo=algo: ours(acc, rej, algo)))
                    t["aalpy"].append(_timed(lambda data=data: aalpy_rpni(data)))
                    t["ours_gc_off"].append(
                        _timed(lambda acc=acc, rej=rej, algo=algo: ours(acc, rej, algo), gc_off=True)
                    )
                    t["aalpy_gc_off"].append(_timed(lambda data=data: aalpy_rpni(data), gc_off=True))
                b = {k: min(v) for k, v in t.items()}
                r = {
                    "data": name,
                    "learner": algo,
                    "accepted": len(acc),
                    "rejected": len(rej),
                    "symbols": sum(map(len, acc)) + sum(map(len, rej)),
                    "ours_s": b["ours"],
                    "aalpy_rpni_s": b["aalpy"],
                    "ratio": b["ours"] / b["aalpy"],
                    "runs": runs,
                    "ours_gc_off_s": b["ours_gc_off"],
                    "aalpy_rpni_gc_off_s": b["aalpy_gc_off"],
                    "ratio_gc_off": b["ours_gc_off"] / b["aalpy_gc_off"],
                    "ours_states": A.n_states,
                    "rpni_states": len(R.states),
                }
                out.append(r)
                print(
                    f"[negatives] {name}, {n:,} accepted + {n:,} rejected traces ({r['symbols']:,} symbols; "
                    f"best of {runs}, CPU s): {algo} {r['ours_s']:.4f}s ({A.n_states} states) vs aalpy "
                    f"run_RPNI {r['aalpy_rpni_s']:.4f}s ({len(R.states)} states): ratio {r['ratio']:.3f} "
                    f"({'reported: the exact learner' if algo == 'dfasat' else 'target <= 1.2'}) | collector off: {r['ours_gc_off_s']:.4f}s vs "
                    f"{r['aalpy_rpni_gc_off_s']:.4f}s (ratio {r['ratio_gc_off']:.3f})",
                    flush=True,
                )
    return {"runs": out}


def sat_solvers(n_trains=(1_000, 10_000)) -> dict:
    """``dfasat``'s counter-example rounds on one incremental solver per size (the default)
    against a new solver per round (``SatConfig(incremental=False)``, the way before the solver
    was incremental): the 27 targets of ``study_negatives.py`` with ``n`` traces of each label
    for each ``n`` in ``n_trains``, the two interleaved per target, one call each (the result is
    deterministic), CPU seconds of this process. Reported, no target: ``make bench BENCH=dfasat``
    (about 12 minutes)."""
    from labelled import make_problem
    from study_negatives import suite

    from automata import build_fpta
    from automata.dfasat import SatConfig, dfasat_dfa

    result = {}
    for n_train in n_trains:
        out, total = [], {"incremental": 0.0, "new": 0.0}
        for spec in suite():
            p = make_problem(spec, n_train=n_train)  # the study's data (its held-out traces unused)
            f = build_fpta(p.train_accepted, p.train_rejected)
            row = {"target": spec.name}
            for name, cfg in (("incremental", SatConfig()), ("new", SatConfig(incremental=False))):
                res = []
                secs = _timed(lambda f=f, cfg=cfg, res=res: res.append(dfasat_dfa(f, cfg)))
                total[name] += secs
                row |= {f"{name}_s": secs, f"{name}_states": len(res[0].delta), f"{name}_exact": res[0].exact}
            out.append(row)
            print(
                f"[dfasat] {spec.name} at {n_train:,}: incremental {row['incremental_s']:.2f}s "
                f"({row['incremental_states']} states, {'proved' if row['incremental_exact'] else 'EDSM'}) vs a "
                f"new solver per round {row['new_s']:.2f}s ({row['new_states']} states, "
                f"{'proved' if row['new_exact'] else 'EDSM'})",
                flush=True,
            )
        ratio = total["incremental"] / total["new"]
        print(
            f"[dfasat] {len(out)} targets at {n_train:,} per label: incremental {total['incremental']:.1f}s vs a "
            f"new solver per round {total['new']:.1f}s: ratio {ratio:.3f} (reported)",
            flush=True,
        )
        result[str(n_train)] = {
            "targets": out,
            "incremental_s": total["incremental"],
            "new_s": total["new"],
            "ratio": ratio,
        }
    return result


RENAMING_TARGETS = ("dfa-5x2-s0", "pdfa-5x3-s2", "pdfa-10x4-s1", "pdfa-10x4-s2", "dfa-20x4-s1")


def renamings(
    targets=RENAMING_TARGETS, n_train: int = 1000, limit: int = 1000, many: int | None = None
) -> dict:
    """:func:`automata.dfasat.consistent_dfas` blocking each DFA's renamings of the colours
    outside the clique (at most ``many`` of them; default ``RENAMINGS``) against blocking the DFA
    alone (``renamings=1``): by default the targets of ``study_negatives.py`` whose lists are
    complete at ``n_train`` traces per label and have more than one DFA, 100,000 conflicts per
    call, the two side by side per target; solver calls and CPU seconds. Where both lists are
    complete they must hold the same DFAs (else it raises). Reported, no target: ``make bench
    BENCH=renamings`` (about 3 minutes)."""
    from labelled import make_problem
    from study_negatives import suite

    from automata import build_fpta
    from automata import dfasat as D

    specs = {s.name: s for s in suite()}
    out, total = [], {"renamings": 0.0, "single": 0.0}
    for name in targets:
        p = make_problem(specs[name], n_train=n_train)
        f = build_fpta(p.train_accepted, p.train_rejected)
        row: dict = {"target": name}
        lists = {}
        for label, r in (("renamings", D.RENAMINGS if many is None else many), ("single", 1)):
            calls = [0]
            solve = D._Encoding.solve

            def counted(self, budget, solve=solve, calls=calls):
                calls[0] += 1
                return solve(self, budget)

            res: list = []
            D._Encoding.solve = counted
            try:
                secs = _timed(
                    lambda f=f, r=r, res=res, n=p.target.n_states: res.append(
                        D.consistent_dfas(f, n, D.SatConfig(conflicts=100_000), limit, renamings=r)
                    )
                )
            finally:
                D._Encoding.solve = solve
            parts, status = res[0]
            lists[label] = {q.tobytes() + str(q.shape).encode() for q in parts}
            total[label] += secs
            row |= {
                f"{label}_s": secs,
                f"{label}_calls": calls[0],
                f"{label}_dfas": len(parts),
                f"{label}_status": status,
            }
        complete = row["renamings_status"] == row["single_status"] == "complete"
        if complete and lists["renamings"] != lists["single"]:
            raise AssertionError(f"{name}: the two ways listed different DFAs")
        out.append(row)
        print(
            f"[renamings] {name}: with renamings {row['renamings_dfas']} DFAs ({row['renamings_status']}), "
            f"{row['renamings_calls']} calls, {row['renamings_s']:.2f}s vs the DFA alone {row['single_dfas']} DFAs "
            f"({row['single_status']}), {row['single_calls']} calls, {row['single_s']:.2f}s",
            flush=True,
        )
    ratio = total["renamings"] / total["single"]
    print(
        f"[renamings] {len(out)} targets: with renamings {total['renamings']:.1f}s vs the DFA alone "
        f"{total['single']:.1f}s: ratio {ratio:.3f} (reported)",
        flush=True,
    )
    return {"targets": out, "renamings_s": total["renamings"], "single_s": total["single"], "ratio": ratio}


if __name__ == "__main__":
    json.dump(main(), sys.stdout, indent=1)
    print()
