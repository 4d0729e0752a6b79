"""The observation study (issue 17, item 6): how fast PPO, A2C and DQN experts learn from each
observation type, measured exactly through the model.

The grid is

    settings x algorithms x observation types x seeds,

where a **setting** is a training model: one layout (any env name :class:`envs.EnvSpec`
resolves, e.g. ``SlipperyDistShift1-v0``), or ``family:N``, the union (:func:`envs.union_mdp`)
of the first ``N`` layouts of the generated training family ``layout_family("train", N)``
(``generated:train:0`` to ``generated:train:N-1``): a block-diagonal model whose resets draw a
layout uniformly, whose exact optimum is the mean of its layouts' optima. An **algorithm** is
one of SB3's PPO (Schulman et al., arXiv:1707.06347, 2017), A2C (Mnih et al., ICML 2016) and DQN
(Mnih et al., Nature 2015), built by :func:`lfd.learners.rl.make_model` with the settings of
the expert-algorithm sweep (``sweeps/experts.yaml``: GAE lambda 0.95, separate ReLU MLPs of
128 x 128, 16 copies of the env, random non-terminal starts). An **observation type** is
served per state from :func:`envs.observation_table` by :class:`envs.SB3TabularVecEnv`:

* ``compact``: the one-hot ``(x, y, dir)``, float32 ``[W + H + 4]``;
* ``egocentric``: MiniGrid's 7x7x3 partial view, flattened, float32 ``[147]`` (MiniGrid's
  integer codes, unscaled);
* ``egocentric+compact``: the two concatenated, float32 ``[167]``;
* ``full`` and ``full+compact``: the whole grid (``[W * H * 3]``), for layouts of one size.

**Measures.** A policy over observations is a function of the tabular state, so its greedy
policy is the table ``pi[s] = argmax_a policy(obs_table[s])`` (``model.predict`` with
``deterministic=True``: the argmax of PPO's and A2C's action distribution, of DQN's Q-values),
and its exact expected return is :func:`lfd.exact.markov_stats` of that table on the model.
It is evaluated at step 0 and every ``eval_every`` environment steps (at the first callback
at or after each multiple: SB3 steps all copies at once) and at the end. A run *reaches* a
fraction ``threshold`` of the optimum at the first evaluation whose value is at least
``threshold * optimal_value`` (:func:`lfd.experiments.sweep.steps_to`); it may never do so.
Wall time is the training time to that point, the exact evaluations excluded.
:func:`summarise` aggregates over seeds: how many seeds reached, the mean steps and wall time
of those that did with a 95% confidence interval (Student's t, :func:`lfd.experiments.report.ci95`),
and the mean final value as a fraction of the optimum with its interval.

**Files.** :func:`run_grid` writes one JSON per finished run to ``OUT/cells/<key>.json``,
atomically (:func:`automata.atomic.write_json_atomic`), after the run; a second call skips
every cell whose file exists and was made with the same settings (a file made with other
settings is an error, never silently mixed in), so a killed study resumes where it stopped.
"""

from __future__ import annotations

import json
import logging
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from automata.atomic import write_json_atomic
from lfd.learners.base import setting

log = logging.getLogger(__name__)

ALGOS = ("ppo", "a2c", "dqn")
OBSERVATIONS = ("compact", "egocentric", "egocentric+compact", "full", "full+compact")
FAMILY_PREFIX = "family:"


class ObservationStudyError(ValueError):
    """A bad study configuration, setting name, or a results folder made with other settings."""


def _family_size(name: str) -> int | None:
    if not name.startswith(FAMILY_PREFIX):
        return None
    rest = name[len(FAMILY_PREFIX) :]
    if not rest.isdigit() or int(rest) < 1:
        raise ObservationStudyError(f"setting {name!r}: a family is family:N with N >= 1, e.g. family:10")
    return int(rest)


