"""The MULTIPOLAR study: transfer from black-box source policies against PPO from scratch.

MULTIPOLAR (Barekatain et al., IJCAI 2020; :mod:`lfd.learners.multipolar`) learns a
policy for a target environment from the actions of ``K`` source policies trained under
other dynamics. The study reproduces the paper's Acrobot experiment and runs the same
protocol on the gridworld family, as a local loop over

    target environments x source sets x seeds x variants,

every variant trained with the same PPO settings and step budget on the target:

* ``ppo``: PPO from scratch (SB3's ``MlpPolicy``; on the gridworld the ``expert`` learner);
* ``multipolar``: K = 4 sources (the ``multipolar`` learner on the gridworld);
* ablations: ``multipolar-k1``, ``multipolar-k2`` (K = 1, 2; the sources are the first of
  the K = 4 set), ``no-residual`` (no ``f_b``), ``bad-2of4`` and ``bad-4of4`` (2 or 4 of
  the 4 sources trained where actions have the opposite effect: Acrobot with reversed
  torques, gridworlds with ``slip`` near 1 so that turns go the other way).

For target ``j`` and seed ``s``, the source set is drawn from the pool of sources by a
generator seeded with ``(family_seed, j, s)``; the pool is trained on members of the
family's source stream, disjoint from the targets'. Acrobot follows the authors' code
(github.com/omron-sinicx/multipolar, ``hyperparams/multipolar-ppo2.yml``): PPO with 16
envs x 256 steps, 8 minibatches, 4 epochs, GAE lambda 0.94, gamma 0.99, no entropy bonus,
learning rate 2.5e-4 (stable-baselines' PPO2 default). They train 200k steps on the target
and normalise observations and rewards. Here the ``full`` preset trains 100k steps on the
target and 200k for each source (on this project's 2 shared cores; PPO from scratch reaches
about -110 at 40k steps and -70 by 100k on a sampled Acrobot, so 100k steps cover the learning
phase the AUC measures), and normalises rewards only (``VecNormalize(norm_obs=False)``), so
that the black-box sources receive the raw observation the target env produces.

**Measures.** The learning curve of a run is, on Acrobot, the mean return of the
training episodes that ended in each ``curve_bin`` steps (the paper's measure uses training
episodes too) and, on the gridworld, the exact value of the greedy policy after each PPO
update (the models are exact: ``SB3Policy.exact_value``). Curves are normalised to
``[0, 1]``: Acrobot's return ``R`` (-500 when the 500-step limit passes without a swing-up)
as ``(R + 500) / 500``; the gridworld's value as a fraction of the target's optimum
(``mdp.optimal_value``). The area under the normalised curve over the budget divided by the
budget is the run's AUC (1 is the best possible); the steps to a threshold are the first
curve point at or above ``threshold`` (normalised). The check of the issue is the ratio of
median AUCs, MULTIPOLAR over PPO, over all (target, seed) runs, with a bootstrap 95% CI that
resamples targets (all seeds of a drawn target together).

On the gridworld the references need no training on the target: the exact optimum
(replanning on the target's exact model), each source's exact value there unchanged, and
replanning on a model learned from the same number of steps (uniformly random actions from
random starts, maximum-likelihood transition counts, unseen pairs as self-loops).

Every finished run is a JSON file in ``out/cells/``; a restart skips finished runs whose
settings are unchanged. :func:`run_study` writes ``results.csv`` (one row per run),
``summary.csv``/``summary.json``/``summary.md``, ``curves.csv`` and ``plots/*.png``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from automata.atomic import write_json_atomic, write_text_atomic
from envs import AcrobotFamily, AcrobotParams, EnvSpec, GridFamily, TabularMDP
from lfd.experiments.layout import short_hash
from lfd.learners.expert import PRESETS, PPOConfig, Preset
from lfd.learners.multipolar import ScaleMode

log = logging.getLogger(__name__)

ACROBOT_WORST = -500.0  # the return of an episode that times out (500 steps of -1)


class Family(str, Enum):
    acrobot = "acrobot"
    gridworld = "gridworld"


@dataclass(frozen=True)
class Variant:
    """One way of learning the target.

    Attributes:
        name: its name in the tables.
        k: the number of sources (0: PPO from scratch).
        residual: MULTIPOLAR's residual network ``f_b``.
        scales: learned or fixed scales.
        bad: how many of the ``k`` sources come from the bad pool.
    """

    name: str
    k: int
    residual: bool = True
    scales: ScaleMode = ScaleMode.learned
    bad: int = 0


VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant("ppo", 0),
        Variant("multipolar", 4),
        Variant("multipolar-k1", 1),
        Variant("multipolar-k2", 2),
        Variant("no-residual", 4, residual=False),
        Variant("bad-2of4", 4, bad=2),
        Variant("bad-4of4", 4, bad=4),
    )
}
MAIN = ("ppo", "multipolar")
ABLATIONS = ("multipolar-k1", "multipolar-k2", "no-residual", "bad-2of4", "bad-4of4")

# The authors' Acrobot settings (hyperparams/multipolar-ppo2.yml; PPO2's default learning rate).
ACROBOT_PPO = PPOConfig(
    total_timesteps=200_000,
    learning_rate=2.5e-4,
    n_steps=256,
    n_envs=16,
    n_minibatches=8,
    n_epochs=4,
    gamma=0.99,
    gae_lambda=0.94,
    clip_range=0.2,
    ent_coef=0.0,
    net_arch=(64, 64),
    activation="tanh",
    random_start=False,
)


@dataclass(frozen=True)
class StudyConfig:
    """Settings of one study (see the module docstring); :func:`preset` gives the standard ones.

    Attributes:
        family: ``acrobot`` or ``gridworld``.
        targets, sources, bad_sources: the families of target envs, of the pool of sources, and
            of the bad sources (different seed streams).
        n_targets: target environments; ``seeds``: runs per target and variant (each seed also
            draws its own source set).
        variants: the variants to run (keys of :data:`VARIANTS`).
        ablation_targets: variants outside :data:`MAIN` run on the first this many targets
            only (None: on all).
        budget: environment steps of every run on a target.
        ppo: PPO settings of every run on a target (its ``total_timesteps`` is ``budget``).
        n_sources, n_bad_sources: sizes of the pools.
        source_budget, source_ppo: how the sources are trained (gridworld: the expert's PPO
            settings ``source_ppo``, trained by the ``expert`` learner).
        threshold: the normalised value whose first crossing is "steps to threshold".
        curve_bin: Acrobot: training episodes are averaged per this many steps.
        eval_episodes: Acrobot: greedy episodes on the target at the end of each run.
        family_seed: seeds the families and the source sets.
        workers: processes.
    """

    family: Family
    targets: GridFamily | AcrobotFamily
    sources: GridFamily | AcrobotFamily
    bad_sources: GridFamily | AcrobotFamily
    n_targets: int = 10
    seeds: tuple[int, ...] = (0, 1, 2)
    variants: tuple[str, ...] = MAIN + ABLATIONS
    ablation_targets: int | None = 5
    budget: int = 100_000
    ppo: PPOConfig = ACROBOT_PPO
    n_sources: int = 8
    n_bad_sources: int = 4
    source_budget: int = 200_000
    source_ppo: PPOConfig = ACROBOT_PPO
    threshold: float = 0.8
    curve_bin: int = 5_000
    eval_episodes: int = 10
    family_seed: int = 0
    workers: int = 2

    def __post_init__(self) -> None:
        object.__setattr__(self, "family", Family(self.family))
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown:
            raise ValueError(f"unknown variants {unknown}; known: {', '.join(VARIANTS)}")
        for v in self.variants:
            var = VARIANTS[v]
            if var.k - var.bad > self.n_sources or var.bad > self.n_bad_sources:
                raise ValueError(f"{v} needs {var.k - var.bad} good and {var.bad} bad sources")
        if self.budget < self.ppo.n_steps * self.ppo.n_envs:
            raise ValueError(f"budget {self.budget} is less than one PPO rollout")

    def to_dict(self) -> dict:
        return json.loads(json.dumps(dataclasses.asdict(self), default=str))


def preset(family: Family | str, name: str = "full", **overrides: Any) -> StudyConfig:
    """``full`` (the study in the README) or ``tiny`` (two targets, small budgets, seconds)."""
    family = Family(family)
    if family is Family.acrobot:
        kw: dict[str, Any] = {
            "targets": AcrobotFamily(stream=1),
            "sources": AcrobotFamily(stream=0),
            "bad_sources": AcrobotFamily(torque_sign=-1.0, stream=2),
            "budget": 100_000,
            "source_budget": 200_000,
            "curve_bin": 5_000,
        }
        if name == "tiny":
            small = replace(ACROBOT_PPO, n_envs=4, n_steps=128)
            kw.update(
                n_targets=2,
                seeds=(0,),
                variants=("ppo", "multipolar-k2", "bad-2of4"),
                ablation_targets=None,
                budget=1024,
                ppo=small,
                n_sources=2,
                n_bad_sources=2,
                source_budget=512,
                source_ppo=small,
                curve_bin=256,
                eval_episodes=1,
                workers=1,
            )
    else:
        fast = PRESETS[Preset.fast]
        kw = {
            "targets": GridFamily(stream=1),
            "sources": GridFamily(stream=0),
            "bad_sources": GridFamily(slip=(0.95, 1.0), stream=2),
            "ppo": fast,
            "budget": 30_720,
            "source_ppo": fast,
            "source_budget": 40_960,
            "threshold": 0.9,
        }
        if name == "tiny":
            kw.update(
                n_targets=2,
                seeds=(0,),
                variants=("ppo", "multipolar-k2", "multipolar-k1"),
                ablation_targets=None,
                budget=2048,
                n_sources=2,
                n_bad_sources=1,
                source_budget=2048,
                workers=1,
            )
    if name not in ("full", "tiny"):
        raise ValueError(f"preset must be full or tiny, got {name!r}")
    return StudyConfig(family=family, **{**kw, **overrides})


# --- members, source sets, cells ----------------------------------------------------------
def _member_dict(m: EnvSpec | AcrobotParams) -> dict:
    return m.to_dict()


def _member_name(m: EnvSpec | AcrobotParams) -> str:
    return m.layout.name if isinstance(m, EnvSpec) else m.name


@dataclass(frozen=True)
class Members:
    """The sampled environments of a study."""

    targets: list
    good: list
    bad: list

    @classmethod
    def of(cls, cfg: StudyConfig) -> Members:
        return cls(
            cfg.targets.sample(cfg.n_targets, seed=cfg.family_seed),
            cfg.sources.sample(cfg.n_sources, seed=cfg.family_seed),
            cfg.bad_sources.sample(cfg.n_bad_sources, seed=cfg.family_seed),
        )


def source_set(cfg: StudyConfig, variant: Variant, target: int, seed: int) -> list[tuple[str, int]]:
    """The ``(pool, index)`` of each source of a run: the first ``k - bad`` of a permutation of
    the good pool drawn for ``(family_seed, target, seed)`` (so K = 1 and 2 take the first of
    the K = 4 set), then ``bad`` of the bad pool."""
    rng = np.random.default_rng(np.random.SeedSequence((cfg.family_seed, 7, target, seed)))
    good = rng.permutation(cfg.n_sources)
    bad = rng.permutation(cfg.n_bad_sources)
    n_good = variant.k - variant.bad
    return [("good", int(i)) for i in good[:n_good]] + [("bad", int(i)) for i in bad[: variant.bad]]


@dataclass(frozen=True)
class Cell:
    """One run: a variant on a target with a seed."""

    variant: str
    target: int
    seed: int

    @property
    def stem(self) -> str:
        return f"t{self.target:02d}-s{self.seed}"


def cells(cfg: StudyConfig) -> list[Cell]:
    """The runs, the main variants first (so that a partial study already answers the check)."""
    out = []
    for v in sorted(cfg.variants, key=lambda v: (v not in MAIN, cfg.variants.index(v))):
        n = (
            cfg.n_targets
            if v in MAIN or cfg.ablation_targets is None
            else min(cfg.ablation_targets, cfg.n_targets)
        )
        out += [Cell(v, j, s) for j in range(n) for s in cfg.seeds]
    return out


# --- training -------------------------------------------------------------------------------
def acrobot_venv(params: AcrobotParams, n_envs: int, seed: int, gamma: float):
    """``n_envs`` Monitor-wrapped copies of ``params.make()`` in SB3's ``DummyVecEnv``, rewards
    normalised (``VecNormalize(norm_obs=False)``: the policy and the sources see raw observations)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = DummyVecEnv([lambda: Monitor(params.make()) for _ in range(n_envs)])
    venv.seed(seed)
    return VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=gamma)


