"""``lfd imitate METHOD``: one sub-command per registered method that learns from
demonstrations, with one option per field of the method's config (its help text is the
field's documentation), so ``lfd imitate gail --help`` lists GAIL's settings."""

from __future__ import annotations

import dataclasses
import enum
import inspect
import types
import typing
from pathlib import Path

import typer

from lfd.cli._util import check_counts, episodes_at_most, fail, spec_or_fail, warn
from lfd.cli.progress import TrainRun, train_and_report
from lfd.errors import error_text


def _tuple_of_ints(value):
    if value is None or isinstance(value, tuple):
        return value
    try:
        return tuple(int(x) for x in str(value).replace(" ", "").split(",") if x)
    except ValueError:
        raise typer.BadParameter(f"expected comma-separated integers, got {value!r}") from None


def _number_or_word(number: type):
    """A callback reading ``"0.05"`` as ``number("0.05")`` and any other word as itself."""

    def read(value):
        if value is None or not isinstance(value, str):
            return value
        try:
            return number(value)
        except ValueError:
            return value

    return read


def config_parameters(config_cls, settings: dict) -> list[inspect.Parameter]:
    """A typer option per dataclass field: its type, default (the entry's setting where there
    is one) and help; a field's ``metadata["flag"]`` names a boolean's two forms and
    ``metadata["aliases"]`` extra option names."""
    hints = typing.get_type_hints(config_cls)
    params = []
    for f in dataclasses.fields(config_cls):
        typ = hints[f.name]
        default = settings.get(f.name, f.default)
        extra: dict = {}
        if typing.get_origin(typ) in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(typ) if a is not type(None)]
            numeric = [a for a in args if a in (int, float)]
            if str in args and numeric:  # a number or a word ("auto", "episode"): read as given
                typ, extra = str, {"callback": _number_or_word(numeric[0])}
                default = None if default is None else str(default)
            else:
                typ = args[0]
        name = "--" + f.name.replace("_", "-")
        help_ = f.metadata.get("help", "")
        decls = [name, *f.metadata.get("aliases", ())]
        if typ is bool:
            decls = [f.metadata.get("flag", f"{name}/--no-{f.name.replace('_', '-')}")]
        elif isinstance(typ, type) and issubclass(typ, enum.Enum):
            default = typ(default) if default is not None else None
        elif typing.get_origin(typ) is tuple:
            typ, extra = str, {"callback": _tuple_of_ints}
            default = ",".join(map(str, default)) if isinstance(default, tuple) else default
            help_ += " (comma-separated)"
        elif typing.get_origin(typ) is typing.Literal:
            choices = typing.get_args(typ)
            typ = str
            help_ += f" ({' or '.join(map(str, choices))})"
        elif typ not in (int, float, str):
            typ = str
        if default is None:
            typ = typ | None
        opt = typer.Option(default, *decls, help=help_, show_default=True, **extra)
        params.append(inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=opt, annotation=typ))
    return params


def _run(
    method: str,
    config_fields: list[str],
    demos_dir: Path,
    env,
    out,
    seed,
    episodes,
    resume,
    json_,
    overwrite,
    **values,
):
    from lfd import learners
    from lfd.demos import DemosError, load_demos

    entry = learners.get(method)
    learner = entry.learner()
    check_counts(None, episodes)
    try:
        demos = load_demos(demos_dir, env=spec_or_fail(env) if env else None)
    except DemosError as e:
        fail(error_text(e))
    spec = demos.env
    if spec.mdp().optimal_value == 0.0:
        warn(f"{spec.name}: the goal cannot be reached within {spec.max_steps} steps (optimal value 0)")
    try:
        config = entry.config(**{k: values[k] for k in config_fields})
    except (ValueError, TypeError) as e:
        fail(f"{method}: {e}")

    def summary(res, m: dict) -> str:
        ev = res.evaluation
        if ev is None:
            return (
                f"{method} -> {out}: {res.env_interactions:,} env steps, "
                f"{res.wall_time_s:.1f}s (no evaluation)"
            )
        ex = (
            f"; exact: return {ev.exact_value:.4f}, success {ev.exact_success:.1%}, lava {ev.exact_lava:.1%}"
            if ev.exact_value is not None
            else ""
        )
        return (
            f"{method} -> {out}: return {ev.mean_return:.4f} +- {ev.return_se:.4f} "
            f"(optimal {ev.optimal_value:.4f}); success {ev.success_rate:.1%}, lava {ev.lava_rate:.1%}, "
            f"steps {ev.mean_steps:.1f}{ex}; "
            f"{res.env_interactions:,} env steps, {res.wall_time_s:.1f}s"
        )

    run = TrainRun(out=out, seed=seed, episodes=episodes, resume=resume, overwrite=overwrite, json_=json_)
    train_and_report(learner, f"{method} {spec.short_name}", demos, spec, config, summary, run)


def method_command(method: str):
    """The command function of ``method``: common options, then one per config field."""
    from lfd import learners

    entry = learners.get(method)
    learner = entry.learner()
    P = inspect.Parameter
    common = [
        P(
            "demos_dir",
            P.POSITIONAL_OR_KEYWORD,
            annotation=Path,
            default=typer.Argument(..., help="demonstrations folder (from `lfd demos record`)"),
        ),
        P(
            "env",
            P.KEYWORD_ONLY,
            annotation=str | None,
            default=typer.Option(
                None, "--env", help="env id or layout file (default: the demonstrations' own)"
            ),
        ),
        P("out", P.KEYWORD_ONLY, annotation=Path, default=typer.Option(..., "--out", help="output folder")),
        P("seed", P.KEYWORD_ONLY, annotation=int, default=typer.Option(0, "--seed", min=0)),
        P(
            "episodes",
            P.KEYWORD_ONLY,
            annotation=int,
            default=typer.Option(500, "--episodes", callback=episodes_at_most, help="evaluation episodes"),
        ),
        P(
            "resume",
            P.KEYWORD_ONLY,
            annotation=bool,
            default=typer.Option(True, "--resume/--no-resume", help="continue from checkpoints in OUT"),
        ),
        P("json_", P.KEYWORD_ONLY, annotation=bool, default=typer.Option(False, "--json", help="print JSON")),
        P(
            "overwrite",
            P.KEYWORD_ONLY,
            annotation=bool,
            default=typer.Option(False, "--overwrite", help="replace a run of other settings in OUT"),
        ),
    ]
    cfg_params = config_parameters(learner.Config, dict(entry.settings))
    names = [p.name for p in cfg_params]
    clash = {p.name for p in common} & set(names)
    if clash:
        raise RuntimeError(f"{method}: config fields {sorted(clash)} clash with the common options")

    def command(**kw):
        _run(method, names, **kw)

    command.__signature__ = inspect.Signature([*common, *cfg_params])
    command.__doc__ = (
        f"{learner.summary[:1].upper()}{learner.summary[1:]}. Learns from the demonstrations in DEMOS_DIR."
    )
    return command


def build_app() -> typer.Typer:
    """``lfd imitate``: a sub-command per registered method that learns from demonstrations."""
    from lfd import learners

    app = typer.Typer(
        no_args_is_help=True,
        help="Learn a policy from demonstrations with any registered method (`lfd imitate METHOD --help`).",
    )
    for name in learners.names():
        learner = learners.get(name).learner()
        if learner.uses_demos:
            app.command(name, short_help=learner.summary)(method_command(name))
    return app


imitate_app = build_app()
