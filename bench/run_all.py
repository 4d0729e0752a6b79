"""``make bench``: every benchmark in one run; each prints ratios measured side by side.

Writes all results to ``runs/bench.json``. ``make bench BENCH="env synth"`` runs a subset.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import bench_env
import bench_expert
import bench_gail
import bench_gail_lr
import bench_models
import bench_negatives
import bench_obs
import bench_pareto
import bench_spec
import bench_spec_quality
import bench_sweep
import bench_synth

BENCHES = {
    "env": bench_env.main,
    "obs": bench_obs.main,
    "spec": bench_spec.main,
    "spec-quality": bench_spec_quality.main,
    "synth": bench_synth.main,
    "pareto": bench_pareto.main,
    "models": bench_models.main,
    "negatives": bench_negatives.main,
    "dfasat": bench_negatives.sat_solvers,
    "renamings": bench_negatives.renamings,
    "expert": bench_expert.main,
    "gail": bench_gail.main,
    "gail-lr": bench_gail_lr.main,
    "sweep": bench_sweep.main,
}


def main() -> None:
    names = sys.argv[1:] or list(BENCHES)
    unknown = [n for n in names if n not in BENCHES]
    if unknown:
        sys.exit(f"unknown benchmark(s) {unknown}; choose from {list(BENCHES)}")
    out = Path("runs/bench.json")
    results = json.loads(out.read_text()) if out.exists() else {}
    for name in names:
        results[name] = BENCHES[name]()
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