def _episode_logger():
    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodeLog(BaseCallback):
        """``(timesteps, return, length)`` of every finished training episode (Monitor's)."""

        def __init__(self) -> None:
            super().__init__()
            self.episodes: list[tuple[int, float, int]] = []

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                ep = info.get("episode")
                if ep is not None:
                    self.episodes.append((int(self.num_timesteps), float(ep["r"]), int(ep["l"])))
            return True

    return EpisodeLog()


def train_acrobot(
    params: AcrobotParams,
    ppo: PPOConfig,
    seed: int,
    sources: Sequence[Any] | None = None,
    residual: bool = True,
    scales: ScaleMode = ScaleMode.learned,
):
    """PPO on one Acrobot for ``ppo.total_timesteps`` steps: SB3's ``MlpPolicy`` (``sources``
    None) or MULTIPOLAR's policy with ``sources``. Returns ``(model, episodes)``."""
    from lfd.learners._sb3 import make_ppo, set_torch_threads
    from lfd.learners.multipolar import make_multipolar_ppo

    set_torch_threads(1)
    venv = acrobot_venv(params, ppo.n_envs, seed, ppo.gamma)
    if sources is None:
        model = make_ppo(venv, seed, ppo)
    else:
        model = make_multipolar_ppo(venv, seed, ppo, sources, residual, scales)
    cb = _episode_logger()
    model.learn(ppo.total_timesteps, callback=cb)
    return model, cb.episodes


