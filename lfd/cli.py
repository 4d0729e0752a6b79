"""The ``lfd`` command line: a thin typer layer over the library.

Every command that reports numbers takes ``--json``; every command that draws
random numbers takes ``--seed``.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, help="LfD and formal-synthesis workbench.")
env_app = typer.Typer(no_args_is_help=True, help="Inspect the gridworlds.")
app.add_typer(env_app, name="env")

from lfd.cli_spec import spec_app  # noqa: E402

app.add_typer(spec_app, name="spec")

from lfd.cli_expert import demos_app, expert_app  # noqa: E402

app.add_typer(expert_app, name="expert")
app.add_typer(demos_app, name="demos")

from lfd.cli_synth import evaluate_cmd, synth  # noqa: E402

app.command("synth")(synth)
app.command("evaluate")(evaluate_cmd)

from lfd.cli_imitate import imitate  # noqa: E402

app.command("imitate")(imitate)

from lfd.cli_compare import compare, render  # noqa: E402

app.command("compare")(compare)
app.command("render")(render)


from lfd.cli_util import emit_json, mdp_or_fail  # noqa: E402


def env_summary(env_id: str) -> dict:
    mdp = mdp_or_fail(env_id)
    import envs

    kw = envs.resolve(env_id)
    return {
        "env_id": env_id,
        "layout": mdp.name,
        "width": mdp.width,
        "height": mdp.height,
        "n_states": mdp.n_states,
        "n_actions": mdp.n_actions,
        "actions": list(envs.ACTION_NAMES),
        "labels": list(mdp.labels),
        "horizon": mdp.horizon,
        "slip": kw["slip"],
        "slip_forward": kw["slip_forward"],
        "n_transitions": int(mdp.T.nnz),
        "optimal_value": mdp.optimal_value,
    }


@env_app.command("info")
def env_info(env_id: str = typer.Argument(..., help="e.g. SlipperyDistShift1-v0"), json_: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """Size, labels, horizon and the exact optimal value of an env."""
    info = env_summary(env_id)
    if json_:
        emit_json(info)
        return
    for k, v in info.items():
        typer.echo(f"{k:>14}: {v}")


@env_app.command("show")
def env_show(
    env_id: str = typer.Argument(...),
    png: Optional[Path] = typer.Option(None, "--png", help="also write a picture (MiniGrid's rendering)"),
) -> None:
    """Draw the layout (ASCII; ``--png`` for a picture)."""
    mdp = mdp_or_fail(env_id)
    typer.echo(mdp.layout.to_ascii())
    typer.echo("# wall  . floor  G goal  L lava  >v<^ agent  a-z waypoint")
    if png is not None:
        from lfd.render import render_layout_png

        render_layout_png(env_id, png)
        typer.echo(f"wrote {png}")


@app.command("demo")
def demo(
    out: Path = typer.Option(Path("runs/compare"), "--out"),
    seed: int = typer.Option(0, "--seed", help="first seed"),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """The main job: the environments, then the full comparison with default settings."""
    from lfd.cli_compare import compare

    rows = [env_summary(e) for e in ("SlipperyDistShift1-v0", "SlipperyDistShift2-v0", "SlipperyDistShift3-v0")]
    if not json_:
        from rich.console import Console
        from rich.table import Table

        t = Table(title="Labeled slippery gridworlds (exact tabular model)")
        for col in ("env_id", "n_states", "labels", "horizon", "slip", "optimal_value"):
            t.add_column(col)
        for r in rows:
            t.add_row(r["env_id"], str(r["n_states"]), " ".join(r["labels"]), str(r["horizon"]), str(r["slip"]), f"{r['optimal_value']:.4f}")
        Console().print(t)
    compare(out=out, seeds=3, seed=seed, tiny=False, gail_timesteps=None, episodes=None, workers=2, train_env=None, json_=json_)


def main() -> None:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    app()


if __name__ == "__main__":
    main()
