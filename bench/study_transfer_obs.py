"""Issue 17, item 7: transfer of imitation over observations that can generalize (a study, not a
timing benchmark; not in run_all).

BC (and GAIL on the egocentric view) trained on the oracle's demonstrations on 1, 10 and 100
generated layouts, over the egocentric view, the compact one and the two together, evaluated
exactly on 50 held-out generated layouts and on DistShift1-3 over 3 seeds
(:mod:`lfd.experiments.transfer_obs`). Prints the markdown table (``--json``: the whole result),
writes ``OUT/transfer_obs.json``, ``.md`` and ``.png``. Run:
``nice -n 10 .venv/bin/python bench/study_transfer_obs.py`` (``--preset tiny`` for a smoke run;
``--methods bc`` without GAIL).

Bad settings give one error line and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path


def _ints(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split(",") if x)


def _names(text: str) -> tuple[str, ...]:
    return tuple(x for x in text.split(",") if x)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--preset", default="study", help="tiny or study (default)")
    p.add_argument("--seed", type=int, default=None, help="the first seed (default 0)")
    p.add_argument("--seeds", type=int, default=None, help="how many seeds (default 3)")
    p.add_argument("--methods", type=_names, default=None, help="comma-separated: bc,gail")
    p.add_argument("--obs", type=_names, default=None, help="comma-separated observations")
    p.add_argument("--gail-obs", type=_names, default=None, help="the observations GAIL is trained over")
    p.add_argument("--n-layouts", type=_ints, default=None, help="comma-separated, e.g. 1,10,100")
    p.add_argument("--heldout", type=int, default=None, help="held-out layouts to evaluate on")
    p.add_argument("--demos-per-layout", type=int, default=None)
    p.add_argument("--bc-epochs", type=int, default=None)
    p.add_argument("--gail-timesteps", type=int, default=None)
    p.add_argument(
        "--view-input",
        default=None,
        help="how a view enters BC's and GAIL's network: one-hot (default) or codes",
    )
    p.add_argument("--out", type=Path, default=Path("runs/transfer_obs"))
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    a = p.parse_args(argv)

    from lfd.experiments.transfer_obs import (
        TransferStudyError,
        markdown,
        plot_transfer,
        run_transfer_study,
        study_config,
    )

    given = {
        "seed": a.seed,
        "n_seeds": a.seeds,
        "methods": a.methods,
        "obs": a.obs,
        "gail_obs": a.gail_obs,
        "n_layouts": a.n_layouts,
        "heldout": a.heldout,
        "demos_per_layout": a.demos_per_layout,
        "bc_epochs": a.bc_epochs,
        "gail_timesteps": a.gail_timesteps,
    }
    if a.view_input is not None:
        given["settings"] = {m: {"view_input": a.view_input} for m in ("bc", "gail")}
    try:
        cfg = study_config(a.preset, **{k: v for k, v in given.items() if v is not None})
        logging.basicConfig(level=logging.WARNING)
        result = run_transfer_study(cfg, a.out, progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    except (TransferStudyError, ValueError) as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    from automata.atomic import write_json_atomic, write_text_atomic

    write_json_atomic(a.out / "transfer_obs.json", result)
    write_text_atomic(a.out / "transfer_obs.md", markdown(result) + "\n")
    plot_transfer(result, path=a.out / "transfer_obs.png")
    print(json.dumps(result, indent=2) if a.json else markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