def acrobot_greedy_returns(model, params: AcrobotParams, episodes: int, seed: int) -> list[float]:
    """Returns of ``episodes`` greedy episodes (``predict(deterministic=True)``), stepped together."""
    envs_ = [params.make() for _ in range(episodes)]
    obs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(envs_)])
    ret = np.zeros(episodes)
    live = np.ones(episodes, dtype=bool)
    while live.any():
        idx = np.flatnonzero(live)
        a, _ = model.predict(obs[idx], deterministic=True)
        for i, act in zip(idx, np.asarray(a).reshape(-1)):
            o, r, term, trunc, _ = envs_[i].step(int(act))
            obs[i], ret[i] = o, ret[i] + r
            live[i] = not (term or trunc)
    return ret.tolist()


def train_acrobot_source(
    params: AcrobotParams, folder: Path, ppo: PPOConfig, seed: int, eval_episodes: int = 10
) -> Path:
    """One Acrobot source: SB3's PPO ``model.zip`` and ``source.json`` (its parameters, final
    training return and the mean return of ``eval_episodes`` greedy episodes)."""
    if (folder / "source.json").exists():
        return folder
    t0 = time.perf_counter()
    model, episodes = train_acrobot(params, ppo, seed)
    folder.mkdir(parents=True, exist_ok=True)
    from automata.atomic import atomic_path

    with atomic_path(folder / "model.zip", suffix=".zip") as tmp:
        model.save(tmp)
    last = [r for _, r, _ in episodes[-100:]]
    write_json_atomic(
        folder / "source.json",
        {
            "params": params.to_dict(),
            "name": params.name,
            "seed": seed,
            "timesteps": int(model.num_timesteps),
            "final_train_return": float(np.mean(last)) if last else None,
            "greedy_return": float(
                np.mean(acrobot_greedy_returns(model, params, eval_episodes, 50_000 + seed))
            ),
            "wall_s": time.perf_counter() - t0,
        },
    )
    return folder


def load_acrobot_source(folder: str | Path):
    """A saved Acrobot source (a folder written by :func:`train_acrobot_source`) as a black box
    (asked ``predict`` only)."""
    from stable_baselines3 import PPO

    from lfd.learners.multipolar import PredictSource

    folder = Path(folder)
    meta = json.loads((folder / "source.json").read_text())
    return PredictSource(PPO.load(folder / "model.zip", device="cpu"), meta["name"])


def _preset_of(ppo: PPOConfig) -> Preset:
    """The expert's preset with these PPO settings (the gridworld learners take presets)."""
    for p, c in PRESETS.items():
        if replace(c, total_timesteps=0) == replace(ppo, total_timesteps=0):
            return p
    raise ValueError(
        f"gridworld runs use the expert's PPO presets ({', '.join(p.value for p in PRESETS)}); got {ppo}"
    )


def train_grid_source(spec: EnvSpec, folder: Path, ppo: PPOConfig, budget: int, seed: int) -> Path:
    """One gridworld source: the ``expert`` learner (PPO, the preset whose settings are ``ppo``)."""
    from lfd.learners.expert import train_expert

    if (folder / "metrics.json").exists():
        return folder
    train_expert(
        spec,
        folder,
        preset=_preset_of(ppo),
        timesteps=budget,
        seed=seed,
        checkpoint_every=10**12,
        eval_episodes=0,
    )
    return folder


