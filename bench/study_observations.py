"""Issue 17's observation study: PPO, A2C and DQN experts on each observation type, steps and
wall time to 99% of the exact optimum (:mod:`lfd.experiments.observation_study`; not a timing
benchmark, not in run_all).

Writes ``OUT/cells/<key>.json`` (one per finished run, so a restart skips finished runs),
``OUT/summary.json`` and ``OUT/summary.md``, and prints the Markdown table (``--json``: the
summary as JSON). Run, for example::

    nice -n 10 .venv/bin/python bench/study_observations.py                  # the README's study
    .venv/bin/python bench/study_observations.py --preset tiny --out /tmp/obs  # seconds
    .venv/bin/python bench/study_observations.py --seed 0 --set 'algos=["ppo"]'
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> dict:
    from automata.atomic import write_json_atomic, write_text_atomic
    from lfd.experiments.observation_study import (
        PRESETS,
        ObservationStudyError,
        ceiling_table,
        markdown_table,
        plot_curves,
        preset,
        run_grid,
        summarise,
    )

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="study", choices=sorted(PRESETS))
    ap.add_argument(
        "--out", type=Path, default=None, help="results folder (default runs/observations/<preset>)"
    )
    ap.add_argument("--seed", type=int, action="append", default=None, help="run only these seeds (repeat)")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=JSON", help="override a setting")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON instead of Markdown")
    ap.add_argument("--plot", type=Path, default=None, help="also write the learning curves to this PNG")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", stream=sys.stderr)
    overrides = {}
    for item in args.set:
        k, sep, v = item.partition("=")
        if not sep:
            ap.error(f"--set takes FIELD=JSON, got {item!r}")
        try:
            overrides[k] = json.loads(v)
        except json.JSONDecodeError:
            overrides[k] = v
    if args.seed:
        overrides["seeds"] = args.seed
    try:
        cfg = preset(args.preset, **overrides)
    except (ObservationStudyError, TypeError) as e:
        ap.error(str(e))
    out = args.out or Path("runs/observations") / args.preset
    t0 = time.perf_counter()

    def on_cell(cell, row, cached):
        steps, secs = row["steps_to_threshold"], row["train_seconds"]
        when = "not reached" if steps is None else f"reached at {steps} steps"
        print(
            f"{cell.key}: {'cached' if cached else f'{secs:.1f} s'}, "
            f"final {row['final_fraction']:.3f} of the optimum, {when}",
            file=sys.stderr,
            flush=True,
        )

    try:
        results = run_grid(cfg, out, on_cell=on_cell)
    except ObservationStudyError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    summary = summarise(cfg, results)
    table = markdown_table(cfg, summary)
    ceiling = ceiling_table(cfg)
    write_json_atomic(out / "summary.json", {"config": cfg.to_dict(), "rows": summary})
    write_text_atomic(out / "summary.md", table + "\n\n" + ceiling + "\n")
    if args.plot is not None:
        plot_curves(cfg, results, args.plot)
    print(json.dumps(summary, indent=2) if args.json else f"{table}\n\n{ceiling}")
    print(f"wall time of this call: {time.perf_counter() - t0:.0f} s; results in {out}", file=sys.stderr)
    return {"config": cfg.to_dict(), "rows": summary}


if __name__ == "__main__":
    main()
