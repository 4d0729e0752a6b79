"""``lfd model learn`` and ``lfd model show``: models learned from interaction."""

from __future__ import annotations

from pathlib import Path

import typer

from lfd.cli._util import choice_or_fail, emit_json, fail, spec_or_fail, unused_seed
from lfd.cli.progress import progress_bar

model_app = typer.Typer(no_args_is_help=True, help="Learn a model of an env from interaction.")


@model_app.command("learn")
def learn(
    ctx: typer.Context,
    env: str = typer.Argument(..., help="the env to explore (an env id or a layout file)"),
    steps: int = typer.Option(..., "--steps", min=1, help="environment steps of exploration (all counted)"),
    method: str = typer.Option("counts", "--method", help="counts (the system's states) or ioalergia"),
    out: Path = typer.Option(..., "--out", help="the model file (JSON)"),
    explore: str = typer.Option(
        "uniform", "--explore", help="counts: uniform, or demos (restart at their states)"
    ),
    demos: Path | None = typer.Option(None, "--demos", help="with --explore demos: a demonstrations folder"),
    alpha: float = typer.Option(0.1, "--alpha", help="counts: Dirichlet pseudo-counts per state-action pair"),
    unknown: str = typer.Option(
        "unsafe", "--unknown", help="an unvisited pair: unsafe (a lava sink) or self-loop"
    ),
    eps: float = typer.Option(0.05, "--eps", help="ioalergia: the compatibility test's confidence"),
    observe: str = typer.Option("label", "--observe", help="ioalergia: label, or label+state"),
    seed: int = typer.Option(0, "--seed", min=0),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """Explore ENV for exactly STEPS steps and learn its model (the same type as the exact one)."""
    from automata.atomic import check_output_file, json_format_is
    from envs import Explore, ExploreConfig, Prior, Unknown
    from lfd.demos import load_demos
    from lfd.models import Method, Observe, demo_restart_states, learn_model

    m = choice_or_fail(Method, method, "--method")
    # an option of the other method, given on the command line, would be ignored: refuse it
    given = {
        p for p in ("explore", "demos", "alpha", "eps", "observe")
        if getattr(ctx.get_parameter_source(p), "name", "DEFAULT") != "DEFAULT"
    }  # fmt: skip
    theirs = {Method.counts: ("eps", "observe")}.get(m, ("explore", "demos", "alpha"))
    for p in theirs:
        if p in given:
            fail(f"--{p} is not an option of --method {m.value} (it has no effect there)")
    if m is Method.counts:
        choice_or_fail(Explore, explore, "--explore")
    if "demos" in given and explore != "demos":
        fail("--demos is read only with --explore demos")
    unk = choice_or_fail(Unknown, unknown, "--unknown")
    check_output_file(out, "learned model", json_format_is("lfd-learned-model"))
    spec = spec_or_fail(env)
    if m is Method.counts:
        ex = choice_or_fail(Explore, explore, "--explore")
        if not alpha >= 0:
            fail(f"--alpha must be >= 0, got {alpha}")
        if ex is Explore.demos:
            if demos is None:
                fail("--explore demos needs --demos DIR")
            cfg = ExploreConfig(ex, restart_states=demo_restart_states(load_demos(demos), spec))
        else:
            cfg = ExploreConfig(ex)
        options = {"explore": cfg, "prior": Prior(alpha=alpha), "unknown": unk}
    else:
        if not 0 < eps <= 2:
            fail(f"--eps must be in (0, 2], got {eps}")
        options = {"eps": eps, "observe": choice_or_fail(Observe, observe, "--observe"), "unknown": unk}
    with progress_bar(f"explore {spec.short_name}", None):
        learned = learn_model(spec, steps, m, seed=seed, **options)
    learned.save(out)
    info = {
        "out": str(out),
        "env": spec.name,
        "method": m.value,
        "steps": learned.steps,
        "model_states": learned.mdp.n_states,
        "optimal_value_of_model": learned.mdp.optimal_value,
        "optimal_value_of_env": spec.mdp().optimal_value,
    }
    if json_:
        emit_json(info)
        return
    typer.echo(
        f"{m.value} model of {spec.name} from {learned.steps:,} steps: {learned.mdp.n_states} states; "
        f"its optimal value {info['optimal_value_of_model']:.4f} (the env's {info['optimal_value_of_env']:.4f}) -> {out}"
    )


@model_app.command("show")
def show(
    model: Path = typer.Argument(..., help="a model file"),
    json_: bool = typer.Option(False, "--json"),
    seed: int = unused_seed(),
) -> None:
    """What a learned model is: its env, method, steps, size and optimal value."""
    from envs import LearnedModel

    learned = LearnedModel.load(model)
    info = {
        "model": str(model),
        "env": learned.env_spec.name if learned.env_spec is not None else None,
        "method": learned.method,
        "steps": learned.steps,
        "states": learned.mdp.n_states,
        "labels": list(learned.mdp.labels),
        "optimal_value": learned.mdp.optimal_value,
        "config": learned.config,
    }
    if json_:
        emit_json(info)
        return
    for k, v in info.items():
        typer.echo(f"{k:>14}: {round(v, 4) if isinstance(v, float) else v}")