def train_sources(
    members: Sequence[EnvSpec | AcrobotParams],
    out: str | Path,
    budget: int,
    ppo: PPOConfig | None = None,
    seed: int = 0,
    workers: int = 1,
    eval_episodes: int = 10,
) -> list[Path]:
    """Train one PPO source policy on each member of a family into ``out/0``, ``out/1``, ...
    (gridworld members with the ``expert`` learner and the tabular vector env, PPO settings
    of ``ppo``, default the ``fast`` preset; Acrobot members with SB3's PPO on a vector env,
    default :data:`ACROBOT_PPO`, then ``eval_episodes`` greedy episodes). Source ``i`` is trained
    with seed ``seed + i``; finished sources are kept."""
    out = Path(out)
    jobs = [(m, out / str(i), ppo, budget, seed + i, eval_episodes) for i, m in enumerate(members)]
    _run_jobs(_source_job, jobs, workers)
    return [j[1] for j in jobs]


def _source_job(
    member, folder: Path, ppo: PPOConfig | None, budget: int, seed: int, eval_episodes: int = 10
) -> dict:
    t0 = time.perf_counter()
    if isinstance(member, AcrobotParams):
        train_acrobot_source(
            member, folder, replace(ppo or ACROBOT_PPO, total_timesteps=budget), seed, eval_episodes
        )
    else:
        train_grid_source(member, folder, ppo or PRESETS[Preset.fast], budget, seed)
    return {"folder": str(folder), "seconds": time.perf_counter() - t0}


def _run_jobs(
    fn: Callable, jobs: list[tuple], workers: int, on_done: Callable[[Any], None] | None = None
) -> list:
    if workers <= 1 or len(jobs) <= 1:
        res = []
        for j in jobs:
            res.append(fn(*j))
            if on_done is not None:
                on_done(res[-1])
        return res
    results = []
    from lfd.experiments.executor import worker_pool

    with worker_pool(workers) as pool:
        futures = [pool.submit(fn, *j) for j in jobs]
        for f in pool.as_completed(futures):
            results.append(f.result())
            if on_done is not None:
                on_done(results[-1])
    return results


# --- the measures ---------------------------------------------------------------------------
def binned_curve(episodes: Sequence[tuple[int, float, int]], budget: int, width: int) -> list[dict]:
    """Mean return of the episodes that ended in each ``(k - 1) * width < t <= k * width``,
    one point per bin at ``t = k * width`` (a bin without episodes repeats the previous one)."""
    edges = np.arange(width, budget + width, width)
    t = np.array([e[0] for e in episodes], dtype=np.int64)
    r = np.array([e[1] for e in episodes], dtype=np.float64)
    out, prev = [], ACROBOT_WORST
    lo = 0
    for hi in edges:
        sel = (t > lo) & (t <= hi)
        val = float(r[sel].mean()) if sel.any() else prev
        out.append({"timesteps": int(min(hi, budget)), "return": val, "episodes": int(sel.sum())})
        prev, lo = val, hi
    return out


def auc(steps: Sequence[float], values: Sequence[float], budget: int, step_function: bool) -> float:
    """Area under a normalised curve over ``[0, budget]`` divided by ``budget``.

    ``step_function``: each value holds over the bin that ends at its step (binned training
    returns); otherwise the values are points joined linearly (the trapezoid rule)."""
    x, y = np.asarray(steps, dtype=float), np.asarray(values, dtype=float)
    if step_function:
        left = np.concatenate([[0.0], x[:-1]])
        widths = np.clip(np.minimum(x, budget) - left, 0, None)
        return float((widths * y).sum() / budget)
    keep = x <= budget
    x, y = x[keep], y[keep]
    return float(np.trapezoid(y, x) / budget) if len(x) > 1 else float(y[0]) if len(y) else 0.0


def steps_to(steps: Sequence[int], values: Sequence[float], threshold: float) -> int | None:
    """The first step whose normalised value is at least ``threshold``, or None."""
    for s, v in zip(steps, values):
        if v >= threshold - 1e-12:
            return int(s)
    return None


def _ratio(a: float, b: float) -> float:
    return float(a / b) if b > 0 else (float("nan") if a == 0 else float("inf"))


def bootstrap_ratio(
    a: dict[int, list[float]], b: dict[int, list[float]], n: int = 10_000, seed: int = 0
) -> tuple[float, float, float]:
    """``median(a) / median(b)`` over all values and its 95% percentile CI, resampling the keys
    (targets) with replacement and keeping all values of a drawn key together (``nan`` where
    both medians are 0)."""
    keys = sorted(set(a) & set(b))
    rng = np.random.default_rng(seed)
    point = _ratio(
        np.median(np.concatenate([a[k] for k in keys])), np.median(np.concatenate([b[k] for k in keys]))
    )
    ratios = np.empty(n)
    for i in range(n):
        pick = rng.choice(len(keys), size=len(keys), replace=True)
        va = np.concatenate([a[keys[p]] for p in pick])
        vb = np.concatenate([b[keys[p]] for p in pick])
        ratios[i] = _ratio(np.median(va), np.median(vb))
    if np.isnan(ratios).any():
        return point, float("nan"), float("nan")
    lo, hi = np.percentile(ratios, [2.5, 97.5])
    return point, float(lo), float(hi)


