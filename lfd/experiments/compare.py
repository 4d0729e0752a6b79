"""The comparison: every registered method on the same demonstrations, evaluated on the
training layout and on shifted ones.

For every training layout and seed, :func:`lfd.experiments.pipeline.run_pipeline`
trains the expert, records its demonstrations and trains every method of
``cfg.methods`` on them (the registry of :mod:`lfd.learners`, in its order), then
evaluates every policy on every evaluation layout. :func:`run_compare` runs those
pipelines in ``cfg.workers`` processes, then the studies, and writes the tables and
plots into the folders of :class:`~lfd.experiments.layout.RunLayout`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from automata.atomic import write_csv_atomic, write_json_atomic, write_text_atomic
from envs import ENV_IDS, EnvSpec
from lfd import learners
from lfd.experiments.executor import execute
from lfd.experiments.layout import RunLayout, short_hash
from lfd.experiments.pipeline import Stage, run_pipeline
from lfd.experiments.report import COLUMNS, aggregate, markdown_table, summary_table
from lfd.experiments.studies import alergia_study, demo_size_study

log = logging.getLogger(__name__)


def with_dynamics(env: str, slip_forward: float) -> str:
    """``env``'s name with ``slip_forward`` set (``SlipperyDistShift1-v0?slip_forward=0.1``)."""
    return EnvSpec.resolve(env, slip_forward=slip_forward).name


def _all_methods() -> tuple[str, ...]:
    """Every registered method that learns from demonstrations (the expert is added apart)."""
    return tuple(n for n in learners.names() if learners.get(n).learner().uses_demos)


@dataclass(frozen=True)
class CompareConfig:
    """Settings of a comparison run (the defaults finish in under 10 minutes on 2 cores).

    Attributes:
        train_envs: layouts the expert and the methods are trained on.
        eval_envs: layouts every policy is evaluated on.
        seeds: one pipeline per training layout and seed.
        methods: registered methods to run (default: all of :func:`lfd.learners.names`).
        expert: the method that produces the demonstrations.
        n_demos: demonstrations per pipeline.
        settings: per-method config overrides, ``{method: {field: value}}``.
        demo_sizes, demo_size_methods: the demonstration-count study.
        alergia_sweep: the ALERGIA ``eps`` values of the ALERGIA study.
        eval_episodes: Monte Carlo episodes per policy and evaluation layout.
        train_eval_episodes: episodes of the evaluation each learner runs after training.
        workers: processes running pipelines.
        slip_forward: the risk settings: for each, pipelines run with that ``slip_forward`` (a
            forward step slides sideways with this probability, for example into lava), in
            training and evaluation alike; 0 on ``train_envs``, the others on ``risk_train_envs``.
        risk_train_envs: the training layouts of the settings with ``slip_forward > 0``.
        n_failures: failing episodes recorded beside the demonstrations, labelled rejected
            (:func:`lfd.demos.record_failures`: the expert with a random action at a fraction
            ``failure_epsilon`` of the steps, seeded past the demonstrations). Only learners that
            learn from failures see them (``synthesis-reach-negatives``, ``synthesis-reach-edsm``); 0: none.
        failure_epsilon: the failures' random-action probability (1: a random policy).
    """

    train_envs: tuple[str, ...] = ("SlipperyDistShift1-v0",)
    eval_envs: tuple[str, ...] = tuple(ENV_IDS)
    seeds: tuple[int, ...] = (0, 1, 2)
    methods: tuple[str, ...] = field(default_factory=_all_methods)
    expert: str = "expert"
    n_demos: int = 100
    settings: dict[str, dict] = field(default_factory=lambda: {"gail": {"total_timesteps": 100_000}})
    demo_sizes: tuple[int, ...] = (1, 5, 20, 100)
    demo_size_methods: tuple[str, ...] = ("bc", "mce-irl", "synthesis-likelihood", "synthesis-reach")
    alergia_sweep: tuple[float, ...] = (1e-4, 1e-2, 0.05, 0.5, 2.0)
    eval_episodes: int = 100
    train_eval_episodes: int = 50
    workers: int = 2
    slip_forward: tuple[float, ...] = (0.0, 0.1, 0.2)
    risk_train_envs: tuple[str, ...] = ("SlipperyDistShift1-v0",)
    n_failures: int = 0
    failure_epsilon: float = 0.3

    def __post_init__(self) -> None:
        if not isinstance(self.n_failures, int) or self.n_failures < 0:
            raise ValueError(f"n_failures must be an integer >= 0, got {self.n_failures!r}")
        if not 0.0 <= self.failure_epsilon <= 1.0:
            raise ValueError(f"failure_epsilon must be in [0, 1], got {self.failure_epsilon}")
        for m in (self.expert, *self.methods, *self.demo_size_methods, *self.settings):
            learners.get(m)  # KeyError naming the known methods
        if self.expert not in self.methods:
            object.__setattr__(self, "methods", (self.expert, *self.methods))

    @classmethod
    def preset(cls, name: str = "full", seeds: int = 3, seed: int = 0, **overrides) -> CompareConfig:
        """``full`` (what ``make demo`` runs) or ``tiny`` (a quick look in about a minute), with
        ``seeds`` seeds from ``seed``; ``overrides`` replace any field."""
        kw: dict = {"seeds": tuple(range(seed, seed + seeds))}
        if name == "tiny":
            kw.update(TINY)
        elif name != "full":
            raise ValueError(f"preset must be full or tiny, got {name!r}")
        return cls(**{**kw, **overrides})

    def key(self) -> str:
        """A short hash of the settings that change results (not seeds or workers)."""
        d = dataclasses.asdict(self)
        for k in ("seeds", "workers"):
            d.pop(k)
        if not self.n_failures:  # without failures, the key of the runs from before they existed
            d.pop("n_failures")
            d.pop("failure_epsilon")
        d["configs"] = {m: learners.get(m).config(**self.settings.get(m, {})) for m in self.methods}
        return short_hash(d)

    def pipelines(self) -> list[tuple[str, int]]:
        """Every (training env, seed), the training env carrying its ``slip_forward``."""
        out = []
        for sf in self.slip_forward:
            for env in self.train_envs if sf == 0 else self.risk_train_envs:
                out += [(with_dynamics(env, sf), s) for s in self.seeds]
        return out

    def eval_envs_for(self, train_env: str) -> tuple[str, ...]:
        """The evaluation envs of a pipeline: :attr:`eval_envs` with its ``slip_forward``."""
        sf = EnvSpec.resolve(train_env).slip_forward
        return tuple(with_dynamics(e, sf) for e in self.eval_envs)

    def method_config(self, method: str):
        return learners.get(method).config(**self.settings.get(method, {}))


