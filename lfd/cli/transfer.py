"""``lfd transfer multipolar``: a policy for a target layout learned with PPO from the actions
of black-box source policies (MULTIPOLAR, Barekatain et al., IJCAI 2020;
:mod:`lfd.learners.multipolar`)."""

from __future__ import annotations

from pathlib import Path

import typer

from lfd.cli._util import check_counts, choice_or_fail, episodes_at_most, spec_or_fail
from lfd.cli.progress import TrainRun, train_and_report

transfer_app = typer.Typer(
    no_args_is_help=True, help="Learn a policy for a new layout from other policies, used as black boxes."
)


@transfer_app.command("multipolar")
def multipolar(
    env: str = typer.Argument(..., help="the target: an env id (SlipperyDistShift1-v0), a layout file"),
    source: list[str] = typer.Option(
        [],
        "--source",
        help="a saved source policy (a folder or file lfd.policies.load reads; repeat for K sources); "
        "none: PPO from scratch",
    ),
    out: Path = typer.Option(
        ..., "--out", help="output folder (policy.pt, sources/, manifest.json, metrics.json)"
    ),
    preset: str = typer.Option("fast", "--preset", help="the expert's PPO settings: seed or fast"),
    timesteps: int | None = typer.Option(None, "--timesteps", help="override the preset's step budget"),
    residual: bool = typer.Option(
        True, "--residual/--no-residual", help="learn the residual network f_b (off: the sources alone)"
    ),
    scales: str = typer.Option("learned", "--scales", help="learned (with PPO) or fixed at --scale-init"),
    scale_init: float = typer.Option(1.0, "--scale-init", help="initial (or fixed) value of every scale"),
    seed: int = typer.Option(0, "--seed", min=0),
    episodes: int = typer.Option(
        0, "--episodes", callback=episodes_at_most, help="MiniGrid evaluation episodes after training"
    ),
    resume: bool = typer.Option(True, "--resume/--no-resume", help="read back a finished run in OUT"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace a run of other settings in OUT"),
    json_: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """Train MULTIPOLAR on ENV: logits = f_b(s) + mean_i w_i * onehot(source_i(s)), with PPO."""
    from lfd.learners.expert import Preset
    from lfd.learners.multipolar import Multipolar, MultipolarConfig, ScaleMode

    p = choice_or_fail(Preset, preset, "--preset")
    mode = choice_or_fail(ScaleMode, scales, "--scales")
    check_counts(timesteps, episodes)
    spec = spec_or_fail(env)
    cfg = MultipolarConfig(
        sources=tuple(source),
        preset=p,
        total_timesteps=timesteps,
        residual=residual,
        scales=mode,
        scale_init=scale_init,
    )
    learner = Multipolar("multipolar")

    def summary(res, m: dict) -> str:
        frac = m.get("fraction_of_optimal")
        shown = (
            f"{100 * frac:.1f}% of the optimum" if frac is not None else "the goal cannot be reached: optimum"
        )
        return (
            f"multipolar ({len(source)} sources) -> {out}: {res.env_interactions:,} steps in "
            f"{res.wall_time_s:.1f}s; exact value {m['exact_value']:.4f} ({shown} {m['optimal_value']:.4f})"
        )

    run = TrainRun(out=out, seed=seed, episodes=episodes, resume=resume, overwrite=overwrite, json_=json_)
    train_and_report(learner, f"MULTIPOLAR {spec.short_name}", None, spec, cfg, summary, run)