def certainty_equivalence_value(mdp: TabularMDP, steps: int, seed: int, n_envs: int = 16) -> float:
    """Exact value on ``mdp`` of the policy planned on a model learned from ``steps`` transitions
    (uniformly random actions, random non-terminal starts; maximum-likelihood counts, pairs
    never tried as self-loops; the layout, rewards and terminal cells known)."""
    import scipy.sparse as sp

    from envs import TabularSimulator

    S, A = mdp.n_states, mdp.n_actions
    sim = TabularSimulator(mdp, n_envs, random_start=True, seed=seed)
    rng = np.random.default_rng(seed + 1)
    sim.reset()
    counts = np.zeros((S * A, S))
    for _ in range(max(1, steps // n_envs)):
        a = rng.integers(A, size=n_envs)
        s = sim.s.copy()
        s2, _, term, trunc = sim.step(a)
        np.add.at(counts, (s * A + a, s2), 1.0)
        sim.reset(term | trunc)
    rows = np.arange(S * A)
    seen = counts.sum(1) > 0
    counts[rows[~seen], rows[~seen] // A] = 1.0
    term = np.repeat(mdp.terminal, A)
    counts[term] = 0.0
    counts[rows[term], rows[term] // A] = 1.0
    T_hat = sp.csr_matrix(counts / counts.sum(1, keepdims=True))
    model = dataclasses.replace(mdp, T=T_hat)
    return mdp.policy_value(np.asarray(model.optimal[1]))


# --- one run --------------------------------------------------------------------------------
def _cell_key(cfg: StudyConfig, members: Members, cell: Cell) -> str:
    var = VARIANTS[cell.variant]
    srcs = [
        {
            "member": _member_dict(getattr(members, pool)[i]),
            "seed": cfg.family_seed + i + (0 if pool == "good" else 1000),
        }
        for pool, i in source_set(cfg, var, cell.target, cell.seed)
    ]
    return short_hash(
        {
            "variant": dataclasses.asdict(var),
            "target": _member_dict(members.targets[cell.target]),
            "seed": cell.seed,
            "budget": cfg.budget,
            "ppo": dataclasses.asdict(cfg.ppo),
            "sources": srcs,
            "source_budget": cfg.source_budget,
            "source_ppo": dataclasses.asdict(cfg.source_ppo),
            "curve_bin": cfg.curve_bin if cfg.family is Family.acrobot else None,
            "eval_episodes": cfg.eval_episodes if cfg.family is Family.acrobot else None,
        }
    )


def _source_folder(out: Path, pool: str, i: int) -> Path:
    return out / "sources" / pool / str(i)


def run_cell(cfg: StudyConfig, out: Path, cell: Cell) -> dict:
    """Train one run (or read it from ``out/cells``) and return its row."""
    from lfd.learners._sb3 import set_torch_threads

    set_torch_threads(1)
    members = Members.of(cfg)
    key = _cell_key(cfg, members, cell)
    path = out / "cells" / cell.variant / f"{cell.stem}.json"
    if path.exists():
        old = json.loads(path.read_text())
        if old.get("key") == key:
            return old
    var = VARIANTS[cell.variant]
    target = members.targets[cell.target]
    chosen = source_set(cfg, var, cell.target, cell.seed)
    folders = [_source_folder(out, pool, i) for pool, i in chosen]
    ppo = replace(cfg.ppo, total_timesteps=cfg.budget)
    t0 = time.perf_counter()
    if cfg.family is Family.acrobot:
        sources = [load_acrobot_source(f) for f in folders] if var.k else None
        model, episodes = train_acrobot(target, ppo, cell.seed, sources, var.residual, var.scales)
        wall = time.perf_counter() - t0
        curve = binned_curve(episodes, cfg.budget, cfg.curve_bin)
        steps = [p["timesteps"] for p in curve]
        raw = [p["return"] for p in curve]
        norm = [(r - ACROBOT_WORST) / -ACROBOT_WORST for r in raw]
        greedy = acrobot_greedy_returns(model, target, cfg.eval_episodes, 90_000 + cell.seed)
        final = {"final_return": float(np.mean(greedy)), "final_train_return": raw[-1]}
        step_fn = True
    else:
        from lfd.learners.expert import PPOExpert
        from lfd.learners.multipolar import Multipolar, MultipolarConfig

        run_dir = out / "cells" / cell.variant / cell.stem
        preset_ = _preset_of(ppo)
        if var.k == 0:
            from lfd.learners.expert import ExpertConfig

            res = PPOExpert("ppo").train(
                None,
                target,
                ExpertConfig(preset_, cfg.budget, checkpoint_every=10**12),
                seed=cell.seed,
                out=run_dir,
                eval_episodes=0,
                resume=False,
                overwrite=True,
            )
        else:
            mcfg = MultipolarConfig(
                sources=tuple(str(f) for f in folders),
                preset=preset_,
                total_timesteps=cfg.budget,
                residual=var.residual,
                scales=var.scales,
            )
            res = Multipolar(cell.variant).train(
                None, target, mcfg, seed=cell.seed, out=run_dir, eval_episodes=0, resume=False, overwrite=True
            )
        wall = time.perf_counter() - t0
        opt = target.mdp().optimal_value
        curve = [{"timesteps": p["timesteps"], "exact_value": p["exact_value"]} for p in res.curve]
        steps = [p["timesteps"] for p in curve]
        raw = [p["exact_value"] for p in curve]
        norm = [v / opt for v in raw]
        final = {"final_exact_value": raw[-1], "optimal_value": opt}
        model = res.policy.model
        step_fn = False
    row = {
        "key": key,
        "variant": cell.variant,
        "target": cell.target,
        "target_name": _member_name(target),
        "seed": cell.seed,
        "k": var.k,
        "sources": [f"{pool}/{i}" for pool, i in chosen],
        "auc": auc(steps, norm, cfg.budget, step_fn),
        **{f"auc_{q}": auc(steps, norm, int(cfg.budget * q / 100), step_fn) for q in (25, 50, 75)},
        "steps_to_threshold": steps_to(steps, norm, cfg.threshold),
        "final_normalised": norm[-1],
        **final,
        "wall_s": wall,
        "curve_steps": steps,
        "curve": raw,
        "curve_normalised": norm,
    }
    if var.k:
        from lfd.learners.multipolar import scales_of

        row["scales"] = scales_of(model).tolist()
    write_json_atomic(path, row)
    return row


def _cell_job(cfg: StudyConfig, out: Path, cell: Cell) -> dict:
    t0 = time.perf_counter()
    row = run_cell(cfg, out, cell)
    log.info("%s %s done in %.1f s", cell.variant, cell.stem, time.perf_counter() - t0)
    return row


# --- the study ------------------------------------------------------------------------------
@dataclass(frozen=True)
class StudyResult:
    """What :func:`run_study` measured: one row per run, the summary, the references, and the
    study's wall time (in this call; finished runs read back cost nothing)."""

    rows: list[dict]
    summary: dict
    references: list[dict] = field(default_factory=list)
    wall_s: float = 0.0


def grid_references(cfg: StudyConfig, members: Members, out: Path) -> list[dict]:
    """Per gridworld target: the optimum, every pool source's exact value there unchanged, and
    the certainty-equivalence replanning with the study's budget (one per seed)."""
    from lfd.policies import load_policy

    pols = {
        pool: [load_policy(_source_folder(out, pool, i)) for i in range(len(getattr(members, pool)))]
        for pool in ("good", "bad")
    }
    rows = []
    for j, t in enumerate(members.targets):
        mdp = t.mdp()
        opt = mdp.optimal_value
        frozen = {pool: [p.exact_value(mdp) for p in ps] for pool, ps in pols.items()}
        ce = [certainty_equivalence_value(mdp, cfg.budget, 70_000 + s) for s in cfg.seeds]
        rows.append(
            {
                "target": j,
                "target_name": _member_name(t),
                "slip": t.slip,
                "slip_forward": t.slip_forward,
                "optimal_value": opt,
                "frozen_good": frozen["good"],
                "frozen_bad": frozen["bad"],
                "frozen_good_best": max(frozen["good"]) / opt,
                "frozen_good_mean": float(np.mean(frozen["good"])) / opt,
                "frozen_bad_mean": float(np.mean(frozen["bad"])) / opt if frozen["bad"] else None,
                "ce_replan": ce,
                "ce_replan_mean": float(np.mean(ce)) / opt,
            }
        )
    return rows


def run_study(
    cfg: StudyConfig, out: str | Path, progress: Callable[[str], None] | None = None
) -> StudyResult:
    """Train the source pools, run every cell (finished ones are read back), write the tables
    and plots into ``out`` (see the module docstring)."""
    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "config.json", cfg.to_dict())
    members = Members.of(cfg)
    say = progress or (lambda msg: log.info("%s", msg))
    jobs = []
    for pool, seed0 in (
        ("good", 0),
        ("bad", 1000),
    ):  # every source of both pools (the references use them all)
        for i, m in enumerate(getattr(members, pool)):
            jobs.append(
                (
                    m,
                    _source_folder(out, pool, i),
                    cfg.source_ppo,
                    cfg.source_budget,
                    cfg.family_seed + seed0 + i,
                )
            )
    _run_jobs(_source_job, jobs, cfg.workers, lambda r: say(f"source {r['folder']} ({r['seconds']:.0f} s)"))
    todo = cells(cfg)
    done = [0]

    def finished(row: dict) -> None:
        done[0] += 1
        say(
            f"[{done[0]}/{len(todo)}] {row['variant']} target {row['target']} seed {row['seed']}: AUC {row['auc']:.3f}"
        )

    rows = _run_jobs(_cell_job, [(cfg, out, c) for c in todo], cfg.workers, finished)
    order = {(c.variant, c.target, c.seed): i for i, c in enumerate(todo)}
    rows.sort(key=lambda r: order[(r["variant"], r["target"], r["seed"])])
    refs = grid_references(cfg, members, out) if cfg.family is Family.gridworld else []
    summary = summarise(cfg, rows, refs)
    wall = time.perf_counter() - t0
    summary["wall_s_this_call"] = wall
    write_results(cfg, out, rows, summary, refs, members)
    return StudyResult(rows, summary, refs, wall)


def summarise(cfg: StudyConfig, rows: list[dict], refs: list[dict]) -> dict:
    """Per variant: AUC (median, mean ± SE), steps to the threshold, final value, wall time; the
    ratio of median AUCs against ``ppo`` on the same targets with its bootstrap CI; on the
    gridworld the references; for variants with bad sources, the learned scales by pool."""
    by: dict[str, list[dict]] = {}
    for r in rows:
        by.setdefault(r["variant"], []).append(r)
    base: dict[int, list[float]] = {}
    for r in by.get("ppo", []):
        base.setdefault(r["target"], []).append(r["auc"])
    full: dict[int, list[float]] = {}
    for r in by.get("multipolar", []):
        full.setdefault(r["target"], []).append(r["auc"])
    out: dict[str, Any] = {
        "family": cfg.family.value,
        "budget": cfg.budget,
        "threshold": cfg.threshold,
        "variants": {},
    }
    for v, rs in by.items():
        a = np.array([r["auc"] for r in rs])
        reached = [r["steps_to_threshold"] for r in rs if r["steps_to_threshold"] is not None]
        d: dict[str, Any] = {
            "runs": len(rs),
            "targets": len({r["target"] for r in rs}),
            "auc_median": float(np.median(a)),
            "auc_mean": float(a.mean()),
            "auc_se": float(a.std(ddof=1) / np.sqrt(len(a))) if len(a) > 1 else 0.0,
            "reached_threshold": len(reached),
            "steps_to_threshold_median": float(np.median(reached)) if reached else None,
            "final_normalised_mean": float(np.mean([r["final_normalised"] for r in rs])),
            "final_normalised_se": float(
                np.std([r["final_normalised"] for r in rs], ddof=1) / np.sqrt(len(rs))
            )
            if len(rs) > 1
            else 0.0,
            "wall_s_mean": float(np.mean([r["wall_s"] for r in rs])),
        }
        per_target: dict[int, list[float]] = {}
        for r in rs:
            per_target.setdefault(r["target"], []).append(r["auc"])
        within = [np.std(x, ddof=1) / np.sqrt(len(x)) for x in per_target.values() if len(x) > 1]
        d["auc_se_across_seeds_mean"] = float(np.mean(within)) if within else None
        if cfg.family is Family.acrobot:
            d["final_return_mean"] = float(np.mean([r["final_return"] for r in rs]))
            d["mean_train_return"] = float(
                np.mean([auc(r["curve_steps"], r["curve"], cfg.budget, True) for r in rs])
            )
        if v != "ppo" and base:
            mine: dict[int, list[float]] = {}
            for r in rs:
                mine.setdefault(r["target"], []).append(r["auc"])
            keys = set(mine) & set(base)
            if keys:
                ratio, lo, hi = bootstrap_ratio({k: mine[k] for k in keys}, {k: base[k] for k in keys})
                d["auc_ratio_vs_ppo"], d["auc_ratio_ci95"] = ratio, [lo, hi]
                d["ppo_auc_median_same_targets"] = float(np.median(np.concatenate([base[k] for k in keys])))
                wins = [np.mean(mine[k]) > np.mean(base[k]) for k in keys]
                d["targets_better_than_ppo"] = f"{sum(wins)}/{len(wins)}"
            if v != "multipolar" and full and set(mine) & set(full):
                keys = set(mine) & set(full)
                ratio, lo, hi = bootstrap_ratio({k: mine[k] for k in keys}, {k: full[k] for k in keys})
                d["auc_ratio_vs_multipolar"], d["auc_ratio_vs_multipolar_ci95"] = ratio, [lo, hi]
        sc = [(r["sources"], np.asarray(r["scales"])) for r in rs if "scales" in r]
        if sc and VARIANTS[v].bad:
            for pool in ("good", "bad"):
                w = [s[i] for srcs, s in sc for i, name in enumerate(srcs) if name.startswith(pool)]
                if w:
                    d[f"scales_{pool}_mean_per_action"] = np.mean(w, axis=0).round(3).tolist()
        out["variants"][v] = d
    if refs:
        out["per_target"] = _grid_per_target(by, refs)
        out["references"] = {
            "replan_exact_model": 1.0,
            "frozen_best_good_source": float(np.mean([r["frozen_good_best"] for r in refs])),
            "frozen_mean_good_source": float(np.mean([r["frozen_good_mean"] for r in refs])),
            "frozen_mean_bad_source": float(
                np.mean([r["frozen_bad_mean"] for r in refs if r["frozen_bad_mean"] is not None])
            )
            if any(r["frozen_bad_mean"] is not None for r in refs)
            else None,
            "ce_replan_same_budget": float(np.mean([r["ce_replan_mean"] for r in refs])),
        }
    return out


def _grid_per_target(by: dict[str, list[dict]], refs: list[dict]) -> list[dict]:
    """Per gridworld target: its exact optimum, each variant's final exact value as a fraction of
    it (mean and SE over seeds, for the variants run on the target), the best and mean good
    source unchanged, and replanning on a model learned from the same budget (mean over seeds)."""
    rows = []
    for ref in refs:
        j, opt = ref["target"], ref["optimal_value"]
        d: dict[str, Any] = {
            "target": j,
            "target_name": ref["target_name"],
            "optimal_value": opt,
            "best_good_source": ref["frozen_good_best"],
            "mean_good_source": ref["frozen_good_mean"],
            "ce_replan": ref["ce_replan_mean"],
            "variants": {},
        }
        for v, rs in by.items():
            x = np.array([r["final_exact_value"] / opt for r in rs if r["target"] == j])
            if len(x):
                se = float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else 0.0
                d["variants"][v] = {"mean": float(x.mean()), "se": se, "runs": len(x)}
        rows.append(d)
    return rows


def _mean_curve(rs: list[dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = min(len(r["curve_normalised"]) for r in rs)
    y = np.array([r["curve_normalised"][:n] for r in rs])
    x = np.array(rs[0]["curve_steps"][:n])
    se = y.std(0, ddof=1) / np.sqrt(len(y)) if len(y) > 1 else np.zeros(n)
    return x, y.mean(0), se


def write_results(
    cfg: StudyConfig, out: Path, rows: list[dict], summary: dict, refs: list[dict], members: Members
) -> None:
    """``results.csv``, ``curves.csv``, ``summary.json``/``.csv``/``.md``, ``references.json``, plots."""
    from automata.atomic import write_csv_atomic

    cols = [
        "variant",
        "target",
        "target_name",
        "seed",
        "k",
        "auc",
        "auc_25",
        "auc_50",
        "auc_75",
        "steps_to_threshold",
        "final_normalised",
        *(
            ["final_return", "final_train_return"]
            if cfg.family is Family.acrobot
            else ["final_exact_value", "optimal_value"]
        ),
        "wall_s",
        "sources",
        "scales",
    ]
    flat = [{c: (json.dumps(r[c]) if isinstance(r.get(c), list) else r.get(c)) for c in cols} for r in rows]
    write_csv_atomic(out / "results.csv", flat, cols)
    curve_rows = []
    by: dict[str, list[dict]] = {}
    for r in rows:
        by.setdefault(r["variant"], []).append(r)
    for v, rs in by.items():
        x, m, se = _mean_curve(rs)
        curve_rows += [
            {"variant": v, "timesteps": int(a), "mean": float(b), "se": float(c), "runs": len(rs)}
            for a, b, c in zip(x, m, se)
        ]
    write_csv_atomic(out / "curves.csv", curve_rows, ["variant", "timesteps", "mean", "se", "runs"])
    write_json_atomic(out / "summary.json", summary)
    srows = [
        {"variant": v, **{k: (json.dumps(x) if isinstance(x, list) else x) for k, x in d.items()}}
        for v, d in summary["variants"].items()
    ]
    keys = ["variant"] + sorted({k for r in srows for k in r} - {"variant"})
    write_csv_atomic(out / "summary.csv", srows, keys)
    if refs:
        write_json_atomic(out / "references.json", refs)
    write_json_atomic(
        out / "members.json",
        {pool: [_member_dict(m) for m in getattr(members, pool)] for pool in ("targets", "good", "bad")},
    )
    write_text_atomic(out / "summary.md", summary_markdown(summary))
    try:
        from lfd.experiments.multipolar_plots import plot_study

        plot_study(cfg, out, rows, summary, refs)
    except ImportError as e:  # matplotlib missing
        log.warning("no plots: %s", e)


def summary_markdown(summary: dict) -> str:
    """The summary table (Markdown)."""
    buf = io.StringIO()
    fam = summary["family"]
    buf.write(
        f"{fam}: budget {summary['budget']:,} steps per run; AUC of the normalised learning curve (1 = best); "
        f"threshold {summary['threshold']} (normalised)\n\n"
    )
    buf.write(
        "| variant | runs (targets) | AUC median | AUC mean ± SE | SE across seeds (mean over targets) | "
        "median ratio vs PPO [95% CI] | targets better | reached threshold | median steps to it | "
        "final (normalised) ± SE |\n"
    )
    buf.write("|---|---|---|---|---|---|---|---|---|---|\n")
    for v, d in summary["variants"].items():
        ratio = (
            f"{d['auc_ratio_vs_ppo']:.3f} [{d['auc_ratio_ci95'][0]:.3f}, {d['auc_ratio_ci95'][1]:.3f}]"
            if "auc_ratio_vs_ppo" in d
            else ""
        )
        steps = (
            f"{d['steps_to_threshold_median']:,.0f}" if d["steps_to_threshold_median"] is not None else "—"
        )
        se_seeds = d.get("auc_se_across_seeds_mean")
        within = f"{se_seeds:.3f}" if se_seeds is not None else "—"
        buf.write(
            f"| {v} | {d['runs']} ({d['targets']}) | {d['auc_median']:.3f} | {d['auc_mean']:.3f} ± {d['auc_se']:.3f} | "
            f"{within} | {ratio} | {d.get('targets_better_than_ppo', '')} | {d['reached_threshold']}/{d['runs']} | {steps} | "
            f"{d['final_normalised_mean']:.3f} ± {d['final_normalised_se']:.3f} |\n"
        )
    abl = [(v, d) for v, d in summary["variants"].items() if "auc_ratio_vs_multipolar" in d]
    if abl:
        buf.write(
            "\nAblations against MULTIPOLAR (K = 4) on the same targets, median AUC ratio [95% CI]: "
            + "; ".join(
                f"{v} {d['auc_ratio_vs_multipolar']:.3f} [{d['auc_ratio_vs_multipolar_ci95'][0]:.3f}, "
                f"{d['auc_ratio_vs_multipolar_ci95'][1]:.3f}]"
                for v, d in abl
            )
            + "\n"
        )
    if fam == "acrobot":
        buf.write(
            "\nMean training-episode return over the budget (the paper's sample-efficiency measure), and the "
            "mean return of greedy episodes at the end: "
            + "; ".join(
                f"{v} {d['mean_train_return']:.1f}, {d['final_return_mean']:.1f}"
                for v, d in summary["variants"].items()
                if "mean_train_return" in d
            )
            + "\n"
        )
    if "references" in summary:
        r = summary["references"]
        buf.write(
            "\nReferences (fraction of each target's optimum, mean over targets): replanning on the exact model "
            f"{r['replan_exact_model']:.3f} (0 env steps); best good source unchanged {r['frozen_best_good_source']:.3f}; "
            f"mean good source {r['frozen_mean_good_source']:.3f}; "
            + (
                f"mean bad source {r['frozen_mean_bad_source']:.3f}; "
                if r["frozen_mean_bad_source"] is not None
                else ""
            )
            + f"replanning on a model learned from the same budget {r['ce_replan_same_budget']:.3f}\n"
        )
    if summary.get("per_target"):
        shown = [v for v in ("ppo", "multipolar") if v in summary["variants"]]
        buf.write(
            "\nPer target: the exact optimum (replanning on the target's exact model, 0 env steps) and the "
            "final exact value of each method as a fraction of it (mean ± SE over seeds)\n\n"
            "| target | optimum | "
            + " | ".join(shown)
            + " | best good source unchanged | mean good source unchanged | replan on a model learned "
            "from the same budget |\n|---|---|" + "---|" * (len(shown) + 3) + "\n"
        )
        for t in summary["per_target"]:
            cells_ = [
                f"{t['variants'][v]['mean']:.3f} ± {t['variants'][v]['se']:.3f}"
                if v in t["variants"]
                else "—"
                for v in shown
            ]
            buf.write(
                f"| {t['target']} {t['target_name']} | {t['optimal_value']:.4f} | "
                + " | ".join(cells_)
                + f" | {t['best_good_source']:.3f} | {t['mean_good_source']:.3f} | {t['ce_replan']:.3f} |\n"
            )
    for v, d in summary["variants"].items():
        if "scales_good_mean_per_action" in d or "scales_bad_mean_per_action" in d:
            buf.write(
                f"\n{v}: mean learned scale per action, good sources {d.get('scales_good_mean_per_action')}, "
                f"bad sources {d.get('scales_bad_mean_per_action')} (initial 1)\n"
            )
    return buf.getvalue()


def read_rows(out: str | Path) -> list[dict]:
    """Every finished run in ``out/cells``."""
    return [json.loads(p.read_text()) for p in sorted(Path(out).glob("cells/*/*.json"))]


__all__ = [
    "ABLATIONS",
    "ACROBOT_PPO",
    "MAIN",
    "VARIANTS",
    "Cell",
    "Family",
    "Members",
    "StudyConfig",
    "StudyResult",
    "Variant",
    "acrobot_greedy_returns",
    "auc",
    "binned_curve",
    "bootstrap_ratio",
    "cells",
    "certainty_equivalence_value",
    "preset",
    "read_rows",
    "run_cell",
    "run_study",
    "source_set",
    "steps_to",
    "summarise",
    "train_acrobot",
    "train_sources",
]
