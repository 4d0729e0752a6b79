"""Progress for long commands: rich bars on a terminal, one plain line per finished stage
otherwise (library code only takes a plain callback)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import typer

from lfd.cli._util import emit_json


@contextmanager
def progress_bar(description: str, total: int | None) -> Iterator[Callable[..., None]]:
    """Yield ``update(done, total=None)``; draws on stderr, and stays quiet when stderr is no
    terminal or there is no total."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        transient=True,
        disable=not sys.stderr.isatty() or not total,
    ) as prog:
        task = prog.add_task(description, total=total or 1)

        def update(done: int, total_: int | None = None) -> None:
            prog.update(task, completed=min(done, total_ or total or 1))

        yield update


def stage_line(stage) -> str:
    """One line for a finished pipeline stage (:class:`lfd.experiments.pipeline.Stage`)."""
    how = "cached" if stage.cached else f"{stage.seconds:.1f} s"
    return f"{stage.train_env} seed {stage.seed}: {stage.stage} ({how})"


@dataclass(frozen=True)
class TrainRun:
    """The options of a training command (``lfd expert train``, ``lfd imitate``, ``lfd transfer``).

    Attributes:
        out: the output folder (the trained policy, manifest.json, metrics.json).
        seed: the training seed.
        episodes: MiniGrid evaluation episodes after training (0: none).
        resume: continue from what ``out`` holds.
        overwrite: replace a run of other settings in ``out``.
        json_: print the metrics as JSON instead of one line.
    """

    out: Path
    seed: int
    episodes: int
    resume: bool
    overwrite: bool
    json_: bool


def train_and_report(learner, title: str, demos, spec, config, summary, run: TrainRun) -> None:
    """``learner.train`` under a progress bar over its budget, the trained policy saved in
    ``run.out``; then the run's metrics (``TrainResult.to_dict()``) printed as JSON with
    ``run.json_``, else the one line ``summary(result, metrics)``."""
    from lfd.cli import continues_from

    if run.resume and learner.resumes:  # the others start over when run again
        continues_from(run.out)
    with progress_bar(title, learner.budget(config)) as bar:
        res = learner.train(
            demos,
            spec,
            config,
            seed=run.seed,
            out=run.out,
            eval_episodes=run.episodes,
            progress=bar,
            resume=run.resume,
            overwrite=run.overwrite,
        )
    m = res.to_dict()
    if run.json_:
        emit_json(m)
    else:
        typer.echo(summary(res, m))
