"""``lfd env info`` and ``lfd env show``."""

from __future__ import annotations

from pathlib import Path

import typer

from lfd.cli._util import emit_json, fail, spec_or_fail, unused_seed, warn

env_app = typer.Typer(no_args_is_help=True, help="Inspect the gridworlds.")


def env_summary(env: str) -> dict:
    import envs

    spec = spec_or_fail(env)
    mdp = spec.mdp()
    return {
        "env_id": spec.name,
        "layout": mdp.name,
        "width": mdp.width,
        "height": mdp.height,
        "n_states": mdp.n_states,
        "n_actions": mdp.n_actions,
        "actions": list(envs.ACTION_NAMES),
        "labels": list(mdp.labels),
        "horizon": mdp.horizon,
        "slip": spec.slip,
        "slip_forward": spec.slip_forward,
        "n_transitions": int(mdp.T.nnz),
        "optimal_value": mdp.optimal_value,
        "layout_sha256": spec.layout_sha256,
    }


@env_app.command("info")
def env_info(
    env: str = typer.Argument(..., help="an env id (SlipperyDistShift1-v0) or a layout file"),
    seed: int = unused_seed(),
    json_: bool = typer.Option(False, "--json", help="print JSON"),
    strict: bool = typer.Option(False, "--strict", help="fail when the goal cannot be reached"),
) -> None:
    """Size, labels, horizon and the exact optimal value of an env."""
    info = env_summary(env)
    if info["optimal_value"] == 0.0:
        msg = f"{env}: the goal cannot be reached within {info['horizon']} steps (optimal value 0)"
        if strict:
            fail(msg)
        warn(msg)
    if json_:
        emit_json(info)
        return
    for k, v in info.items():
        typer.echo(f"{k:>14}: {round(v, 4) if isinstance(v, float) else v}")


@env_app.command("show")
def env_show(
    env: list[str] = typer.Argument(..., help="env ids or layout files (several: drawn side by side)"),
    png: Path | None = typer.Option(None, "--png", help="also write a picture (MiniGrid's rendering)"),
    seed: int = unused_seed(),
) -> None:
    """Draw the layout (ASCII; ``--png`` for a picture)."""
    from automata.atomic import PNG, check_output_file

    if png is not None:
        check_output_file(png, "picture", PNG)
    specs = [spec_or_fail(e) for e in env]
    for spec in specs:
        if len(specs) > 1:
            typer.echo(spec.name)
        typer.echo(spec.layout.to_ascii())
    typer.echo("# wall  . floor  G goal  L lava  >v<^ agent  a-z waypoint")
    if png is not None:
        from lfd.render import render_layout_png

        render_layout_png(specs if len(specs) > 1 else specs[0], png)
        typer.echo(f"wrote {png}")