# The quick look (about a minute): one training layout, the expert at its full (fast) budget so
# that its demonstrations are good, fewer demonstrations, and small budgets for the others.
TINY = {
    "train_envs": ("SlipperyDistShift1-v0",),
    "n_demos": 20,
    "demo_sizes": (1, 20),
    "settings": {
        "gail": {"total_timesteps": 8192},
        "mce-irl": {"max_iter": 100},
        "mce-irl-labels": {"max_iter": 100},
        "mce-irl-labels-argmax": {"max_iter": 100},
    },
    "alergia_sweep": (0.05,),
    "eval_episodes": 50,
    "slip_forward": (0.0,),
}
EXPERT_FRACTION_WARNING = 0.9


def _pipeline_cell(cell: tuple[str, int, RunLayout], report) -> dict:
    train_env, seed, layout = cell
    return run_pipeline(train_env, seed, layout, report=report)


class PipelineError(ValueError):
    """A pipeline stopped on bad input (a corrupt file in the run folder, ...); the message says
    which pipeline, which file and why."""


def run_pipelines(
    layout: RunLayout,
    on_stage: Callable[[Stage], None] | None = None,
    backend: str = "pool",
    address: str | None = None,
) -> list[dict]:
    """Every (training layout, seed) pipeline as a cell of :func:`lfd.experiments.executor.execute`:
    in ``cfg.workers`` local processes (``backend="pool"``), or as Ray tasks (``"ray"``, or the
    cluster at ``address``); ``on_stage`` is called here for every finished stage."""
    cfg = layout.cfg
    cells = [(e, s, layout) for e, s in cfg.pipelines()]
    outcomes = execute(
        cells, _pipeline_cell, workers=cfg.workers, backend=backend, address=address, on_event=on_stage
    )
    failed = [(c[:2], o) for c, o in zip(cells, outcomes) if not o.ok]
    if failed:
        (env, seed), o = failed[0]
        if o.bad_input:  # a file of the run folder that cannot be used, and why: one line
            raise PipelineError(f"the pipeline of {env}, seed {seed}: {o.error.split(': ', 1)[-1]}")
        raise RuntimeError(f"the pipeline of {env}, seed {seed} failed: {o.error}\n{o.details}")
    return [o.value for o in outcomes]


def settings_line(cfg: CompareConfig) -> str:
    parts = [
        f"{m} {', '.join(f'{k}={v:,}' if isinstance(v, int) else f'{k}={v}' for k, v in s.items())}"
        for m, s in cfg.settings.items()
    ]
    return "; ".join(parts) if parts else "every method at its defaults"


