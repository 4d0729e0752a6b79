"""``lfd demos record``: demonstrations of a policy."""

from __future__ import annotations

from pathlib import Path

import typer

from lfd.cli._util import emit_json, fail, placed_or_fail, warn
from lfd.cli.progress import progress_bar

demos_app = typer.Typer(no_args_is_help=True, help="Record demonstrations.")


@demos_app.command("record")
def record(
    policy: str = typer.Argument(
        ..., help="a saved policy (e.g. the folder of `lfd expert train`), or 'oracle'"
    ),
    n: int = typer.Option(100, "--n", "-n", help="number of demonstrations (per layout, on several)"),
    out: Path = typer.Option(..., "--out", help="demonstrations folder"),
    env: list[str] | None = typer.Option(
        None,
        "--env",
        help="env id or layout file (default: the policy's own); repeat it, or give a range, "
        "generated:NAME:FIRST-LAST (NAME a family such as train, FIRST-LAST a range such as 0-99), for demonstrations on several layouts (the oracle of each layout, or "
        "the policy placed on each), the layout recorded per trajectory",
    ),
    seed: int = typer.Option(0, "--seed", min=0),
    failures: int = typer.Option(
        0, "--failures", min=0, help="also record this many failing episodes, labelled rejected"
    ),
    epsilon: float = typer.Option(
        0.3,
        "--epsilon",
        min=0.0,
        max=1.0,
        help="the failures' random-action probability (1: a random policy)",
    ),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """Record N demonstrations in imitation's format, JSON Lines and Abbadingo."""
    from lfd.demos import check_demos_out, record_demos, record_failures, save_demos

    if n < 1:
        fail(f"--n must be at least 1, got {n}")
    if not 0.0 <= epsilon <= 1.0:  # typer's range lets nan through
        fail(f"--epsilon must be in [0, 1], got {epsilon}")
    check_demos_out(out)
    names = _env_names(env)
    if len(names) > 1:
        if failures:
            fail("--failures records the failures of one layout; give one --env")
        _record_layouts(policy, names, n, out, seed, json_)
        return
    env = names[0] if names else None
    if policy == "oracle":
        if env is None:
            fail("'oracle' needs --env ENV (an env id or a layout file)")
        policy = f"oracle:{env}"
    placed, spec = placed_or_fail(policy, env)
    pol = placed.policy
    with progress_bar(f"demos {spec.short_name}", n) as bar:
        demos = record_demos(pol, spec, n=n, seed=seed, progress=bar)
    if failures:
        with progress_bar(f"failures {spec.short_name}", failures) as bar:
            fails = record_failures(pol, spec, failures, epsilon, seed=seed + n, progress=bar)
        save_demos(demos.concat(fails), out)
    else:
        save_demos(demos, out)
    info = {
        "out": str(out),
        "env_id": spec.name,
        "n": n,
        "seed": seed,
        "policy": pol.name,
        "success_rate": sum(lab[-1] == "atGoal" for lab in demos.labels) / n,
        "mean_return": float(sum(float(r.sum()) for r in demos.rewards) / n),
        "mean_length": sum(len(a) for a in demos.actions) / n,
        "files": ["trajectories/", "traces.jsonl", "traces.abbadingo", "meta.json"],
    }
    if failures:
        info.update(failures=failures, epsilon=epsilon, failure_episodes_run=fails.meta["episodes_run"])
    if info["success_rate"] == 0:
        warn(f"none of the {n} demonstrations of {pol.name} on {spec.name} reached the goal")
    if json_:
        emit_json(info)
        return
    typer.echo(
        f"recorded {n} demonstrations of {pol.name} on {spec.name} -> {out} "
        f"(success {info['success_rate']:.0%}, mean return {info['mean_return']:.4f}, "
        f"mean length {info['mean_length']:.1f})"
        + (f", and {failures} failures (epsilon {epsilon:g}) as rejected traces" if failures else "")
    )


def _env_names(env: list[str] | None) -> list[str]:
    """The ``--env`` values with ranges (``generated:train:0-99``) and commas expanded."""
    import envs

    if not env:
        return []
    try:
        return envs.expand_env_names(list(env))
    except envs.LayoutError as e:
        fail(str(e))


def _record_layouts(policy: str, names: list[str], n: int, out: Path, seed: int, json_: bool) -> None:
    """``n`` demonstrations on each layout of ``names`` into one folder (:func:`lfd.demos.record_layout_demos`)."""
    from lfd.cli._util import loaded_or_fail, spec_or_fail
    from lfd.demos import record_layout_demos, save_demos
    from lfd.policies import PolicyError, oracle_policy, policy_for_env

    specs = [spec_or_fail(x) for x in names]
    if policy == "oracle":
        make = lambda sp: oracle_policy(sp.mdp())  # noqa: E731 (each layout's own optimum)
    else:
        loaded = loaded_or_fail(policy)

        def make(sp):
            try:
                return policy_for_env(loaded, sp).policy
            except PolicyError as e:
                fail(str(e))

    total = n * len(specs)
    with progress_bar(f"demos on {len(specs)} layouts", total) as bar:
        demos = record_layout_demos(make, specs, n=n, seed=seed, progress=bar)
    save_demos(demos, out)
    ok = demos.accepted
    info = {
        "out": str(out),
        "env_id": demos.env.name,
        "layouts": [e.name for e in demos.envs],
        "n": total,
        "n_per_layout": n,
        "seed": seed,
        "policy": demos.meta["policy"],
        "success_rate": sum(ok) / total,
        "mean_return": float(sum(float(r.sum()) for r in demos.rewards) / total),
        "mean_length": sum(len(a) for a in demos.actions) / total,
        "files": ["trajectories/", "traces.jsonl", "traces.abbadingo", "meta.json"],
    }
    if not any(ok):
        warn(f"none of the {total} demonstrations on {len(specs)} layouts reached the goal")
    if json_:
        emit_json(info)
        return
    typer.echo(
        f"recorded {n} demonstrations of {info['policy']} on each of {len(specs)} layouts "
        f"({specs[0].name}, ...) -> {out} (success {info['success_rate']:.0%}, mean return "
        f"{info['mean_return']:.4f}, mean length {info['mean_length']:.1f})"
    )
