"""``lfd compare`` and ``lfd demo`` (the main job: the environments, then the comparison)."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import typer

from lfd.cli import continues_from
from lfd.cli._util import check_address, console, episodes_at_most, fail, spec_or_fail, warn
from lfd.cli.progress import progress_bar, stage_line
from lfd.errors import error_text


def _parse_value(raw: str):
    try:
        return json.loads(raw)
    except json.JSONDecodeError:
        return raw


def parse_settings(items: list[str]) -> dict[str, dict]:
    """``METHOD.FIELD=VALUE`` items (VALUE read as JSON where it parses, else as text)."""
    out: dict[str, dict] = {}
    for it in items:
        key, sep, raw = it.partition("=")
        method, dot, fld = key.partition(".")
        if not sep or not dot or not method or not fld:
            fail(f"--set expects METHOD.FIELD=VALUE, got {it!r}")
        val = _parse_value(raw)
        out.setdefault(method, {})[fld] = tuple(val) if isinstance(val, list) else val
    return out


def compare_config(
    seeds: int,
    seed: int,
    tiny: bool,
    gail_timesteps: int | None,
    episodes: int | None,
    workers: int,
    train_env: list[str] | None,
    eval_env: list[str] | None = None,
    methods: list[str] | None = None,
    settings: list[str] | None = None,
    slip_forward: list[float] | None = None,
    failures: int = 0,
    failure_epsilon: float = 0.3,
):
    """The :class:`~lfd.experiments.compare.CompareConfig` of the command line's options."""
    from lfd.experiments.compare import TINY, CompareConfig

    for name, v, lo in (("--seeds", seeds, 1), ("--workers", workers, 1), ("--episodes", episodes, 1)):
        if v is not None and v < lo:
            fail(f"{name} must be at least {lo}, got {v}")
    kw: dict = {"seeds": tuple(range(seed, seed + seeds)), "workers": workers}
    if failures < 0:
        fail(f"--failures must be at least 0, got {failures}")
    if not 0.0 <= failure_epsilon <= 1.0:
        fail(f"--failure-epsilon must be in [0, 1], got {failure_epsilon}")
    kw.update(n_failures=failures, failure_epsilon=failure_epsilon)
    if tiny:
        kw.update(TINY)
    if train_env:
        kw["train_envs"] = tuple(spec_or_fail(e) and e for e in train_env)
        kw["risk_train_envs"] = kw["train_envs"][:1]
    if slip_forward:
        bad = [v for v in slip_forward if not 0.0 <= v <= 1.0]
        if bad:
            fail(f"--slip-forward must be in [0, 1], got {bad[0]}")
        kw["slip_forward"] = tuple(dict.fromkeys(slip_forward))
    if eval_env:
        kw["eval_envs"] = tuple(spec_or_fail(e) and e for e in eval_env)
    elif train_env:
        kw["eval_envs"] = tuple(dict.fromkeys([*kw["train_envs"], *CompareConfig().eval_envs]))
    if methods:
        kw["methods"] = tuple(methods)
    merged = {m: dict(v) for m, v in kw.get("settings", CompareConfig().settings).items()}
    if gail_timesteps is not None:
        merged.setdefault("gail", {})["total_timesteps"] = gail_timesteps
    given = parse_settings(settings or [])
    for m, v in given.items():
        merged.setdefault(m, {}).update(v)
    kw["settings"] = merged
    try:
        cfg = CompareConfig(**kw)
        if episodes is not None:
            cfg = dataclasses.replace(cfg, eval_episodes=episodes)
    except KeyError as e:
        fail(error_text(e))
    except (ValueError, TypeError) as e:
        fail(f"the comparison's settings: {e}")
    # a bad setting fails here, before anything runs: of every method that runs, and of every
    # method named by --set, run or not (a typo there is a mistake, even if harmless)
    for m in dict.fromkeys([*cfg.methods, *given]):
        try:
            cfg.method_config(m)
        except (ValueError, TypeError) as e:
            where = f"--set {m}.KEY=VALUE" if m in given else "--tiny or the defaults"
            fail(f"{m}'s settings ({where}): {e}")
    return cfg


def _stage_reporter():
    """One line per finished stage on stderr when stderr is no terminal (a log, CI, a pipe), where
    a terminal shows the progress bar; stdout stays for the results (and ``--json``)."""
    if sys.stderr.isatty():
        return None

    def on_stage(stage) -> None:
        print(stage_line(stage), file=sys.stderr, flush=True)

    return on_stage