def run_compare(
    cfg: CompareConfig | None = None,
    out: str | Path = "runs/compare",
    on_stage: Callable[[Stage], None] | None = None,
    backend: str = "pool",
    address: str | None = None,
) -> dict:
    """Run every pipeline, the studies, the tables and the plots (see the module docstring)."""
    from lfd.experiments.plots import plot_all

    cfg = cfg or CompareConfig()
    t_start = time.perf_counter()
    layout = RunLayout(Path(out), cfg)
    layout.out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(layout.config_json, dataclasses.asdict(cfg))
    results = run_pipelines(layout, on_stage, backend=backend, address=address)
    # The studies reuse the first pipeline's demonstrations.
    first = [e for e, _ in cfg.pipelines()]
    demo_rows = demo_size_study(first[0], cfg.seeds[0], layout)
    alergia_rows = [r for e in dict.fromkeys(first) for r in alergia_study(e, cfg.seeds[0], layout)]
    rows = [r for res in results for r in res["rows"]]
    warnings = flag_rows(rows, results)
    for r in rows:
        r["slip_forward"] = EnvSpec.resolve(r["eval_env"]).slip_forward
    own = [r for r in rows if r["eval_env"] == r["train_env"]]
    shifted = [r for r in rows if r["eval_env"] != r["train_env"]]
    risk_settings = [sf for sf in cfg.slip_forward if sf > 0]
    write_csv_atomic(layout.results_csv, own, COLUMNS)
    write_json_atomic(
        layout.results_json,
        {"config": dataclasses.asdict(cfg), "rows": own, "aggregate": aggregate(own, cfg.methods)},
    )
    write_csv_atomic(layout.transfer_csv, shifted, COLUMNS)
    write_csv_atomic(layout.demo_sizes_csv, demo_rows)
    write_csv_atomic(layout.alergia_csv, alergia_rows)
    plots = plot_all(layout, demo_rows, rows)
    wall = time.perf_counter() - t_start
    md = [
        "# Imitation learning vs. specification learning + synthesis",
        "",
        f"Config key `{cfg.key()}`; seeds {list(cfg.seeds)}; {cfg.n_demos} demonstrations; "
        + (
            f"{cfg.n_failures} recorded failures (epsilon {cfg.failure_epsilon:g}), for the learners of "
            "rejected traces only; "
            if cfg.n_failures
            else ""
        )
        + f"{cfg.eval_episodes} evaluation episodes per policy and layout; settings: {settings_line(cfg)}. "
        f"Wall time of this run: {wall:.0f} s.",
        "",
        "## Summary: exact P(success) / expected return, means over seeds",
        "",
        "Trained on the first column's layout (at each `slip_forward`, sf), evaluated on every "
        "layout at the same sf; frozen policies run unchanged, the others replan.",
        "",
        summary_table(rows, cfg.methods),
        "",
        "## On the training layout",
        "",
        markdown_table(aggregate(own, cfg.methods), transfer=False),
        "",
        "## Transfer (nothing retrained; methods that replan compose what they learned with the new model)",
        "",
        markdown_table(aggregate([r for r in shifted if r["slip_forward"] == 0], cfg.methods), transfer=True),
        "",
        *[
            line
            for sf in risk_settings
            for line in (
                f"## Under risk: slip_forward {sf} (a forward step slides sideways with probability {sf})",
                "",
                markdown_table(
                    aggregate([r for r in rows if r["slip_forward"] == sf], cfg.methods), transfer=True
                ),
                "",
            )
        ],
        *(["## Warnings", "", *[f"- ⚠ {w}" for w in warnings], ""] if warnings else []),
        "## Plots",
        "",
        *[f"- `{Path(p).relative_to(layout.out)}`" for p in plots],
        "",
    ]
    write_text_atomic(layout.results_md, "\n".join(md))
    return {
        "rows": own,
        "transfer": shifted,
        "demo_sizes": demo_rows,
        "alergia": alergia_rows,
        "plots": plots,
        "wall_time_s": wall,
        "warnings": warnings,
        "out": str(layout.out),
    }


def flag_rows(rows: list[dict], results: list[dict]) -> list[str]:
    """Mark (``row["flags"]``) and describe what makes a row untrustworthy: an expert below
    :data:`EXPERT_FRACTION_WARNING` of the optimum (every method learned from its poor
    demonstrations), and a specification whose synthesised value is 0 (it cannot be satisfied
    on that layout, so the controller acts blindly)."""
    warnings: list[str] = []
    weak = {}
    for res in results:
        frac = res.get("expert_fraction")
        if frac is not None and frac < EXPERT_FRACTION_WARNING:
            weak[(res["train_env"], res["seed"])] = frac
            warnings.append(
                f"the expert on {res['train_env']} (seed {res['seed']}) reached {frac:.0%} of the optimal value, "
                f"below {EXPERT_FRACTION_WARNING:.0%}: every method learned from poor demonstrations"
            )
    for r in rows:
        flags = []
        if (r["train_env"], r["seed"]) in weak:
            flags.append("weak expert")
        if r.get("predicted_value") == 0.0:
            flags.append("spec value 0")
            warnings.append(
                f"{r['method']} trained on {r['train_env']} (seed {r['seed']}) has value 0 on {r['eval_env']}: "
                "the learned specification cannot be satisfied there, so its controller acts blindly"
            )
        r["flags"] = flags
    return warnings
