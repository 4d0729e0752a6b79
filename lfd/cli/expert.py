"""``lfd expert train``: the PPO expert."""

from __future__ import annotations

from pathlib import Path

import typer

from lfd.cli._util import check_counts, choice_or_fail, episodes_at_most, spec_or_fail
from lfd.cli.progress import TrainRun, train_and_report

expert_app = typer.Typer(no_args_is_help=True, help="Train and inspect experts.")


@expert_app.command("train")
def train(
    env: str = typer.Argument(..., help="an env id (SlipperyDistShift1-v0) or a layout file"),
    out: Path = typer.Option(
        ..., "--out", help="output folder (model.zip, manifest.json, metrics.json, checkpoints/)"
    ),
    preset: str = typer.Option("fast", "--preset", help="seed (the study's hyperparameters) or fast (tuned)"),
    timesteps: int | None = typer.Option(None, "--timesteps", help="override the preset's budget"),
    seed: int = typer.Option(0, "--seed", min=0),
    resume: bool = typer.Option(
        True, "--resume/--no-resume", help="continue from the newest checkpoint in OUT"
    ),
    episodes: int = typer.Option(
        500, "--episodes", callback=episodes_at_most, help="evaluation episodes after training"
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace a run of other settings in OUT"),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """Train a PPO expert on the fast tabular vector env."""
    from lfd.learners.expert import ExpertConfig, PPOExpert, Preset

    p = choice_or_fail(Preset, preset, "--preset")
    check_counts(timesteps, episodes)
    spec = spec_or_fail(env)
    cfg = ExpertConfig(p, timesteps)
    learner = PPOExpert("expert")

    def summary(res, m: dict) -> str:
        ev = res.evaluation
        frac = m["fraction_of_optimal"]
        shown = f"{100 * frac:.1f}% of optimal" if frac is not None else "the goal cannot be reached: optimal"
        mc = (
            f"; MiniGrid return {ev.mean_return:.4f} +- {ev.return_se:.4f}, success {ev.success_rate:.1%}"
            if ev is not None
            else ""
        )
        return (
            f"expert -> {out}: {m['timesteps']:,} steps in {m['wall_time_s']:.1f}s; "
            f"exact value {m['exact_value']:.4f} ({shown} {m['optimal_value']:.4f}){mc}"
        )

    run = TrainRun(out=out, seed=seed, episodes=episodes, resume=resume, overwrite=overwrite, json_=json_)
    train_and_report(learner, f"PPO {spec.short_name}", None, spec, cfg, summary, run)
