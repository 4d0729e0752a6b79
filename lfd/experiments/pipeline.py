"""One training layout and seed of the comparison: the expert, its demonstrations, every
method trained on them, and every policy evaluated on every evaluation layout.

Frozen policies run unchanged where their observation fits; methods that replan
(synthesis) compose what they learned with the new layout's model and plan again;
a policy that cannot run on a layout gives a row with status ``cannot run: why``.
Every step is cached in the folders of :class:`~lfd.experiments.layout.RunLayout`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from automata.atomic import write_json_atomic
from envs import EnvSpec
from lfd import learners
from lfd.demos import load_demos, record_demos, record_failures, save_demos
from lfd.evaluation import evaluate
from lfd.experiments.layout import RunLayout, read_cache
from lfd.experiments.report import EVAL_FIELDS, OK
from lfd.learners.base import METRICS_FILE, TrainResult
from lfd.policies import PolicyError, policy_for_env


@dataclass(frozen=True)
class Stage:
    """A finished step of a pipeline, for progress lines."""

    train_env: str
    seed: int
    stage: str
    seconds: float
    cached: bool


Report = Callable[[Stage], None]
FINISHED = "finished"


def train_cell(layout: RunLayout, method: str, train_env: str, seed: int, demos) -> TrainResult:
    """Train ``method`` into its cell folder unless it is there; return its result."""
    out = layout.method(train_env, seed, method)
    if not (out / METRICS_FILE).exists():
        entry = learners.get(method)
        entry.learner().train(
            demos,
            train_env,
            entry.config(**layout.cfg.settings.get(method, {})),
            seed=seed,
            out=out,
            eval_episodes=layout.cfg.train_eval_episodes,
        )
    return TrainResult.read(out)


FIDELITY_SAMPLES = 1000


def eval_row(
    layout: RunLayout,
    method: str,
    res: TrainResult,
    train_env: str,
    eval_env: str,
    seed: int,
    reference: Callable[[], list] | None = None,
) -> dict:
    """Evaluate ``method`` (trained on ``train_env``) on ``eval_env``; cached.

    On the training layout the row also gets ``fidelity_tv``: the total variation between the
    method's label-trace distribution and the demonstrator's (``reference()``, sampled through
    the model, :data:`FIDELITY_SAMPLES` traces each)."""
    cache = layout.evaluation(train_env, seed, method, eval_env)
    hit = read_cache(
        cache,
        lambda d: (
            isinstance(d, dict)
            and isinstance(d.get("status"), str)
            and (d["status"] != OK or set(EVAL_FIELDS) <= set(d))
        ),
    )
    if hit is None:
        t0 = time.perf_counter()
        unloadable = False  # the policy's files cannot be read: not cached (they may be repaired)
        try:
            learner = learners.get(method).learner()
            try:
                loaded = learner.load(layout.method(train_env, seed, method))
            except PolicyError:
                unloadable = True
                raise
            placed = policy_for_env(loaded, eval_env)
        except PolicyError as e:
            reason = str(e).split(": ", 1)[-1]
            hit = {"status": reason, "optimal_value": EnvSpec.resolve(eval_env).mdp().optimal_value}
        else:
            replan_s = time.perf_counter() - t0
            ev = evaluate(placed.policy, eval_env, episodes=layout.cfg.eval_episodes, seed=20_000 + seed)
            fidelity = None
            if reference is not None and eval_env == train_env:
                from lfd.rollout import model_traces, total_variation

                mdp = EnvSpec.resolve(eval_env).mdp()
                fidelity = total_variation(
                    model_traces(placed.policy, mdp, FIDELITY_SAMPLES, seed=30_000 + seed), reference()
                )
            hit = {
                **ev.to_dict(),
                "fidelity_tv": fidelity,
                "status": OK,
                "replanned": placed.replanned,
                "replan_seconds": replan_s,
                "replan_env_interactions": placed.env_interactions,
                # a product policy's predicted value (its objective at the start); None for others
                "predicted_value": getattr(placed.policy, "value", None),
            }
        if not unloadable:
            write_json_atomic(cache, hit)
    row = {k: hit.get(k) for k in EVAL_FIELDS}
    wall = res.wall_time_s + (hit.get("replan_seconds", 0.0) if hit.get("replanned") else 0.0)
    return {
        "method": method,
        "train_env": train_env,
        "eval_env": eval_env,
        "seed": seed,
        **row,
        "env_interactions": res.env_interactions + int(hit.get("replan_env_interactions") or 0),
        "demonstrations": res.demonstrations,
        "wall_time_s": wall,
        "predicted_value": hit.get("predicted_value"),
        "fidelity_tv": hit.get("fidelity_tv"),
    }


def run_pipeline(train_env: str, seed: int, layout: RunLayout, report: Report | None = None) -> dict:
    """Train everything on ``train_env`` with ``seed`` and evaluate it everywhere (cached).

    Returns ``{"rows": [...], "dir": pipeline folder}``.
    """
    from lfd.learners._sb3 import set_torch_threads

    set_torch_threads(1)
    cfg = layout.cfg

    def stage(name: str, fn: Callable[[], Any], done: Path) -> Any:
        cached = done.exists()
        t0 = time.perf_counter()
        out = fn()
        if report is not None:
            report(Stage(train_env, seed, name, time.perf_counter() - t0, cached))
        return out

    t_all = time.perf_counter()
    results: dict[str, TrainResult] = {}
    expert_dir = layout.expert(train_env, seed)
    results[cfg.expert] = stage(
        cfg.expert, lambda: train_cell(layout, cfg.expert, train_env, seed, None), expert_dir / METRICS_FILE
    )
    demos_dir = layout.demos(train_env, seed)

    def demos_stage():
        if not (demos_dir / "meta.json").exists():
            expert = learners.get(cfg.expert).learner().load(expert_dir).policy
            demos = record_demos(expert, train_env, n=cfg.n_demos, seed=seed)
            if cfg.n_failures:
                fails = record_failures(
                    expert, train_env, cfg.n_failures, cfg.failure_epsilon, seed=seed + cfg.n_demos
                )
                demos = demos.concat(fails)
            save_demos(demos, demos_dir)
        return load_demos(demos_dir, env=train_env)

    demos = stage("demonstrations", demos_stage, demos_dir / "meta.json")
    for method in cfg.methods:
        if method == cfg.expert:
            continue
        done = layout.method(train_env, seed, method) / METRICS_FILE
        results[method] = stage(method, lambda m=method: train_cell(layout, m, train_env, seed, demos), done)
    cache: dict = {}

    def reference() -> list:
        """The demonstrator's label traces on the training layout (sampled once, on demand)."""
        if "traces" not in cache:
            from lfd.rollout import model_traces

            expert = learners.get(cfg.expert).learner().load(expert_dir).policy
            mdp = EnvSpec.resolve(train_env).mdp()
            cache["traces"] = model_traces(expert, mdp, FIDELITY_SAMPLES, seed=40_000 + seed)
        return cache["traces"]

    rows = []
    for eval_env in cfg.eval_envs_for(train_env):
        t0 = time.perf_counter()
        rows += [eval_row(layout, m, res, train_env, eval_env, seed, reference) for m, res in results.items()]
        if report is not None:
            report(Stage(train_env, seed, f"evaluation on {eval_env}", time.perf_counter() - t0, False))
    if report is not None:
        report(Stage(train_env, seed, FINISHED, time.perf_counter() - t_all, False))
    return {
        "rows": rows,
        "dir": str(layout.pipeline(train_env, seed)),
        "train_env": train_env,
        "seed": seed,
        "expert_fraction": results[cfg.expert].info.get("fraction_of_optimal"),
    }
