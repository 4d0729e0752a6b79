"""Studies on one pipeline's demonstrations: how many demonstrations each method needs, and
which ALERGIA setting transfers. Both report exact values on the tabular model."""

from __future__ import annotations

import dataclasses

from automata.atomic import write_json_atomic
from envs import EnvSpec
from lfd import learners
from lfd.demos import load_demos
from lfd.experiments.layout import RunLayout, read_cache, short_hash


def demo_size_study(train_env: str, seed: int, layout: RunLayout) -> list[dict]:
    """Exact return on the training layout against the number of demonstrations, for every
    method of ``cfg.demo_size_methods`` that the run has; at the full count the main run's
    result is reused."""
    cfg = layout.cfg
    d = layout.studies(train_env, seed)
    cache = (
        d / f"demo_sizes-{short_hash([layout.demos_key(train_env, seed), list(cfg.demo_size_methods)])}.json"
    )
    rows = (
        read_cache(
            cache,
            lambda d: (
                isinstance(d, list)
                and all(isinstance(r, dict) and {"method", "n_demos"} <= set(r) for r in d)
            ),
        )
        or []
    )
    done = {(r["method"], r["n_demos"]) for r in rows}
    demos = load_demos(layout.demos(train_env, seed), env=train_env)
    mdp = EnvSpec.resolve(train_env).mdp()
    for k in cfg.demo_sizes:
        if k > len(demos):
            continue
        for m in [m for m in cfg.demo_size_methods if m in cfg.methods]:
            if (m, k) in done:
                continue
            entry = learners.get(m)
            learner = entry.learner()
            if k == len(demos):  # the main run trained this learner on these demonstrations
                policy = learner.load(layout.method(train_env, seed, m)).policy
            else:
                out = d / f"{layout.method(train_env, seed, m).name}-n{k}"
                config = entry.config(**cfg.settings.get(m, {}))
                policy = learner.train(
                    demos.subset(k), train_env, config, seed=seed, out=out, eval_episodes=0
                ).policy
            rows.append(
                {
                    "method": m,
                    "n_demos": k,
                    "exact_value": float(policy.exact_value(mdp)),
                    "optimal_value": mdp.optimal_value,
                    "seed": seed,
                    "train_env": train_env,
                }
            )
            write_json_atomic(cache, rows)
    return rows


def alergia_study(train_env: str, seed: int, layout: RunLayout) -> list[dict]:
    """For several ALERGIA ``eps``: PDFA size, the trace lengths it allows, and the synthesized
    controller's exact success probability and return on every evaluation layout."""
    from automata import learn_pdfa
    from synthesis import synthesize

    cfg = layout.cfg
    demos = load_demos(layout.demos(train_env, seed), env=train_env)
    rows = []
    for eps in cfg.alergia_sweep:
        A = learn_pdfa(demos.traces, eps=eps)
        lengths = sorted({len(w) for w in A.string_probs(40)})
        for eval_env in cfg.eval_envs_for(train_env):
            emdp = EnvSpec.resolve(eval_env).mdp()
            for obj in ("likelihood", "reach"):
                syn = synthesize(emdp, A, obj)
                succ = syn.policy.expected_return(dataclasses.replace(emdp, reward_decay=0.0))
                rows.append(
                    {
                        "train_env": train_env,
                        "seed": seed,
                        "eps": eps,
                        "pdfa_states": A.n_states,
                        "trace_lengths_upto40": " ".join(map(str, lengths))
                        if len(lengths) <= 12
                        else f"{len(lengths)} lengths from {lengths[0]}",
                        "eval_env": eval_env,
                        "objective": obj,
                        "spec_value": syn.solution.value,
                        "exact_success": succ,
                        "exact_return": syn.policy.expected_return(emdp),
                        "optimal_value": emdp.optimal_value,
                    }
                )
    return rows
