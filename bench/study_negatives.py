"""Issue 19, item 5: learning from accepted and rejected traces against known targets (a study,
not a timing benchmark; not in run_all).

Targets, data and score of :mod:`labelled` (random DFAs and PDFAs; STAMINA-style near-miss
rejected traces; held-out traces never in the training set; accepted-trace rate,
rejected-trace rate and BCR). For every target and training size ``N`` (traces of each label),
these learners on the same data, side by side:

* ``edsm``: :func:`automata.learn_pdfa` with ``algo="edsm"`` and ``rejected=`` (blue-fringe
  evidence-driven state merging, :mod:`automata.edsm`);
* ``edsm-hoeffding``: the same with ``algo="edsm-hoeffding"`` (``eps = 0.05``): EDSM whose merges
  must also pass ALERGIA's Hoeffding test and whose evidence counts the accepted traces merged;
* ``edsm-search``: ``edsm-hoeffding`` (``eps = 0.05``) with the local search over its merge
  decisions for a smaller DFA (:mod:`automata.edsm_search`, its default bounds: at most 300 runs
  of EDSM), called through :func:`automata.edsm_search.edsm_search_dfa` to record its runs, its
  EDSM's own size (``greedy_states``, the states of its PDFA) and whether the budget ran out (``exhausted``);
* ``edsm-search-sinks``: the same with rejecting sinks (``SearchConfig(sinks=True)``, ``lfd spec
  learn --sinks``): no run merges a state that no accepted trace reaches;
* ``edsm-search-sinks-lr``: the same, every run also ``edsm-lr``'s (``SearchConfig(sinks=True,
  lr=True)``, ``lfd spec learn --sinks --lr``): the likelihood-ratio test instead of the
  Hoeffding test, and the transitions one side lacks count against a merge (:mod:`automata.edsm`);
* ``dfasat``: the smallest consistent DFA by SAT (:mod:`automata.dfasat`; the same as
  ``learn_pdfa(..., "dfasat", rejected=...)``, called through :func:`automata.dfasat.dfasat_dfa`
  to record whether it was proved the smallest, ``exact``, or the conflict budget ran out and it
  is EDSM's);
* ``alergia-negative``: :func:`automata.learn_pdfa` with ``rejected=`` (``eps = 0.05``);
* ``alergia``: the same learner on the accepted traces alone (what the rejected ones add);
* ``rpni``: aalpy's ``run_RPNI(data, "dfa")`` called directly (its default GSM implementation),
  the DFA it returns read as it is (a missing transition rejects);
* with ``--aalpy-edsm``, also ``aalpy-edsm``: aalpy's ``run_EDSM(data, "dfa")`` (its
  evidence-driven state merging), on targets of at most 20 states (it took 559 s on a 50-state one).

The issue's check: with ``N >= 1000``, the learned spec accepts at least 99% of the held-out
accepted traces and rejects at least 99% of the held-out rejected ones. Each row says whether it
holds (``check``), and what the training traces show of the target (:func:`labelled.ceiling`:
``ceiling_support`` and ``ceiling_any_trace``, the accepted-trace rate of the target restricted to
the transitions and final states the training traces show; below 0.99, ``edsm`` and ``dfasat``
miss the check even if they find the target's states exactly). The summary counts the targets
the traces cover (``covered``: ``ceiling_support >= 0.99``) and those of them meeting the check. Seconds are wall time of the learning call alone.

Writes ``runs/issue19/study_negatives.csv`` and ``.json``; prints the table. Run:
``.venv/bin/python bench/study_negatives.py`` (``--n-train 1000 --seeds 0`` for a quick look; ``--learners edsm edsm-hoeffding`` runs only those and
writes ``study_negatives-edsm-edsm-hoeffding.csv`` and ``.json``; ``--max-states 20`` leaves out the
50-state targets and adds ``-upto20`` to the files' names, ``--min-states 50`` keeps only them and
adds ``-from50``).

``--gridworld`` runs item 4 instead (:func:`gridworld`): synthesis on DistShift1 from 100
demonstrations of the exact optimal policy (seed 0) and ``F`` failures of the same policy with 30%
random actions (:func:`lfd.demos.record_failures`, seeds from 100), replanned on DistShift3 and
DistShift3a; exact P(success), P(lava) and return of the replanned controller
(:func:`lfd.exact.exact`), for ``synthesis-reach`` (positive-only spec), ``synthesis-reach-smoothed``
``synthesis-reach-negatives`` and ``synthesis-reach-edsm`` (the last two with and without their
smoothing; the last also with ``algo=dfasat``, ``algo=edsm-hoeffding``, and ``algo=edsm-search`` with
``search_sinks`` and ``search_lr``), ``F`` in 0, 10, 50, each ALERGIA learner with ``eps`` chosen by held-out likelihood
(``auto``) and fixed at 0.05 (the learners' default) (``--eps auto 0.05``; EDSM and DFASAT have no
``eps``, ``edsm-hoeffding`` has, as ALERGIA). Writes ``runs/issue19/distshift3a.csv``.

``--compare`` runs the comparison itself (:func:`compare`): its tiny preset, seeds 0-2, 20
demonstrations of the PPO expert and 50 recorded failures (``n_failures=50``, ``lfd compare
--failures 50``) per pipeline, the three ALERGIA reach learners, ``synthesis-reach-edsm`` and BC,
evaluated on DistShift1, 3 and 3a, once with ``eps`` auto and once with 0.05 (the default) for the
ALERGIA learners; the
demonstration-size study at 20 demonstrations only (to be quick). Writes
``runs/issue19/compare_failures_{auto,eps0.05}.md`` (the comparison's ``results.md``).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from labelled import LabelledSpec, ceiling, dfa_accepts, make_problem, pdfa_accepts, rates, rival, rpni_data

OUT = Path("runs/issue19")
LEARNERS = (
    "edsm",
    "edsm-hoeffding",
    "edsm-search",
    "edsm-search-sinks",
    "edsm-search-sinks-lr",
    "dfasat",
    "alergia-negative",
    "rpni",
    "aalpy-edsm",
    "alergia",
)

#: (kind, states, symbols, sparsity)
SHAPES = (
    ("dfa", 5, 2, 0.5),
    ("dfa", 10, 3, 0.5),
    ("dfa", 10, 4, 0.5),
    ("dfa", 20, 4, 0.4),
    ("dfa", 50, 8, 0.3),
    ("pdfa", 5, 3, 0.5),
    ("pdfa", 10, 4, 0.5),
    ("pdfa", 20, 5, 0.4),
    ("pdfa", 50, 8, 0.3),
)


def suite(seeds=(0, 1, 2)) -> list[LabelledSpec]:
    return [
        LabelledSpec(f"{kind}-{n}x{k}-s{seed}", kind, n, k, sp, seed=19_000 + 100 * i + seed)
        for i, (kind, n, k, sp) in enumerate(SHAPES)
        for seed in seeds
    ]


def run_one(
    spec: LabelledSpec, n_train: int, n_test: int = 1000, aalpy_edsm: bool = False, learners=LEARNERS
) -> list[dict]:
    from aalpy.learning_algs import run_EDSM, run_RPNI

    from automata import SearchConfig, build_fpta, learn_pdfa
    from automata.dfasat import dfasat_dfa
    from automata.edsm import pdfa_on_dfa
    from automata.edsm_search import edsm_search_dfa

    prob = make_problem(spec, n_train, n_test)
    acc, rej = prob.train_accepted, prob.train_rejected
    shown = ceiling(prob)
    base = {
        "target": spec.name,
        "kind": spec.kind,
        "states": spec.n_states,
        "symbols": spec.n_symbols,
        "n_train": n_train,
        "mean_length": round(prob.mean_length, 2),
        "ceiling_support": round(shown["support"], 4),
        "ceiling_any_trace": round(shown["any_trace"], 4),
    }
    rows = []

    def scored(name, n_states, secs, accepts, model):
        return name, n_states, secs, accepts(model, prob.test_accepted), accepts(model, prob.test_rejected)

    def timed(f, *args, **kw):
        t = time.perf_counter()
        m = f(*args, **kw)
        return m, time.perf_counter() - t

    learned, own, sat, found = [], {}, None, {}  # found: each search's SearchResult
    for name in learners:
        if name in ("edsm", "edsm-hoeffding"):
            m, secs = timed(learn_pdfa, acc, name, rejected=rej)  # edsm-hoeffding: eps 0.05
        elif name == "dfasat":

            def smallest():
                nonlocal sat
                fpta = build_fpta(acc, rej)
                sat = dfasat_dfa(fpta)
                return pdfa_on_dfa(fpta, sat.delta)

            m, secs = timed(smallest)
        elif name in ("edsm-search", "edsm-search-sinks", "edsm-search-sinks-lr"):

            def searched(name=name):
                fpta = build_fpta(acc, rej)
                cfg = SearchConfig(sinks=name != "edsm-search", lr=name == "edsm-search-sinks-lr")
                found[name] = edsm_search_dfa(fpta, None if cfg.lr else 0.05, cfg)
                return pdfa_on_dfa(fpta, found[name].delta)

            m, secs = timed(searched)
        elif name == "alergia-negative":
            m, secs = timed(learn_pdfa, acc, "alergia-negative", eps=0.05, rejected=rej)
        elif name == "alergia":
            m, secs = timed(learn_pdfa, acc, "alergia", eps=0.05)
        elif name in ("rpni", "aalpy-edsm"):
            if name == "aalpy-edsm" and (not aalpy_edsm or spec.n_states > 20):
                continue

            def aalpy(run):  # the data built inside the clock, as before
                return run(rpni_data(acc, rej), "dfa", print_info=False)

            with warnings.catch_warnings():
                warnings.filterwarnings("ignore")
                m, secs = timed(aalpy, run_RPNI if name == "rpni" else run_EDSM)
            learned.append(scored(name, len(m.states), secs, dfa_accepts, m))
            continue
        else:
            raise ValueError(f"unknown learner {name!r}; known: {', '.join(LEARNERS)}")
        own[name] = m
        learned.append(scored(name, m.n_states, secs, pdfa_accepts, m))
    for name, states, secs, fa, fr in learned:
        r = rates(fa, fr)
        search = found.get(name)
        train_rej_ok = None
        if name in own and name != "alergia":
            train_rej_ok = bool((~pdfa_accepts(own[name], rej)).all())
        rows.append(
            {
                **base,
                "learner": name,
                "learned_states": states,
                **{k: round(v, 4) for k, v in r.items()},
                "check": r["accepted_rate"] >= 0.99 and r["rejected_rate"] >= 0.99,
                "train_rejected_all_zero": train_rej_ok,
                "exact": sat.exact if name == "dfasat" and sat is not None else None,
                "search_runs": search.runs if search else None,
                "greedy_states": search.greedy_states if search else None,
                "exhausted": search.exhausted if search else None,
                "seconds": round(secs, 3),
            }
        )
    return rows


def main(
    n_trains=(1000, 10_000),
    seeds=(0, 1, 2),
    aalpy_edsm: bool = False,
    out: Path = OUT,
    learners=LEARNERS,
    max_states: int | None = None,
    min_states: int | None = None,
) -> dict:
    rows = []
    for n_train in n_trains:
        for spec in suite(seeds):
            if max_states is not None and spec.n_states > max_states:
                continue
            if min_states is not None and spec.n_states < min_states:
                continue
            for r in run_one(spec, n_train, aalpy_edsm=aalpy_edsm, learners=learners):
                rows.append(r)
                print(
                    f"{r['target']:>16} N={n_train:>6} len {r['mean_length']:6.1f} {r['learner']:>17}: "
                    f"accepted {r['accepted_rate']:.3f} rejected {r['rejected_rate']:.3f} "
                    f"BCR {r['bcr']:.3f} ({r['learned_states']} states, {r['seconds']:.2f} s; "
                    f"traces show {r['ceiling_support']:.3f} / {r['ceiling_any_trace']:.3f})"
                    + ("  check" if r["check"] else ""),
                    flush=True,
                )
    if not rows:
        raise SystemExit(
            "no rows: no target has the sizes asked for (--min-states, --max-states), or only aalpy-edsm "
            "was asked for, which runs only with --aalpy-edsm, on targets of at most 20 states"
        )
    # a subset of the learners writes its own files, beside the full study's
    stem = "study_negatives" if tuple(learners) == LEARNERS else "study_negatives-" + "-".join(learners)
    if max_states is not None:
        stem += f"-upto{max_states}"
    if min_states is not None:
        stem += f"-from{min_states}"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"{stem}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = {}
    for n_train in n_trains:
        for learner in LEARNERS:
            sel = [r for r in rows if r["n_train"] == n_train and r["learner"] == learner]
            if not sel:
                continue
            summary[f"{learner}@{n_train}"] = {
                "targets": len(sel),
                "check_met": sum(r["check"] for r in sel),
                # the targets the training traces cover well enough for the check (labelled.ceiling)
                "covered": sum(r["ceiling_support"] >= 0.99 for r in sel),
                "check_met_where_covered": sum(r["check"] and r["ceiling_support"] >= 0.99 for r in sel),
                "mean_bcr": round(sum(r["bcr"] for r in sel) / len(sel), 4),
                "seconds": round(sum(r["seconds"] for r in sel), 2),
            }
    (out / f"{stem}.json").write_text(json.dumps({"rows": rows, "summary": summary}, indent=1) + "\n")
    print()
    print(
        "| learner | N per label | targets meeting the check (>= 99% / >= 99%) | of those whose traces "
        "cover enough (support ceiling >= 99%) | mean BCR | total s |"
    )
    print("|---|---|---|---|---|---|")
    for key, s in summary.items():
        learner, n = key.split("@")
        print(
            f"| {learner} | {int(n):,} | {s['check_met']} of {s['targets']} | "
            f"{s['check_met_where_covered']} of {s['covered']} | {s['mean_bcr']:.3f} | {s['seconds']} |"
        )
    print()
    print(shape_table(rows))
    print(f"wrote {out / f'{stem}.csv'}")
    return summary


#: The targets the training traces cover at 1,000 (``ceiling_support >= 0.99``) where no learner
#: met the check.
RIVAL_TARGETS = ("dfa-20x4-s0", "dfa-20x4-s2", "dfa-50x8-s0", "dfa-50x8-s1", "dfa-50x8-s2", "pdfa-20x5-s1")


def unknown_targets(names) -> str | None:
    """What is wrong with ``names`` as targets of :func:`suite`, or None."""
    known = [s.name for s in suite()]
    unknown = sorted(set(names) - set(known))
    return f"unknown target(s) {', '.join(unknown)}; known: {', '.join(known)}" if unknown else None


def rivals(
    names=RIVAL_TARGETS, n_train: int = 1000, conflicts: int = 1_000_000, out: Path = OUT, limit: int = 1
) -> list[dict]:
    """For each target, up to ``limit`` consistent DFAs with at most its states
    (:func:`labelled.rival`), scored on the held-out traces. Writes ``rivals.json`` in ``out``
    (atomically, after each target, so an interrupted run keeps what it found)."""
    specs = {s.name: s for s in suite()}
    if problem := unknown_targets(names):
        raise ValueError(problem)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in names:
        prob = make_problem(specs[name], n_train)
        t0 = time.perf_counter()
        r = rival(prob, conflicts, limit)
        row = {
            "target": name,
            "target_states": prob.target.n_states,
            "n_train": n_train,
            "conflicts": conflicts,
            "limit": limit,
            **r,
            # the check on the DFA shown (None: no DFA found)
            "check": min(r["accepted_rate"], r["rejected_rate"]) >= 0.99 if r["dfas"] else None,
            "seconds": round(time.perf_counter() - t0, 1),
        }
        rows.append(row)
        listed = {
            "complete": "all of them",
            "limit": f"stopped at --limit {limit}",
            "budget": f"then the budget ran out ({conflicts:,} conflicts per call)",
        }[r["status"]]
        score = (
            f"{r['dfas']} DFAs ({listed}), {r['missing_check']} miss the check"
            + (
                f"; their majority: accepted {r['vote_accepted_rate']:.3f} rejected {r['vote_rejected_rate']:.3f}"
                f"; the likeliest: {r['likeliest_states']} states, accepted {r['likeliest_accepted_rate']:.3f}"
                f" rejected {r['likeliest_rejected_rate']:.3f}, {r['likeliest_margin']:.2f} nats above the next"
                f" ({r['likeliest_run']} from the likeliest down meet the check)"
                if r["dfas"] > 1
                else ""
            )
            + (
                f"; {'the first that misses' if r['missing_check'] else 'the first'}: {row['states']} states, "
                f"accepted {row['accepted_rate']:.3f} rejected {row['rejected_rate']:.3f}"
                if r["dfas"]
                else ""
            )
        )
        print(
            f"{name:>14} N={n_train} ({row['target_states']} states): {score}; {row['seconds']} s", flush=True
        )
        tmp = out / "rivals.json.tmp"
        tmp.write_text(json.dumps(rows, indent=1) + "\n")
        tmp.replace(out / "rivals.json")
    return rows


def shape_table(rows: list[dict]) -> str:
    """Markdown: per target shape and training size, the mean accepted-trace rate / rejected-trace
    rate over the seeds, and how many seeds meet the check, for each learner."""
    learners = [x for x in LEARNERS if any(r["learner"] == x for r in rows)]
    keys = list(dict.fromkeys((r["kind"], r["states"], r["symbols"], r["n_train"]) for r in rows))
    head = (
        "| target | N per label | what the traces show: support / any trace (>= 99%) | "
        + " | ".join(f"{x}: accepted / rejected (check)" for x in learners)
        + " |"
    )
    lines = [head, "|" + "---|" * (3 + len(learners))]
    for kind, n, k, N in keys:
        per_target = {
            r["target"]: r
            for r in rows
            if (r["kind"], r["states"], r["symbols"], r["n_train"]) == (kind, n, k, N)
        }.values()
        cs = [r["ceiling_support"] for r in per_target]
        ca = [r["ceiling_any_trace"] for r in per_target]
        cells = [
            f"{sum(cs) / len(cs):.3f} / {sum(ca) / len(ca):.3f} ({sum(c >= 0.99 for c in cs)}/{len(cs)})"
        ]
        for x in learners:
            sel = [
                r
                for r in rows
                if (r["kind"], r["states"], r["symbols"], r["n_train"], r["learner"]) == (kind, n, k, N, x)
            ]
            if not sel:
                cells.append("")
                continue
            a = sum(r["accepted_rate"] for r in sel) / len(sel)
            j = sum(r["rejected_rate"] for r in sel) / len(sel)
            cells.append(f"{a:.3f} / {j:.3f} ({sum(r['check'] for r in sel)}/{len(sel)})")
        lines.append(f"| {kind} {n} states, {k} symbols | {N:,} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def gridworld(failures=(0, 10, 50), eps_values=("auto", 0.05), out: Path = OUT) -> list[dict]:
    """Item 4 (module docstring)."""
    import tempfile

    import envs
    import lfd
    from lfd.demos import record_demos, record_failures
    from lfd.exact import exact
    from lfd.policies import load, oracle_policy, policy_for_env

    ds1 = "SlipperyDistShift1-v0"
    pol = oracle_policy(envs.make_mdp(ds1))
    demos = record_demos(pol, ds1, n=100, seed=0)
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for eps, f in ((eps, f) for eps in eps_values for f in failures):
            data = demos.concat(record_failures(pol, ds1, f, epsilon=0.3, seed=100)) if f else demos
            for method, extra in (
                ("synthesis-reach", {}),
                ("synthesis-reach-smoothed", {}),
                ("synthesis-reach-negatives", {}),
                ("synthesis-reach-negatives", {"smooth": 0.0}),
                ("synthesis-reach-edsm", {}),
                ("synthesis-reach-edsm", {"smooth": 0.0}),
                ("synthesis-reach-edsm", {"algo": "dfasat"}),
                ("synthesis-reach-edsm", {"algo": "edsm-hoeffding"}),
                ("synthesis-reach-edsm", {"algo": "edsm-search", "search_sinks": True, "search_lr": True}),
            ):
                has_eps = method != "synthesis-reach-edsm" or extra.get("algo") == "edsm-hoeffding"
                if not has_eps and eps != eps_values[0]:
                    continue  # EDSM and DFASAT have no eps: their rows are the same for every value
                name = method + "".join(
                    f" {k}={v:g}" if k == "smooth" else f" {k}={v}" for k, v in extra.items()
                )
                run = Path(d) / f"{f}-{len(rows)}"
                kw = {"eps": eps} if has_eps else {}  # edsm's and dfasat's eps must stay the default
                lfd.train(method, data, seed=0, out=run, eval_episodes=20, **kw, **extra)
                spec = lfd.learners.get(method).learner().spec(run)
                for layout in ("SlipperyDistShift3-v0", "SlipperyDistShift3a-v0"):
                    placed = policy_for_env(load(run / "policy.json"), layout)
                    e = exact(placed.policy, envs.make_mdp(layout))
                    rows.append(
                        {
                            "eps": eps if has_eps else "",
                            "failures": f,
                            "method": name,
                            "layout": layout,
                            "spec_alphabet": " ".join(spec.alphabet),
                            "spec_states": spec.n_states,
                            "p_success": e.p_success,
                            "p_lava": e.p_lava,
                            "expected_return": e.expected_return,
                        }
                    )
                    r = rows[-1]
                    print(
                        f"eps {eps!s:>4} failures {f:>3} {name:>36} on {layout}: P(success) {r['p_success']:.6f} "
                        f"P(lava) {r['p_lava']:.3g} return {r['expected_return']:.4f} "
                        f"(spec over {r['spec_alphabet']}, {r['spec_states']} states)",
                        flush=True,
                    )
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "distshift3a.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out / 'distshift3a.csv'}")
    return rows


def compare(eps_values=("auto", 0.05), out: Path = OUT, run: Path = Path("runs/compare-failures")) -> None:
    """The comparison with recorded failures (module docstring)."""
    import shutil

    from lfd.experiments.compare import TINY, CompareConfig, run_compare

    syn = ("synthesis-reach", "synthesis-reach-smoothed", "synthesis-reach-negatives")
    out.mkdir(parents=True, exist_ok=True)
    for eps in eps_values:
        settings = {m: dict(v) for m, v in TINY["settings"].items()}
        for m in (*syn, "synthesis-likelihood"):
            settings.setdefault(m, {})["eps"] = eps if eps == "auto" else float(eps)
        cfg = CompareConfig(
            **{**TINY, "settings": settings, "demo_sizes": (20,)},
            seeds=(0, 1, 2),
            methods=(*syn, "synthesis-reach-edsm", "bc"),
            eval_envs=("SlipperyDistShift1-v0", "SlipperyDistShift3-v0", "SlipperyDistShift3a-v0"),
            n_failures=50,
        )
        run_compare(cfg, run, backend="pool")
        name = "auto" if eps == "auto" else f"eps{eps:g}"
        shutil.copy(run / "results.md", out / f"compare_failures_{name}.md")
        print((run / "results.md").read_text())
        print(f"wrote {out / f'compare_failures_{name}.md'}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-train", type=int, nargs="+", default=[1000, 10_000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument(
        "--aalpy-edsm", action="store_true", help="also aalpy's run_EDSM (targets of <= 20 states)"
    )
    ap.add_argument(
        "--learners",
        nargs="+",
        choices=LEARNERS,
        default=list(LEARNERS),
        help="the learners to run (default all)",
    )
    ap.add_argument(
        "--max-states", type=int, default=None, help="only the targets of at most this many states"
    )
    ap.add_argument(
        "--min-states", type=int, default=None, help="only the targets of at least this many states"
    )
    ap.add_argument("--out", default=str(OUT), help="the folder of the csv and json")
    ap.add_argument("--gridworld", action="store_true", help="item 4 on DistShift3a instead")
    ap.add_argument("--compare", action="store_true", help="item 4 in the comparison, with 50 failures")
    ap.add_argument(
        "--rivals",
        nargs="*",
        metavar="TARGET",
        help="the consistent DFAs of at most each target's size, by the solver alone (default: the "
        "covered targets missed at 1,000); with --n-train (first value), --conflicts and --limit",
    )
    ap.add_argument("--conflicts", type=int, default=1_000_000, help="(--rivals) per solver call")
    ap.add_argument("--limit", type=int, default=1, help="(--rivals) how many DFAs to list at most")
    ap.add_argument(
        "--eps",
        nargs="+",
        default=["auto", "0.05"],
        help="(--gridworld, --compare) ALERGIA's eps values, or auto",
    )
    a = ap.parse_args()
    if Path(a.out).exists() and not Path(a.out).is_dir():
        ap.error(f"--out {a.out}: exists and is not a folder")
    if a.rivals is not None:
        names = tuple(a.rivals) or RIVAL_TARGETS
        if problem := unknown_targets(names):
            ap.error(problem)
        from automata.dfasat import MAX_CONFLICTS

        if not 1 <= a.conflicts <= MAX_CONFLICTS or a.limit < 1 or not 1 <= a.n_train[0] <= 10_000:
            ap.error(f"--conflicts must be in 1..{MAX_CONFLICTS}, --limit >= 1 and --n-train in 1..10000")
        rivals(names, a.n_train[0], a.conflicts, Path(a.out), a.limit)
    elif a.compare:
        compare(tuple(e if e == "auto" else float(e) for e in a.eps), Path(a.out))
    elif a.gridworld:
        gridworld(eps_values=tuple(e if e == "auto" else float(e) for e in a.eps), out=Path(a.out))
    else:
        main(
            tuple(a.n_train),
            tuple(a.seeds),
            a.aalpy_edsm,
            Path(a.out),
            tuple(a.learners),
            a.max_states,
            a.min_states,
        )
