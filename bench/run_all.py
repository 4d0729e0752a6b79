"""``make bench``: every benchmark in one run; each prints ratios measured side by side."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import bench_env  # noqa: E402

BENCHES = [("env", bench_env.main)]
for name in ("bench_spec", "bench_synth"):
    try:
        mod = __import__(name)
        BENCHES.append((name.removeprefix("bench_"), mod.main))
    except ImportError:
        pass


def main() -> None:
    results = {}
    for name, fn in BENCHES:
        results[name] = fn()
    out = Path("runs/bench.json")
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