def compare(
    out: Path = typer.Option(Path("runs/compare"), "--out"),
    seeds: int = typer.Option(3, "--seeds", help="number of seeds"),
    seed: int = typer.Option(0, "--seed", min=0, help="first seed"),
    tiny: bool = typer.Option(False, "--tiny", help="a tiny budget (for tests and a quick look)"),
    gail_timesteps: int | None = typer.Option(None, "--gail-timesteps", help="GAIL's step budget"),
    episodes: int | None = typer.Option(
        None, "--episodes", callback=episodes_at_most, help="evaluation episodes per policy and layout"
    ),
    workers: int = typer.Option(2, "--workers"),
    train_env: list[str] | None = typer.Option(
        None, "--train-env", help="training layout(s); repeat for several"
    ),
    eval_env: list[str] | None = typer.Option(
        None, "--eval-env", help="evaluation layout(s); repeat for several"
    ),
    method: list[str] | None = typer.Option(
        None, "--method", help="method(s) to run (default: every registered one)"
    ),
    set_: list[str] | None = typer.Option(
        None, "--set", help="a method's setting, METHOD.FIELD=VALUE; repeatable"
    ),
    slip_forward: list[float] | None = typer.Option(
        None, "--slip-forward", help="risk setting(s); repeat for several (default 0, 0.1, 0.2; --tiny: 0)"
    ),
    failures: int = typer.Option(
        0,
        "--failures",
        help="also record this many failing episodes of the expert per pipeline, labelled rejected "
        "(only synthesis-reach-negatives and synthesis-reach-edsm learn from them)",
    ),
    failure_epsilon: float = typer.Option(
        0.3, "--failure-epsilon", help="the failures' random-action probability (1: a random policy)"
    ),
    ray: bool = typer.Option(False, "--ray", help="run the pipelines as Ray tasks on this machine"),
    address: str | None = typer.Option(None, "--address", help="run the pipelines on this Ray cluster"),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """The whole comparison, on the training layouts and shifted ones.

    The expert, its demonstrations, and every registered method that learns from them (GAIL,
    MCE-IRL, BC, ALERGIA + synthesis, ...), evaluated exactly on every layout."""
    from automata.atomic import check_output_dir
    from lfd.experiments.compare import run_compare
    from lfd.experiments.pipeline import FINISHED

    cfg = compare_config(
        seeds,
        seed,
        tiny,
        gail_timesteps,
        episodes,
        workers,
        train_env,
        eval_env,
        method,
        set_,
        slip_forward,
        failures,
        failure_epsilon,
    )
    check_address(address)
    check_output_dir(out, "comparison results", ("config.json", "results.md"))
    on_stage = _stage_reporter()
    with progress_bar("compare pipelines", len(cfg.pipelines())) as bar:
        done = [0]

        def tick(stage) -> None:
            if on_stage is not None:
                on_stage(stage)
            if stage.stage == FINISHED:
                done[0] += 1
                bar(done[0])

        continues_from(out, None)  # its finished pipelines are read back
        res = run_compare(
            cfg, out, on_stage=tick, backend="ray" if ray or address else "pool", address=address
        )
    for w in res["warnings"]:
        warn(w)
    if json_:
        keys = ("rows", "transfer", "warnings", "wall_time_s", "out")
        typer.echo(json.dumps({k: res[k] for k in keys}, indent=2))
        return
    typer.echo((Path(out) / "results.md").read_text())
    typer.echo(
        f"wrote {out}/results.md, results.csv, results.json, transfer.csv, alergia.csv, demo_sizes.csv "
        f"and {out}/plots/"
    )


def demo(
    out: Path = typer.Option(Path("runs/compare"), "--out"),
    seed: int = typer.Option(0, "--seed", min=0, help="first seed"),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """The main job: the environments, then the full comparison with its default settings."""
    from rich.table import Table

    from envs import ENV_IDS
    from lfd.cli.env import env_summary

    rows = [env_summary(e) for e in ENV_IDS]
    if not json_:
        t = Table(title="Labeled slippery gridworlds (exact tabular model)")
        for col in ("env_id", "n_states", "labels", "horizon", "slip", "optimal_value"):
            t.add_column(col)
        for r in rows:
            t.add_row(
                r["env_id"],
                str(r["n_states"]),
                " ".join(r["labels"]),
                str(r["horizon"]),
                str(r["slip"]),
                f"{r['optimal_value']:.4f}",
            )
        console().print(t)
        sys.stdout.flush()
    # every option of `lfd compare` at its default (read from its signature, so that an option
    # added there never reaches this call as a typer OptionInfo), then the demo's own
    import inspect

    defaults = {
        name: getattr(p.default, "default", p.default)
        for name, p in inspect.signature(compare).parameters.items()
    }
    compare(**{**defaults, "out": out, "seed": seed, "json_": json_})
