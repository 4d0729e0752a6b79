"""Sweeps: a grid of methods x settings x environments x seeds, each cell trained and evaluated
exactly, run inline, in a process pool, or on Ray (a laptop or a cluster), cached per cell.

**Spec file** (YAML or TOML)::

    name: experts
    seeds: 5                    # 0..4, or a list
    envs: [SlipperyDistShift1-v0, "SlipperyDistShift2-v0?slip_forward=0.1", generated:experts:0]
    settings: {total_timesteps: 50000}      # for every method (a grid below wins)
    methods:                    # a registered method and a grid over its config fields
      - {method: rl-expert, grid: {algo: [ppo], gae_lambda: [0.0, 0.6, 0.95], shared: [false, true]}}
      - {method: rl-expert, grid: {algo: [dqn, qrdqn]}}
      - {method: bc}
    demos: {n: 100}             # for methods that learn from demonstrations: of the exact optimum
    eval_envs: [SlipperyDistShift3-v0]      # besides the training env
    threshold: 0.99             # steps to this fraction of the optimum, from the learning curve

A **cell** is one method, its settings, one training env and one seed. It trains the method
(:meth:`Learner.train`, demonstrations recorded from the env's exact optimal policy when it
needs them) and evaluates it exactly (:mod:`lfd.exact`) on its training env and on every
``eval_envs`` entry (a policy that cannot run there gives the metric ``cannot_run``). Its
result is cached under ``OUT/cells/<key>/`` (the key hashes the cell), so a second run, or a
run after a killed one, redoes only what is missing; a cell that raises is reported with its
error and the others finish.

**The tidy table** (``results.csv`` and ``results.parquet``): one row per cell, evaluation env
and metric, with the config columns (``method``, ``env``, ``eval_env``, ``seed`` and each
setting). :func:`report` aggregates it over seeds into Markdown with 95% confidence intervals.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomllib

from automata.atomic import write_csv_atomic, write_json_atomic, write_text_atomic
from lfd.errors import error_text
from lfd.experiments.executor import Outcome, execute
from lfd.experiments.layout import read_cache, short_hash

METRICS = (
    "exact_value",
    "exact_success",
    "exact_lava",
    "fraction_of_optimal",
    "env_interactions",
    "wall_time_s",
)


log = logging.getLogger(__name__)


class SweepSpecError(ValueError):
    """A malformed sweep spec; the message names the file and the key."""


@dataclass(frozen=True)
class Cell:
    """One method with its settings, a training env, and a seed."""

    method: str
    settings: tuple[tuple[str, Any], ...]
    env: str
    seed: int

    @property
    def key(self) -> str:
        return short_hash(dataclasses.asdict(self))

    def columns(self) -> dict:
        return {"method": self.method, "env": self.env, "seed": self.seed, **dict(self.settings)}


@dataclass(frozen=True)
class SweepSpec:
    """A parsed spec (see the module docstring)."""

    name: str
    cells: tuple[Cell, ...]
    eval_envs: tuple[str, ...] = ()
    n_demos: int = 100
    threshold: float = 0.99
    source: str = "<spec>"
    setting_names: tuple[str, ...] = field(default=())


def _fail(source: str, key: str, reason: str):
    raise SweepSpecError(f"{source}: {key}: {reason}")


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a YAML or TOML spec; :class:`SweepSpecError` names the file and the key."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise SweepSpecError(f"{p}: cannot read: {e.strerror}") from None
    except UnicodeDecodeError:
        raise SweepSpecError(f"{p}: not a UTF-8 text file") from None
    try:
        if p.suffix.lower() == ".toml":
            raw = tomllib.loads(text)
        else:
            raw = _yaml_load(text)
    except Exception as e:
        line = getattr(getattr(e, "problem_mark", None), "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        raise SweepSpecError(
            f"{p}: not valid {'TOML' if p.suffix == '.toml' else 'YAML'}{where}: {str(e).splitlines()[0]}"
        ) from None
    return parse_spec(raw, str(p))


def _yaml_load(text: str) -> Any:
    """``yaml.safe_load``, but a key given twice in one mapping is an error (PyYAML keeps the
    last one, silently), as it is in TOML."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def mapping(loader, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":  # `<<: *anchor`; its keys may be overridden
                continue
            key = loader.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"the key {key!r} is given twice", key_node.start_mark
                )
            seen.add(key)
        return loader.construct_mapping(node, deep)

    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, mapping)
    return yaml.load(text, Loader=Loader)