@dataclass(frozen=True)
class ObservationStudyConfig:
    """Settings of the observation study (see the module docstring); the defaults are the
    study of README.md."""

    settings: tuple[str, ...] = setting(
        ("SlipperyDistShift1-v0", "family:20"),
        "training models: env names, or family:N (the union of the first N generated training layouts)",
    )
    algos: tuple[str, ...] = setting(ALGOS, "RL algorithms: ppo, a2c, dqn")
    observations: tuple[str, ...] = setting(
        ("compact", "egocentric", "egocentric+compact", "full"),
        "observation types: compact, egocentric, egocentric+compact, full, full+compact",
    )
    seeds: tuple[int, ...] = setting((0, 1, 2, 3, 4), "training seeds (each seeds SB3 and the vector env)")
    total_timesteps: int = setting(100_000, "environment steps per run", min=1)
    eval_every: int = setting(5_000, "environment steps between exact evaluations", min=1)
    threshold: float = setting(0.99, "fraction of the exact optimum a run must reach", above=0, max=1)
    n_envs: int = setting(16, "parallel copies of the env", min=1)
    gae_lambda: float = setting(0.95, "GAE lambda of PPO and A2C", min=0, max=1)
    hidden: tuple[int, ...] = setting((128, 128), "MLP hidden sizes (ReLU)", min=1)

    def __post_init__(self) -> None:
        for f in fields(self):  # lists (from JSON or the command line) become tuples
            v = getattr(self, f.name)
            if isinstance(v, list):
                object.__setattr__(self, f.name, tuple(v))
        for name in ("total_timesteps", "eval_every", "n_envs"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ObservationStudyError(f"{name} must be an integer of at least 1, got {v!r}")
        if not all(isinstance(h, int) and h >= 1 for h in self.hidden) or not self.hidden:
            raise ObservationStudyError(f"hidden must be positive layer sizes, got {self.hidden!r}")
        if not all(isinstance(x, int) and not isinstance(x, bool) for x in self.seeds):
            raise ObservationStudyError(f"seeds must be integers, got {self.seeds!r}")
        if not 0 < self.threshold <= 1:
            raise ObservationStudyError(f"threshold must be in (0, 1], got {self.threshold!r}")
        if not 0 <= self.gae_lambda <= 1:
            raise ObservationStudyError(f"gae_lambda must be in [0, 1], got {self.gae_lambda!r}")
        for name, allowed in (("algos", ALGOS), ("observations", OBSERVATIONS)):
            bad = [x for x in getattr(self, name) if x not in allowed]
            if bad:
                raise ObservationStudyError(f"{name}: unknown {bad}; choose from {', '.join(allowed)}")
        for name in ("settings", "algos", "observations", "seeds"):
            vals = getattr(self, name)
            if not vals or len(set(vals)) != len(vals):
                raise ObservationStudyError(f"{name} must be a non-empty list without repeats, got {vals}")
        for s in self.settings:  # a malformed family:N or an unknown env fails here, before any training
            if _family_size(s) is None:
                import envs

                try:
                    envs.EnvSpec.resolve(s)
                except ValueError as e:
                    raise ObservationStudyError(f"setting {s!r}: {e}") from None

    def stamp(self) -> dict:
        """The settings a run's result depends on (not which cells the grid holds)."""
        d = asdict(self)
        for k in ("settings", "algos", "observations", "seeds"):
            d.pop(k)
        return {**d, "hidden": list(self.hidden)}

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


PRESETS: dict[str, ObservationStudyConfig] = {
    # The measured study of README.md ("The observation study"): 2 x 3 x 4 x 5 = 120 runs.
    "study": ObservationStudyConfig(),
    # Seconds: one layout, a few thousand steps, two observation types (tests and smoke runs).
    "tiny": ObservationStudyConfig(
        settings=("SlipperyDistShift1-v0",),
        algos=("ppo",),
        observations=("compact", "egocentric"),
        seeds=(0,),
        total_timesteps=2_048,
        eval_every=1_024,
        n_envs=8,
        hidden=(32,),
    ),
}


def preset(name: str = "study", **overrides: Any) -> ObservationStudyConfig:
    """A preset (:data:`PRESETS`) with some fields replaced (lists become tuples)."""
    if name not in PRESETS:
        raise ObservationStudyError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    known = {f.name for f in fields(ObservationStudyConfig)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ObservationStudyError(f"unknown setting(s) {unknown}; the settings are {sorted(known)}")
    fixed = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    return replace(PRESETS[name], **fixed)


# --- the pieces of one run -------------------------------------------------------------------
def setting_mdp(name: str):
    """The training model of a setting: ``family:N`` (see the module docstring) or an env name."""
    import envs

    n = _family_size(name)
    if n is None:
        return envs.EnvSpec.resolve(name).mdp()
    layouts = envs.layout_family("train", n)
    return envs.union_mdp([envs.compile_mdp(lay) for lay in layouts], name=f"family of {n} training layouts")


def obs_config(name: str):
    """The :class:`envs.ObsConfig` of an observation type of the study: grid views flattened."""
    import envs

    if name not in OBSERVATIONS:
        raise ObservationStudyError(f"unknown observation {name!r}; choose from {', '.join(OBSERVATIONS)}")
    return envs.ObsConfig(type=name, flat=True) if name in ("egocentric", "full") else envs.ObsConfig.of(name)


def greedy_policy(model, obs: str):
    """The model's greedy policy over the observation ``obs`` (one of :data:`OBSERVATIONS`), as the
    workbench runs it: :class:`lfd.policies.SB3Policy`, whose ``table(mdp)`` is the argmax action
    of ``model.predict`` in every state, read from :func:`envs.observation_table`."""
    from lfd.policies import SB3Policy

    return SB3Policy(model, name="observation-study", obs=obs_config(obs))


def exact_greedy_value(model, obs: str, mdp) -> float:
    """The exact expected return on ``mdp`` of the model's greedy policy over ``obs``
    (:func:`lfd.exact.exact`: a Markov chain through the model, no sampling)."""
    from lfd.exact import exact

    return float(exact(greedy_policy(model, obs), mdp).expected_return)


def reached(curve: Sequence[dict], threshold: float, optimal: float) -> tuple[int | None, float | None]:
    """Steps and wall seconds of the first curve point with ``exact_value >= threshold * optimal``
    (``None, None`` if none)."""
    from lfd.experiments.sweep import steps_to

    steps, secs = steps_to(curve, threshold, optimal)
    return (None, None) if steps is None else (int(steps), secs)


def stayed(curve: Sequence[dict], threshold: float, optimal: float) -> tuple[int | None, float | None]:
    """Steps and wall seconds of the first curve point from which every later point has
    ``exact_value >= threshold * optimal`` (``None, None`` if the last one is below)."""
    at = None
    for p in reversed(curve):
        if p["exact_value"] < threshold * optimal:
            break
        at = p
    return (None, None) if at is None else (int(at["timesteps"]), float(at.get("wall_time", float("nan"))))


class ExactCurve:
    """Records the exact value of a model's greedy policy over ``obs`` on ``mdp``: ``point(model, n)`` appends
    ``{timesteps, exact_value, wall_time}``; ``wall_time`` is the time since the curve started
    less the time spent in evaluations (training time only)."""

    def __init__(self, mdp, obs: str) -> None:
        self.mdp, self.obs = mdp, obs
        self.points: list[dict] = []
        self.t0 = time.perf_counter()
        self.eval_time = 0.0

    def point(self, model, timesteps: int) -> dict:
        t = time.perf_counter()
        wall = t - self.t0 - self.eval_time  # training time so far: the evaluations before excluded
        v = exact_greedy_value(model, self.obs, self.mdp)
        self.eval_time += time.perf_counter() - t
        p = {"timesteps": int(timesteps), "exact_value": v, "wall_time": wall}
        self.points.append(p)
        return p


def observation_ceiling(mdp, table: np.ndarray) -> dict:
    """How far a memoryless policy over the observations ``table`` can get on ``mdp``.

    States whose observations are equal must take the same action. Among the non-terminal states,
    ``distinct`` observations label ``states`` states; ``conflicted`` states share their observation
    with a state whose optimal actions (the argmax set of ``Q[0, s, :]``, within 1e-9) have none in
    common with theirs. ``lower_bound`` is the exact value, as a fraction of the optimum, of one
    policy over the observations: per observation, the action maximising ``sum_s rho(s) Q[0, s, a]``
    over its states, ``rho`` the expected visits of the stationary policy ``pi[0]`` from the initial
    distribution; so the best such policy gets at least this much (and at most the optimum). With
    no conflicted states, ``pi[0]`` itself is a policy over the observations."""
    from lfd.exact import markov_stats

    S, A = mdp.n_states, mdp.n_actions
    V, pi = mdp.optimal
    q = mdp.q_values(0, V[1])
    best = q >= q.max(axis=1, keepdims=True) - 1e-9
    rows = np.asarray(table).reshape(S, -1)
    nt = np.flatnonzero(~mdp.terminal)
    _, group = np.unique(rows, axis=0, return_inverse=True)
    group = group.reshape(-1)
    G = int(group.max()) + 1
    # an action is optimal for a whole group iff it is optimal for each of its non-terminal states
    common = np.ones((G, A), dtype=bool)
    np.logical_and.at(common, group[nt], best[nt])
    conflicted = int((~common[group[nt]].any(axis=1)).sum())
    P = mdp.T[np.arange(S) * A + np.asarray(pi[0], dtype=np.int64)]  # [S, S] under pi[0]
    d, rho = np.asarray(mdp.init, dtype=float), np.zeros(S)
    for _ in range(mdp.horizon):
        d = d * ~mdp.terminal
        rho += d
        d = d @ P
    score = np.zeros((G, A))
    np.add.at(score, group, rho[:, None] * q)
    choice = score.argmax(axis=1)[group]
    value = markov_stats(mdp, choice.astype(np.int64)).expected_return
    opt = float(mdp.optimal_value)
    return {
        "states": len(nt),
        "distinct": len(np.unique(group[nt])),
        "conflicted": conflicted,
        "lower_bound": float(value / opt) if opt > 0 else None,
    }


# --- one cell ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Cell:
    """One run: a setting, an algorithm, an observation type, a seed."""

    setting: str
    algo: str
    obs: str
    seed: int

    @property
    def key(self) -> str:
        safe = re.sub(r"[^A-Za-z0-9.+-]+", "-", self.setting).strip("-")
        return f"{safe}__{self.algo}__{self.obs}__s{self.seed}"


def cells(cfg: ObservationStudyConfig) -> list[Cell]:
    """The grid in the order it runs: seed by seed (then settings, algorithms, observation types),
    so that a study stopped early has every combination for its first seeds."""
    return [
        Cell(s, a, o, seed)
        for seed in cfg.seeds
        for s in cfg.settings
        for a in cfg.algos
        for o in cfg.observations
    ]


def run_cell(cfg: ObservationStudyConfig, cell: Cell, mdp=None) -> dict:
    """Train one run and return its result (nothing is written; :func:`run_grid` writes it).

    Returns:
        A JSON-ready dict: the cell's fields, ``optimal_value``, ``curve`` (list of
        ``{timesteps, exact_value, wall_time}``, from step 0), ``steps_to_threshold`` and
        ``seconds_to_threshold`` (None if never reached), ``final_value``, ``final_fraction``,
        ``final_success`` (exact P(goal) of the final greedy policy), ``final_actions`` (that
        policy, ``[S]`` actions), ``train_seconds``, ``env_steps``, ``n_states`` and ``obs_dim``.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    import envs
    from lfd.exact import markov_stats
    from lfd.learners._sb3 import set_torch_threads
    from lfd.learners.rl import RLConfig, make_model

    set_torch_threads(1)
    mdp = setting_mdp(cell.setting) if mdp is None else mdp
    ocfg = obs_config(cell.obs)
    table = np.asarray(envs.observation_table(mdp, ocfg))
    venv = envs.SB3TabularVecEnv(mdp, num_envs=cfg.n_envs, obs=ocfg, random_start=True, seed=cell.seed)
    rl = RLConfig(
        algo=cell.algo,
        total_timesteps=cfg.total_timesteps,
        gae_lambda=cfg.gae_lambda,
        n_envs=cfg.n_envs,
        hidden=tuple(cfg.hidden),
        curve_every=cfg.eval_every,
    )
    model = make_model(rl, venv, cell.seed)
    curve = ExactCurve(mdp, cell.obs)
    curve.point(model, 0)
    every = cfg.eval_every

    class _Eval(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next = every

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if n >= self.next:
                self.next = (n // every + 1) * every
                curve.point(self.model, n)
            return True

    model.learn(cfg.total_timesteps, callback=_Eval())
    if curve.points[-1]["timesteps"] == model.num_timesteps:
        # SB3 updates after the step's callback (PPO and A2C at the end of a rollout, DQN after
        # train_freq steps): a point taken at the last step may predate the last update.
        curve.points.pop()
    curve.point(model, model.num_timesteps)
    train_seconds = curve.points[-1]["wall_time"]
    opt = float(mdp.optimal_value)
    steps, secs = reached(curve.points, cfg.threshold, opt)
    final = curve.points[-1]["exact_value"]
    final_actions = greedy_policy(model, cell.obs).table(mdp)
    final_stats = markov_stats(mdp, final_actions)
    return {
        **asdict(cell),
        "key": cell.key,
        "stamp": cfg.stamp(),
        "optimal_value": opt,
        "n_states": int(mdp.n_states),
        "obs_dim": int(table.reshape(len(table), -1).shape[1]),
        "curve": curve.points,
        "steps_to_threshold": steps,
        "seconds_to_threshold": secs,
        "final_value": float(final),
        "final_fraction": float(final / opt) if opt > 0 else None,
        "final_success": float(final_stats.p_success),
        "train_seconds": float(train_seconds),
        "env_steps": int(model.num_timesteps),
        "final_actions": final_actions.tolist(),
    }


# --- the grid ---------------------------------------------------------------------------------
def cell_path(out: str | Path, cell: Cell) -> Path:
    return Path(out) / "cells" / f"{cell.key}.json"


def load_cell(cfg: ObservationStudyConfig, out: str | Path, cell: Cell) -> dict | None:
    """The stored result of a cell, or None if it has not run.

    Raises:
        ObservationStudyError: the file is not a result, or was made with other settings.
    """
    p = cell_path(out, cell)
    if not p.exists():
        return None
    try:
        row = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ObservationStudyError(f"{p}: not a readable result file ({e})") from None
    if not isinstance(row, dict) or "stamp" not in row:
        raise ObservationStudyError(f"{p}: not a result file of the observation study")
    if row["stamp"] != cfg.stamp():
        diff = sorted(
            k for k in set(row["stamp"]) | set(cfg.stamp()) if row["stamp"].get(k) != cfg.stamp().get(k)
        )
        raise ObservationStudyError(
            f"{p}: made with other settings ({', '.join(diff)} differ); use another --out or delete it"
        )
    return row


def run_grid(
    cfg: ObservationStudyConfig, out: str | Path, on_cell: Callable[[Cell, dict, bool], None] | None = None
) -> list[dict]:
    """Run every cell of ``cfg`` not yet in ``out/cells/`` (see the module docstring) in order,
    one at a time; the results of all cells, in :func:`cells` order.

    ``on_cell(cell, result, cached)`` is called after each cell (``cached``: read from its file).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "config.json", cfg.to_dict())
    results, mdps = [], {}
    for cell in cells(cfg):
        row = load_cell(cfg, out, cell)
        cached = row is not None
        if row is None:
            if cell.setting not in mdps:
                mdps[cell.setting] = setting_mdp(cell.setting)
            log.info("running %s", cell.key)
            row = run_cell(cfg, cell, mdps[cell.setting])
            write_json_atomic(cell_path(out, cell), row)
        results.append(row)
        if on_cell is not None:
            on_cell(cell, row, cached)
    return results


# --- the summary --------------------------------------------------------------------------------
def summarise(cfg: ObservationStudyConfig, results: Sequence[dict]) -> list[dict]:
    """One row per (setting, algorithm, observation): ``seeds``, ``reached`` (how many seeds
    reached the threshold), ``steps`` / ``seconds`` (mean and 95% CI half-width over the seeds
    that reached; None if none did), ``stayed`` and ``stayed_steps`` (likewise for the step from
    which the curve stays at the threshold to the end, :func:`stayed`), ``final_fraction`` and ``final_success`` (mean and half-width
    over all seeds), ``train_seconds`` (mean)."""
    from lfd.experiments.report import ci95

    rows = []
    for s in cfg.settings:
        for a in cfg.algos:
            for o in cfg.observations:
                rs = [r for r in results if (r["setting"], r["algo"], r["obs"]) == (s, a, o)]
                if not rs:
                    continue
                hit = [r for r in rs if r["steps_to_threshold"] is not None]
                kept = [stayed(r["curve"], cfg.threshold, r["optimal_value"]) for r in rs]
                kept = [k for k in kept if k[0] is not None]
                row = {
                    "setting": s,
                    "algo": a,
                    "obs": o,
                    "seeds": len(rs),
                    "reached": len(hit),
                    "steps": ci95([r["steps_to_threshold"] for r in hit]) if hit else None,
                    "seconds": ci95([r["seconds_to_threshold"] for r in hit]) if hit else None,
                    "stayed": len(kept),
                    "stayed_steps": ci95([k[0] for k in kept]) if kept else None,
                    "final_fraction": ci95([r["final_fraction"] for r in rs]),
                    "final_success": ci95([r["final_success"] for r in rs]),
                    "train_seconds": float(np.mean([r["train_seconds"] for r in rs])),
                }
                rows.append(row)
    return rows


def _pm(x: tuple[float, float] | None, fmt: str, scale: float = 1.0, n: int = 2) -> str:
    """``mean ± half-width``; over a single seed (``n`` 1) the value alone, marked so."""
    if x is None:
        return "not reached"
    m, h = x[0] / scale, x[1] / scale
    return f"{m:{fmt}} ± {h:{fmt}}" if n > 1 else f"{m:{fmt}} (1 seed)"


def markdown_table(cfg: ObservationStudyConfig, summary: Sequence[dict]) -> str:
    """The summary as a Markdown table (steps in thousands; ``±`` is the 95% CI half-width over
    the seeds that reached, for steps and seconds, and over all seeds for the final values)."""
    pct = f"{cfg.threshold * 100:g}%"
    head = (
        f"| setting | algorithm | observation | reached {pct} | steps to {pct} (k) | seconds to {pct} "
        f"| stayed at {pct} from (k) | final value / optimum | final P(success) | training s |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary:
        lines.append(
            f"| {r['setting']} | {r['algo'].upper()} | {r['obs']} | {r['reached']}/{r['seeds']} "
            f"| {_pm(r['steps'], '.1f', 1000.0, r['reached'])} | {_pm(r['seconds'], '.1f', 1.0, r['reached'])} "
            f"| {r['stayed']}/{r['seeds']}: {_pm(r['stayed_steps'], '.1f', 1000.0, r['stayed'])} "
            f"| {_pm(r['final_fraction'], '.3f', 1.0, r['seeds'])} | {_pm(r['final_success'], '.3f', 1.0, r['seeds'])} "
            f"| {r['train_seconds']:.1f} |"
        )
    return "\n".join(lines)


def ceiling_table(cfg: ObservationStudyConfig) -> str:
    """:func:`observation_ceiling` for every setting and observation type, as Markdown."""
    import envs

    lines = [
        "| setting | observation | non-terminal states | distinct observations | conflicted states "
        "| a policy over observations gets (of the optimum) |",
        "|---|---|---|---|---|---|",
    ]
    for s in cfg.settings:
        mdp = setting_mdp(s)
        for o in cfg.observations:
            c = observation_ceiling(mdp, np.asarray(envs.observation_table(mdp, obs_config(o))))
            lines.append(
                f"| {s} | {o} | {c['states']} | {c['distinct']} | {c['conflicted']} | {c['lower_bound']:.3f} |"
            )
    return "\n".join(lines)


def plot_curves(cfg: ObservationStudyConfig, results: Sequence[dict], path: str | Path) -> Path:
    """Mean exact value (fraction of the optimum) against environment steps, one panel per setting
    and algorithm, one line per observation type, shaded between the seeds' minimum and maximum;
    written to ``path`` (PNG) atomically."""
    from matplotlib.figure import Figure

    from lfd.experiments.plots import save_figure

    fig = Figure(figsize=(3.6 * len(cfg.algos), 2.8 * len(cfg.settings)))
    axes = fig.subplots(len(cfg.settings), len(cfg.algos), squeeze=False)
    for i, s in enumerate(cfg.settings):
        for j, a in enumerate(cfg.algos):
            ax = axes[i][j]
            for o in cfg.observations:
                rs = [r for r in results if (r["setting"], r["algo"], r["obs"]) == (s, a, o)]
                if not rs:
                    continue
                n = min(len(r["curve"]) for r in rs)
                x = np.array([p["timesteps"] for p in rs[0]["curve"][:n]]) / 1000
                y = np.array([[p["exact_value"] / r["optimal_value"] for p in r["curve"][:n]] for r in rs])
                (line,) = ax.plot(x, y.mean(axis=0), label=o)
                ax.fill_between(x, y.min(axis=0), y.max(axis=0), color=line.get_color(), alpha=0.15)
            ax.axhline(cfg.threshold, color="grey", lw=0.8, ls="--")
            ax.set_ylim(-0.02, 1.02)
            ax.set_title(f"{a.upper()} on {s}", fontsize=9)
            ax.set_xlabel("environment steps (k)", fontsize=8)
            if j == 0:
                ax.set_ylabel("exact value / optimum", fontsize=8)
    axes[0][0].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return save_figure(fig, Path(path))
