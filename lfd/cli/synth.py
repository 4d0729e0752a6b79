"""``lfd synth`` and ``lfd evaluate``."""

from __future__ import annotations

import dataclasses
import json
import time as time_module
from pathlib import Path

import typer

from lfd.cli._util import choice_or_fail, episodes_at_most, fail, placed_or_fail, spec_or_fail, warn
from lfd.cli.progress import progress_bar


def synth(
    env_id: str = typer.Argument(..., help="env id or layout file"),
    spec: Path = typer.Argument(..., help="a PDFA from `lfd spec learn` (or a hand-written spec)"),
    objective: str = typer.Option("likelihood", "--objective", help="likelihood or reach"),
    horizon: str = typer.Option(
        "episode", "--horizon", help="step bound: episode (the env's max_steps), unbounded, or a number"
    ),
    time_delta: float | None = typer.Option(
        None, "--time-delta", help="value time: the fastest policy within DELTA of the best probability"
    ),
    time_weight: float | None = typer.Option(
        None, "--time-weight", help="value time: maximise P + WEIGHT * return of accepted runs"
    ),
    pareto: Path | None = typer.Option(
        None, "--pareto", help="also compute the front of P(accept) against return: DIR/front.csv, front.png"
    ),
    points: int = typer.Option(10, "--points", help="weights of the --pareto grid (the extremes included)"),
    point: int | None = typer.Option(
        None, "--point", help="with --pareto: save the controller of this point"
    ),
    out: Path = typer.Option(..., "--out", help="the controller (policy.json)"),
    model: Path | None = typer.Option(
        None, "--model", help="plan on this learned model (`lfd model learn`) instead of the exact one"
    ),
    export_prism: Path | None = typer.Option(
        None, "--export-prism", help="also write the product as PRISM (+ .props)"
    ),
    export_dot: Path | None = typer.Option(
        None, "--export-dot", help="also write the product as DOT (small products)"
    ),
    tol: float = typer.Option(1e-10, "--tol"),
    max_iter: int = typer.Option(100_000, "--max-iter"),
    strict: bool = typer.Option(False, "--strict", help="fail when the spec cannot be satisfied (value 0)"),
    seed: int = typer.Option(
        0, "--seed", min=0, help="unused: synthesis is deterministic (kept for a uniform CLI)"
    ),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """Compose the MDP with a specification and synthesize a controller by value iteration.

    By default the objective is bounded by the episode's horizon, so the predicted value is the
    probability within the episode, and the controller achieves it: the output shows both, the
    achieved ones computed exactly on the model."""
    from automata import load_spec
    from automata.atomic import DOT, check_output_dir, check_output_file, json_format_is, text_starts_with
    from lfd.learners.synthesis import parse_horizon, product_manifest, time_objective
    from synthesis import Objective, pareto_front, plot_front, synthesize, write_front_csv
    from synthesis.export import product_to_dot, to_prism
    from synthesis.policy import FORMAT_NAME

    obj = choice_or_fail(Objective, objective, "--objective")
    try:
        hz = parse_horizon(horizon)
        time = time_objective(time_delta, time_weight)
    except ValueError as e:
        fail(f"--horizon/--time-*: {e}")
    if max_iter < 1:
        fail(f"--max-iter must be at least 1, got {max_iter}")
    if not tol > 0:
        fail(f"--tol must be more than 0, got {tol}")
    if export_prism is not None and (
        export_prism.suffix == ".props" or export_prism.resolve() == out.resolve()
    ):
        fail(f"--export-prism {export_prism}: the model and its .props file need a path of their own")
    if point is not None and pareto is None:
        fail("--point picks a point of the front; give --pareto DIR too")
    if points < 2:
        fail(f"--points must be at least 2 (the two extremes), got {points}")
    if (time is not None or pareto is not None) and hz == "unbounded":
        fail("--time-delta, --time-weight and --pareto need a bounded horizon, not --horizon unbounded")
    check_output_file(out, "product policy", json_format_is(FORMAT_NAME))
    if export_prism:
        check_output_file(export_prism, "PRISM model", text_starts_with("//"))
        check_output_file(  # its property file: one line, "Pmax=? [ F ... ]"
            export_prism.with_suffix(".props"), "PRISM property", text_starts_with("Pmax=? [ F")
        )
    if export_dot:
        check_output_file(export_dot, "DOT file", DOT)
    if pareto:
        check_output_dir(pareto, "Pareto fronts", "front.csv")
    spec_env = spec_or_fail(env_id)
    mdp = spec_env.mdp()
    pdfa = load_spec(spec)
    if model is not None:
        if pareto is not None or export_prism or export_dot:
            fail(
                "--model plans on a learned model; --pareto, --export-prism and --export-dot need the exact one"
            )
        _synth_on_model(model, spec, spec_env, pdfa, obj, hz, time, out, strict, json_)
        return
    t0 = time_module.perf_counter()
    syn = synthesize(mdp, pdfa, obj, horizon=hz, tol=tol, max_iter=max_iter, env=spec_env.name, time=time)
    if export_dot and syn.product.n_states > DOT_MAX_STATES:
        fail(
            f"--export-dot: the product has {syn.product.n_states} states; DOT is for at most {DOT_MAX_STATES}"
        )
    pol = syn.policy
    front_rows = None
    if pareto is not None:
        front = pareto_front(mdp, pdfa, obj, horizon=hz, weights=points, product=syn.product)
        front_rows = front.rows()
        if point is not None:
            if not 0 <= point < len(front.points):
                fail(
                    f"--point must be in 0..{len(front.points) - 1} (the front has {len(front.points)} points)"
                )
            pol = front.controller(point, env=spec_env.name)
    secs = time_module.perf_counter() - t0
    if pol.value == 0.0:
        msg = f"the spec {spec} cannot be satisfied on {spec_env.name} (value 0): the controller acts blindly"
        if strict:
            fail(msg)
        warn(msg)
    loop = pol.closed_loop(mdp)
    pol.meta.update(spec=str(spec))
    method = f"synthesis-{obj.value}"
    pol.name = method
    pol.manifest = product_manifest(method, spec_env, obj.value, hz, time).to_dict()
    pol.save(out)
    info = {
        "env": spec_env.name,
        "spec": str(spec),
        "out": str(out),
        **syn.summary(),
        "seconds": secs,
        "predicted_value": pol.value,
        "achieved": loop.to_dict(),
        "optimal_value": mdp.optimal_value,
    }
    if export_prism:
        to_prism(syn.product, export_prism, horizon=syn.solution.horizon)
        info["prism"] = str(export_prism)
    if export_dot:
        product_to_dot(syn.product, export_dot, max_states=DOT_MAX_STATES)
        info["dot"] = str(export_dot)
    if pareto is not None:
        write_front_csv(front, pareto / "front.csv")
        plot_front(
            front,
            pareto / "front.png",
            optimal_return=mdp.optimal_value,
            title=f"{method} on {spec_env.short_name}",
        )
        info["pareto"] = {"dir": str(pareto), "points": front_rows, "saved_point": point}
    if json_:
        typer.echo(json.dumps(info, indent=2))
        return
    horizon_text = "unbounded" if syn.solution.horizon is None else f"within {syn.solution.horizon} steps"
    typer.echo(
        f"{obj.value} ({horizon_text}): predicted value {pol.value:.6g}; product {info['product_states']:,} states, "
        f"{info['product_transitions']:,} transitions ({secs:.2f}s) -> {out}"
    )
    typer.echo(
        f"achieved (exact, one episode): P(accept) {loop.p_accept:.6g}, success {loop.p_goal:.4f}, "
        f"lava {loop.p_lava:.4f}, time limit {loop.p_truncated:.4f}; return {loop.expected_return:.4f} "
        f"(optimal {mdp.optimal_value:.4f}), {loop.expected_steps:.1f} steps"
    )
    if front_rows is not None:
        typer.echo(f"Pareto front ({len(front_rows)} points) -> {pareto}/front.csv, front.png")
        for i, r in enumerate(front_rows):
            mark = " <- saved" if i == point else ""
            typer.echo(
                f"  {i}: weight {r['weight']:.3f}  P(accept) {r['p_accept']:.4f}  return {r['accepted_return']:.4f}{mark}"
            )


DOT_MAX_STATES = 200


def _synth_on_model(model, spec, spec_env, pdfa, obj, hz, time, out, strict, json_) -> None:
    """``lfd synth --model``: plan on a learned model, report predicted against achieved (exact, on
    the env's true model), save the controller for the system (frozen: it is the model's)."""
    from envs import LearnedModel
    from lfd.learners.synthesis import product_manifest
    from lfd.models import synthesize_on_model, system_policy
    from lfd.policies import Transfer

    learned = LearnedModel.load(model)
    own = learned.env_spec
    if own is None or own.sha256 != spec_env.sha256:
        fail(f"{model} is a model of {own.name if own else 'an unknown system'}, not of {spec_env.name}")
    syn, gap = synthesize_on_model(
        learned, pdfa, obj, true_mdp=spec_env.mdp(), horizon=hz, time=time, env=spec_env.name
    )
    if syn.policy.value == 0.0:
        msg = f"the spec {spec} cannot be satisfied on the model {model} (value 0)"
        if strict:
            fail(msg)
        warn(msg)
    pol = system_policy(syn.policy, learned)
    method = f"synthesis-{obj.value}"
    pol.name = method
    kind = "tracked-product" if hasattr(pol, "learned") else "product"
    manifest = product_manifest(method, spec_env, obj.value, hz, time)
    extra = {
        **manifest.extra,
        "model": str(model),
        "model_steps": learned.steps,
        "model_method": learned.method,
    }
    manifest = dataclasses.replace(manifest, kind=kind, transfer=Transfer.frozen, extra=extra)
    (pol.policy if kind == "tracked-product" else pol).manifest = manifest.to_dict()
    pol.save(out)
    row = gap.row()
    info = {
        "env": spec_env.name,
        "spec": str(spec),
        "model": str(model),
        "out": str(out),
        "model_steps": learned.steps,
        **row,
    }
    if json_:
        typer.echo(json.dumps(info, indent=2))
        return
    typer.echo(
        f"{obj.value} on the {learned.method} model ({learned.steps:,} steps): predicted P(success) "
        f"{row['predicted_success']:.4f}, achieved {row['achieved_success']:.4f} (gap {row['success_gap']:+.4f}); "
        f"P(lava) predicted {row['predicted_lava']:.4f}, achieved {row['achieved_lava']:.4f} -> {out}"
    )


def evaluate_cmd(
    policy: str = typer.Argument(..., help="a saved policy (policy.json, a policy folder) or oracle:ENV"),
    env_id: str | None = typer.Option(
        None, "--env", help="env id or layout file (default: the policy's own)"
    ),
    episodes: int = typer.Option(500, "--episodes", callback=episodes_at_most),
    seed: int = typer.Option(0, "--seed", min=0),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """Evaluate a policy: exactly through the model, and by Monte Carlo in the MiniGrid env.

    A policy made for another layout runs there unchanged if its method is a frozen policy whose
    observation fits, and is replanned if its method replans (synthesis); stderr says which."""
    from lfd.evaluation import evaluate

    if episodes < 1:
        fail(f"--episodes must be at least 1, got {episodes}")
    placed, spec = placed_or_fail(policy, env_id)
    pol = placed.policy
    with progress_bar(f"evaluate {getattr(pol, 'name', 'policy')}", episodes) as bar:
        res = evaluate(pol, spec, episodes=episodes, seed=seed, progress=bar)
    d = {**res.to_dict(), "replanned": placed.replanned}
    if json_:
        typer.echo(json.dumps(d, indent=2))
        return
    ex = "n/a" if res.exact_value is None else f"{res.exact_value:.4f}"
    typer.echo(
        f"{res.policy} on {spec.name}, {episodes} episodes: return {res.mean_return:.4f} +- {res.return_se:.4f} "
        f"(exact {ex}, optimal {res.optimal_value:.4f}); success {res.success_rate:.1%}, lava {res.lava_rate:.1%}, "
        f"steps {res.mean_steps:.1f}"
    )