def parse_spec(raw: Any, source: str = "<spec>") -> SweepSpec:
    from envs import EnvSpec, LayoutError
    from lfd import learners

    if not isinstance(raw, dict):
        raise SweepSpecError(f"{source}: a sweep spec is a mapping of name, seeds, envs, methods, ...")
    known = {"name", "seeds", "envs", "settings", "methods", "demos", "eval_envs", "threshold"}
    for k in raw:
        if k not in known:
            _fail(source, str(k), f"unknown key (known: {', '.join(sorted(known))})")
    name = raw.get("name") or Path(source).stem
    seeds = raw.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = list(range(seeds))
    if not (
        isinstance(seeds, list)
        and seeds
        and all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
    ):
        _fail(source, "seeds", f"a number of seeds or a list of integers, got {raw.get('seeds')!r}")
    if any(s < 0 for s in seeds):
        _fail(source, "seeds", f"seeds are at least 0, got {raw.get('seeds')!r}")
    env_list = raw.get("envs")
    if not (isinstance(env_list, list) and env_list and all(isinstance(e, str) for e in env_list)):
        _fail(source, "envs", "a non-empty list of env names or layout files")
    eval_list = raw.get("eval_envs", [])
    if eval_list is None:
        eval_list = []
    if not (isinstance(eval_list, list) and all(isinstance(e, str) for e in eval_list)):
        _fail(source, "eval_envs", f"a list of env names or layout files, got {raw.get('eval_envs')!r}")
    for key, values in (("seeds", seeds), ("envs", env_list), ("eval_envs", eval_list)):
        if len(set(values)) < len(values):
            twice = next(v for i, v in enumerate(values) if v in values[:i])
            again = "be evaluated on twice" if key == "eval_envs" else "give the same cells again"
            _fail(source, key, f"{twice!r} is listed twice (it would {again})")
    for key in ("envs", "eval_envs"):
        for i, e in enumerate(raw.get(key) or []):
            try:
                EnvSpec.resolve(e)
            except (LayoutError, KeyError) as err:
                _fail(source, f"{key}[{i}]", error_text(err))
    common = raw.get("settings") or {}
    if not isinstance(common, dict):
        _fail(source, "settings", "a mapping of setting: value")
    methods = raw.get("methods")
    if not (isinstance(methods, list) and methods):
        _fail(source, "methods", "a non-empty list of {method: NAME, grid: {field: [values]}}")
    cells: list[Cell] = []
    setting_names: list[str] = []
    for i, m in enumerate(methods):
        where = f"methods[{i}]"
        if isinstance(m, str):
            m = {"method": m}
        if not isinstance(m, dict) or "method" not in m or set(m) - {"method", "grid", "settings"}:
            _fail(source, where, "expected {method: NAME, grid: {...}, settings: {...}}")
        try:
            entry = learners.get(str(m["method"]))
        except KeyError as e:
            _fail(source, f"{where}.method", error_text(e))
        grid = m.get("grid") or {}
        if not isinstance(grid, dict) or not all(isinstance(v, list) and v for v in grid.values()):
            _fail(source, f"{where}.grid", "a mapping of field: [values]")
        fields = {f.name for f in dataclasses.fields(entry.learner().Config)}
        base = {k: v for k, v in {**common, **(m.get("settings") or {})}.items() if k in fields}
        for k in {**(m.get("settings") or {}), **grid}:
            if k not in fields:
                _fail(
                    source,
                    f"{where}.grid.{k}",
                    f"{entry.name} has no setting {k!r} (it has: {', '.join(sorted(fields))})",
                )
        keys = sorted(grid)
        for combo in itertools.product(*(grid[k] for k in keys)):
            settings = {**base, **dict(zip(keys, combo))}
            try:
                entry.config(**settings)
            except (ValueError, TypeError) as e:
                inherited = {
                    k for k in common if k in fields and k not in (m.get("settings") or {}) and k not in grid
                }
                try:  # is it the top-level settings that this method refuses (eps for edsm)?
                    entry.config(**{k: v for k, v in settings.items() if k not in inherited})
                except (ValueError, TypeError):
                    _fail(source, f"{where}.grid", str(e))
                _fail(
                    source,
                    "settings",
                    f"{entry.name} ({where}) refuses the top-level settings: {e}; "
                    "give them in the settings of the methods that take them",
                )
            for k in settings:
                if k not in setting_names:
                    setting_names.append(k)
            for env in env_list:
                for s in seeds:
                    cells.append(Cell(entry.name, tuple(sorted(settings.items())), env, int(s)))
    taken = {f.name for c in cells for f in dataclasses.fields(learners.get(c.method).learner().Config)}
    for k in common:
        if k not in taken:
            _fail(source, f"settings.{k}", "no method of this sweep has this setting")
    demos = raw.get("demos") or {}
    if isinstance(demos, dict) and set(demos) - {"n"}:
        _fail(source, f"demos.{sorted(map(str, set(demos) - {'n'}))[0]}", "unknown key (known: n)")
    n_demos = demos.get("n", 100) if isinstance(demos, dict) else None
    if not isinstance(n_demos, int) or n_demos < 1:
        _fail(source, "demos.n", f"a number of demonstrations >= 1, got {n_demos!r}")
    threshold = raw.get("threshold", 0.99)
    if not isinstance(threshold, int | float) or not 0 < threshold <= 1:
        _fail(source, "threshold", f"a fraction of the optimum in (0, 1], got {threshold!r}")
    return SweepSpec(
        str(name),
        tuple(cells),
        tuple(eval_list),
        n_demos,
        float(threshold),
        source,
        tuple(setting_names),
    )


