"""``lfd sweep SPEC`` (run a sweep) and ``lfd sweep report OUT`` (aggregate its tidy table)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer
from typer.core import TyperGroup

from lfd.cli._util import check_address, emit_json, fail, unused_seed


class SweepGroup(TyperGroup):
    """``lfd sweep SPEC ...`` runs ``lfd sweep run SPEC ...``; ``lfd sweep report OUT`` reports."""

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and not args[0].startswith("-"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


sweep_app = typer.Typer(
    cls=SweepGroup,
    no_args_is_help=True,
    help="Sweeps of methods x settings x envs x seeds, locally or on a Ray cluster (`lfd sweep SPEC`).",
)


@sweep_app.command("run")
def run(
    spec: Path = typer.Argument(..., help="the sweep spec (YAML or TOML; see lfd/experiments/sweep.py)"),
    out: Path | None = typer.Option(None, "--out", help="results folder (default: runs/sweeps/NAME)"),
    workers: int = typer.Option(
        2, "--workers", help="Ray CPUs on this machine; 1: no Ray at all (debugging)"
    ),
    address: str | None = typer.Option(
        None, "--address", help="an existing Ray cluster (`ray start --head`)"
    ),
    seed: int = typer.Option(
        0, "--seed", min=0, help="unused: the spec lists its seeds (kept for a uniform CLI)"
    ),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """Run every cell of SPEC (cached: a second run, or one after a kill, redoes only what is missing)."""
    from automata.atomic import check_output_dir
    from lfd.cli import continues_from
    from lfd.cli.progress import progress_bar
    from lfd.experiments.sweep import load_spec, run_sweep

    if workers < 1:
        fail(f"--workers must be at least 1, got {workers}")
    sp = load_spec(spec)
    check_address(address)
    out = out or Path("runs") / "sweeps" / sp.name
    check_output_dir(out, "sweep results", ("cells", "results.csv"))
    lines = not sys.stderr.isatty()
    continues_from(out, None)  # its finished cells are cached
    with progress_bar(f"sweep {sp.name}", len(sp.cells)) as bar:

        def on_cell(done, total, cell, outcome) -> None:
            bar(done)
            if lines or not outcome.ok:
                status = "ok" if outcome.ok else f"FAILED: {outcome.error}"
                typer.echo(
                    f"[{done}/{total}] {cell.method} {dict(cell.settings)} {cell.env} seed {cell.seed}: {status}",
                    err=True,
                )

        res = run_sweep(sp, out, workers=workers, address=address, on_cell=on_cell)
    info = {
        "sweep": sp.name,
        "out": str(out),
        "cells": res.cells,
        "cached": res.cached,
        "failed": len(res.failures),
        "failures": res.failures,
        "rows": len(res.rows),
        "wall_time_s": res.wall_time_s,
    }
    if json_:
        emit_json(info)
    else:
        typer.echo(
            f"{sp.name}: {res.cells} cells ({res.cached} cached, {len(res.failures)} failed) in {res.wall_time_s:.1f}s "
            f"-> {out}/results.csv, results.parquet; `lfd sweep report {out}` for the table"
        )
    if res.failures:
        raise typer.Exit(1)


@sweep_app.command("report")
def report_cmd(
    out: Path = typer.Argument(..., help="a sweep's results folder"),
    metric: list[str] | None = typer.Option(None, "--metric", help="metric(s) to show (default: all)"),
    seed: int = unused_seed(),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """The sweep's results aggregated over seeds: means with 95% confidence intervals (Markdown,
    also written to OUT/report.md), and the learning curves (OUT/curves_ENV.png)."""
    from lfd.experiments.sweep import plot_curves, report

    text = report(out, tuple(metric) if metric else None)
    plots = [str(p) for p in plot_curves(out)]
    if json_:
        typer.echo(json.dumps({"out": str(out), "markdown": text, "plots": plots}, indent=2))
    else:
        typer.echo(text, nl=False)
        for p in plots:
            typer.echo(f"curves -> {p}", err=True)
