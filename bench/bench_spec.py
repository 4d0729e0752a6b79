"""``lfd spec learn`` against calling aalpy directly, on 10^4 and 10^5 traces.

The traces are sampled from a 3-symbol PDFA with loops and written as JSON Lines.
Two comparisons, each measured side by side in the same run:

* in process: our ``read_traces`` + ``learn_pdfa`` + ``PDFA.save`` against plain
  ``json.loads`` per line + the same end-of-trace encoding + ``run_Alergia``;
* as commands: ``lfd spec learn FILE --out ...`` against ``python -c`` running
  that minimal aalpy script (both pay interpreter start-up and imports).

Target: overhead under 20% over aalpy. Run: ``make bench``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BASELINE = """
import json, sys
from aalpy.learning_algs import run_Alergia
data = [["<init>"] + json.loads(line) + ["<stop>"] for line in open(sys.argv[1])]
sys.setrecursionlimit(max(sys.getrecursionlimit(), 4 * max(map(len, data)) + 2000))
mc = run_Alergia(data, "mc", eps=0.05)
"""


def _truth():
    from automata import pdfa_from_table

    return pdfa_from_table(
        ["a", "b", "c"],
        {0: {"a": (0.5, 1), "b": (0.5, 0)}, 1: {"c": (0.3, 1), "a": (0.2, 0)}},
        {0: 0.0, 1: 0.5},
    )


def _ours(path: Path, out: Path) -> float:
    from automata import learn_pdfa, read_traces

    t0 = time.perf_counter()
    learn_pdfa(read_traces(path), eps=0.05).save(out)
    return time.perf_counter() - t0


def _aalpy(path: Path) -> float:
    """The in-process twin of ``BASELINE``."""
    from aalpy.learning_algs import run_Alergia

    t0 = time.perf_counter()
    with open(path) as fh:
        data = [["<init>"] + json.loads(line) + ["<stop>"] for line in fh]
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 4 * max(map(len, data)) + 2000))
    try:
        run_Alergia(data, "mc", eps=0.05)
    finally:
        sys.setrecursionlimit(old)
    return time.perf_counter() - t0


def _cmd(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, check=True, capture_output=True)
    return time.perf_counter() - t0


def main(sizes=(10_000, 100_000), repeats: int = 3) -> list[dict]:
    from automata import write_traces

    lfd = str(Path(sys.executable).with_name("lfd"))
    out = []
    with tempfile.TemporaryDirectory() as d:
        for n in sizes:
            path = Path(d) / f"t{n}.jsonl"
            write_traces(path, _truth().sample(n, np.random.default_rng(0)))
            # Interleave the runs so machine noise hits both sides alike; take the best.
            ours, base, ours_cmd, base_cmd = [], [], [], []
            for _ in range(repeats):
                ours.append(_ours(path, Path(d) / "spec.json"))
                base.append(_aalpy(path))
                ours_cmd.append(_cmd([lfd, "spec", "learn", str(path), "--out", str(Path(d) / "spec2.json")]))
                base_cmd.append(_cmd([sys.executable, "-c", BASELINE, str(path)]))
            r = {
                "traces": n, "ours_s": min(ours), "aalpy_s": min(base), "overhead_in_process": min(ours) / min(base) - 1,
                "ours_cli_s": min(ours_cmd), "aalpy_script_s": min(base_cmd), "overhead_cli": min(ours_cmd) / min(base_cmd) - 1,
            }
            out.append(r)
            print(
                f"[spec] {n:>7,} traces: in process ours {r['ours_s']:.2f}s vs aalpy {r['aalpy_s']:.2f}s "
                f"(overhead {100 * r['overhead_in_process']:+.1f}%) | command `lfd spec learn` {r['ours_cli_s']:.2f}s vs "
                f"aalpy script {r['aalpy_script_s']:.2f}s (overhead {100 * r['overhead_cli']:+.1f}%); target < +20%",
                flush=True,
            )
    return out


if __name__ == "__main__":
    json.dump(main(), sys.stdout, indent=1)
    print()