# --- one cell ----------------------------------------------------------------------------
def steps_to(curve, fraction: float, optimal: float) -> tuple[float | None, float | None]:
    """Environment steps and wall time of the first curve point at ``fraction * optimal``."""
    for p in curve:
        v = p.get("exact_value", p.get("true_return"))
        if "timesteps" in p and v is not None and v >= fraction * optimal:
            return float(p["timesteps"]), float(p.get("wall_time", float("nan")))
    return None, None


def run_cell(args: tuple[Cell, SweepSpec, str], report: Callable | None = None) -> list[dict]:
    """Train and evaluate one cell into ``OUT/cells/<key>/`` (cached); its tidy rows."""
    from envs import EnvSpec
    from lfd import learners
    from lfd.demos import DemosError, load_demos, record_demos, save_demos
    from lfd.exact import exact
    from lfd.policies import PolicyError, oracle_policy

    cell, spec, out = args
    d = Path(out) / "cells" / cell.key
    done = d / "rows.json"
    if done.exists() and (rows := _cached_rows(done, cell.key)) is not None:
        return rows
    entry = learners.get(cell.method)
    learner = entry.learner()
    demos = None
    if learner.uses_demos:
        dd = d / "demos"  # per cell: cells run in parallel, and recording them takes a second
        try:
            demos = load_demos(dd) if (dd / "meta.json").exists() else None
        except DemosError as e:  # a cache of the sweep's own: recorded again
            log.warning("%s; recording the cell's demonstrations again", e)
            demos = None
        if demos is None:
            mdp = EnvSpec.resolve(cell.env).mdp()
            save_demos(record_demos(oracle_policy(mdp), cell.env, n=spec.n_demos, seed=cell.seed), dd)
            demos = load_demos(dd)
    t0 = time.perf_counter()
    res = learner.train(
        demos, cell.env, entry.config(**dict(cell.settings)), seed=cell.seed, out=d / "run", eval_episodes=0
    )
    wall = time.perf_counter() - t0
    rows: list[dict] = []
    base = {"sweep": spec.name, "cell": cell.key, **cell.columns()}
    opt_train = EnvSpec.resolve(cell.env).mdp().optimal_value
    steps, secs = steps_to(res.curve, spec.threshold, opt_train)
    for eval_env in (cell.env, *[e for e in spec.eval_envs if e != cell.env]):
        mdp = EnvSpec.resolve(eval_env).mdp()
        row = {**base, "eval_env": eval_env}
        try:
            placed = learner.policy_for(d / "run", eval_env)
            ex = exact(placed.policy, mdp)
        except (PolicyError, ValueError) as e:
            rows.append({**row, "metric": "cannot_run", "value": 1.0, "note": str(e)})
            continue
        vals = {
            "exact_value": ex.expected_return,
            "exact_success": ex.p_success,
            "exact_lava": ex.p_lava,
            "fraction_of_optimal": ex.expected_return / mdp.optimal_value if mdp.optimal_value > 0 else None,
            "env_interactions": res.env_interactions,
            "wall_time_s": wall,
        }
        if eval_env == cell.env:
            vals |= {f"steps_to_{spec.threshold:g}": steps, f"seconds_to_{spec.threshold:g}": secs}
        rows += [{**row, "metric": k, "value": v} for k, v in vals.items()]
    write_json_atomic(done, rows)
    return rows


def _cached_rows(p: Path, key: str, warn: bool = True) -> list[dict] | None:
    """A finished cell's rows, or None (the cell is run again, with a warning) when ``p`` is not
    what :func:`run_cell` wrote for the cell ``key``: junk, an empty list, another cell's rows."""

    def valid(rows) -> bool:
        return (
            isinstance(rows, list)
            and bool(rows)
            and all(
                isinstance(r, dict) and r.get("cell") == key and "metric" in r and "value" in r for r in rows
            )
        )

    return read_cache(p, valid, "not this cell's rows; running the cell again" if warn else None)


# --- the sweep ---------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepResult:
    rows: list[dict]
    failures: list[dict]
    out: Path
    cells: int
    cached: int
    wall_time_s: float


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    workers: int = 1,
    address: str | None = None,
    on_cell: Callable[[int, int, Cell, Outcome], None] | None = None,
) -> SweepResult:
    """Run every cell of ``spec`` (see the module docstring): inline with ``workers <= 1`` and no
    ``address``, else as Ray tasks (local Ray with ``workers`` CPUs, or the cluster at ``address``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cached = sum(
        (p := out / "cells" / c.key / "rows.json").exists() and _cached_rows(p, c.key, warn=False) is not None
        for c in spec.cells
    )
    n_done = [0]

    def done(i: int, o: Outcome) -> None:
        n_done[0] += 1
        if on_cell is not None:
            on_cell(n_done[0], len(spec.cells), spec.cells[i], o)

    outcomes = execute(
        [(c, spec, str(out)) for c in spec.cells],
        run_cell,
        workers=workers,
        backend="ray",
        address=address,
        on_done=done,
    )
    rows = [r for o in outcomes if o.ok for r in o.value]
    failures = [
        {**c.columns(), "cell": c.key, "error": o.error} for c, o in zip(spec.cells, outcomes) if not o.ok
    ]
    write_tables(rows, out)
    write_json_atomic(out / "failures.json", failures)
    return SweepResult(rows, failures, out, len(spec.cells), cached, time.perf_counter() - t0)


def write_tables(rows: list[dict], out: Path) -> None:
    """The tidy table as ``results.csv`` and ``results.parquet`` (written atomically)."""
    import pandas as pd

    from automata.atomic import atomic_path

    cols = list(dict.fromkeys(k for r in rows for k in r))
    write_csv_atomic(out / "results.csv", rows, cols)
    df = pd.DataFrame(rows, columns=cols)
    for c in df.columns:
        if df[c].dtype == object:
            df[c] = df[c].astype(str)
    with atomic_path(out / "results.parquet", suffix=".parquet") as tmp:
        df.to_parquet(tmp, index=False)


def report(out: str | Path, metrics: tuple[str, ...] | None = None) -> str:
    """Markdown of the tidy table in ``out``: one row per configuration and evaluation env, the
    mean over seeds of each metric with the half-width of its 95% confidence interval."""
    import pandas as pd

    from automata.atomic import check_output_file
    from lfd.experiments.report import ci95

    out = Path(out)
    p = out / "results.parquet"
    if not p.exists():
        raise SweepSpecError(f"{out}: no results.parquet; run `lfd sweep SPEC --out {out}` first")
    check_output_file(out / "report.md", "sweep report", lambda q: q.read_text().startswith("| "))
    try:
        df = pd.read_parquet(p)
    except Exception as e:  # pyarrow's ArrowInvalid, OSError, ...
        raise SweepSpecError(f"{p}: not a readable results table ({' '.join(str(e).split())})") from None
    missing = [c for c in ("cell", "seed", "metric", "value") if c not in df.columns]
    if missing:
        raise SweepSpecError(f"{p}: not a sweep's results table (no column {', '.join(missing)})")
    df = df[df["metric"] != "cannot_run"]
    config = [c for c in df.columns if c not in ("sweep", "cell", "seed", "metric", "value", "note")]
    known = tuple(dict.fromkeys(df["metric"]))
    unknown = [m for m in metrics or () if m not in known]
    if unknown:
        raise SweepSpecError(
            f"{p}: no metric {', '.join(map(repr, unknown))} in this sweep (it has {', '.join(known)})"
        )
    metrics = metrics or known
    lines = [
        "| " + " | ".join([*config, *metrics, "seeds"]) + " |",
        "|" + "---|" * (len(config) + len(metrics) + 1),
    ]
    keyed = df.copy()
    for c in config:
        keyed[c] = keyed[c].astype(object).where(keyed[c].notna(), "").astype(str)
    for key, g in keyed.groupby(config, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        cells = []
        for m in metrics:
            vals = pd.to_numeric(g[g["metric"] == m]["value"], errors="coerce").dropna()
            if len(vals) == 0:
                cells.append("")
                continue
            mean, half = ci95(vals.to_list())
            fmt = "{:,.0f}" if abs(mean) >= 100 else "{:.3f}"
            cells.append(fmt.format(mean) + (f" ± {fmt.format(half)}" if half > 0 else ""))
        lines.append("| " + " | ".join([*map(str, key), *cells, str(g["seed"].nunique())]) + " |")
    text = "\n".join(lines) + "\n"
    write_text_atomic(out / "report.md", text)
    return text


def plot_curves(out: str | Path, optimal: dict[str, float] | None = None) -> list[Path]:
    """The learning curves of a sweep's cells, one PNG per training env (``OUT/curves_<env>.png``):
    for each configuration (method and settings), the mean over seeds of the exact value of the
    greedy policy against environment steps, as a fraction of the env's optimum, with a band of
    one standard error. Cells without a curve over environment steps (methods that log none, or
    log epochs) are left out. Returns the files written."""
    import numpy as np
    from matplotlib.figure import Figure

    from envs import EnvSpec
    from lfd.experiments.report import short_env

    out = Path(out)
    groups: dict[str, dict[str, list]] = {}
    for rows_file in sorted((out / "cells").glob("*/rows.json")):
        rows = _cached_rows(rows_file, rows_file.parent.name, warn=False)
        curve_file = rows_file.parent / "run" / "learning_curve.json"
        if not rows or not curve_file.exists():
            continue
        r = rows[0]
        skip = {"sweep", "cell", "seed", "metric", "value", "note", "env", "eval_env", "method"}
        label = (
            r["method"]
            + " "
            + " ".join(
                f"{k}={r[k]}"
                for k in sorted(r)
                if k not in skip and k not in ("curve_every", "total_timesteps")
            )
        )
        try:
            curve = json.loads(curve_file.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as e:
            log.warning(
                "%s: not a learning curve (%s: %s); left out of the plot", curve_file, type(e).__name__, e
            )
            continue
        if (
            not isinstance(curve, list)
            or not curve
            or not all(isinstance(q, dict) and "timesteps" in q and "exact_value" in q for q in curve)
        ):
            continue  # not a curve over environment steps (BC logs epochs)
        groups.setdefault(r["env"], {}).setdefault(label.strip(), []).append(
            (np.array([p["timesteps"] for p in curve]), np.array([p["exact_value"] for p in curve]))
        )
    paths = []
    for env, configs in groups.items():
        opt = (optimal or {}).get(env)
        if opt is None:
            opt = EnvSpec.resolve(env).mdp().optimal_value or 1.0
        import matplotlib

        fig = Figure(figsize=(10, 4.5))
        ax = fig.subplots()
        ax.set_prop_cycle(color=matplotlib.colormaps["tab20"].colors)
        for label, runs in configs.items():
            n = min(len(t) for t, _ in runs)
            t = runs[0][0][:n]
            v = np.stack([y[:n] for _, y in runs]) / opt
            m = v.mean(axis=0)
            se = v.std(axis=0, ddof=1) / np.sqrt(len(runs)) if len(runs) > 1 else np.zeros_like(m)
            (line,) = ax.plot(t, m, label=f"{label} ({len(runs)} seeds)")
            ax.fill_between(t, m - se, m + se, color=line.get_color(), alpha=0.15)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("exact value of the greedy policy / optimum")
        ax.set_title(f"{short_env(env)}: mean over seeds, band = 1 SE")
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=6, loc="center left", bbox_to_anchor=(1.01, 0.5))
        fig.tight_layout()
        p = out / f"curves_{env.replace(':', '_').replace('/', '_')}.png"
        from automata.atomic import atomic_path

        with atomic_path(p) as tmp:
            fig.savefig(tmp, dpi=110, format="png", bbox_inches="tight")
        paths.append(p)
    return paths
