"""The PPO expert (stable-baselines3), trained on the exact model's vector env.

PPO: J. Schulman, F. Wolski, P. Dhariwal, A. Radford and O. Klimov, "Proximal
Policy Optimization Algorithms", arXiv:1707.06347, 2017.

Training runs on :class:`envs.SB3TabularVecEnv` (numpy, no MiniGrid rendering)
with the compact observation and MiniGrid's reward; episodes start in random
non-terminal states (``random_start``) so the policy is trained everywhere.
Presets (:class:`Preset`):

* ``seed``: the hyperparameters of the study we build on (clip 0.2, ent_coef 0,
  gamma 0.99, GAE lambda 0.95, lr 1.5e-4, n_steps 128, 32 minibatches, 10
  epochs, 200k timesteps).
* ``fast``: tuned to reach 99% of the optimal value in far fewer steps.

**On a task** (``task=``, a built-in name or a task file; :mod:`lfd.tasks`) the expert learns
the task, not just the goal: every copy of the vector env tracks the state of the task's DFA,
the observation is the compact one plus the one-hot DFA state (:func:`lfd.tasks.task_memory`,
:class:`envs.SB3TabularVecEnv` with ``memory=``), and MiniGrid's reward is paid only where the
DFA accepts (``accept_reward=True``): recharging wet pays nothing. With random starts an
episode also starts in a random live, not yet accepting, DFA state, so that the reward of a later
stage is found without first solving the earlier ones. The saved policy
(:class:`lfd.learners.memory.MemorySB3Policy`, kind ``sb3-ppo-memory``) tracks the DFA state
from the labels when it runs.

Checkpoints go to ``out/checkpoints/`` every ``checkpoint_every`` steps, each
written atomically (SB3's ``CheckpointCallback`` writes the zip in place, so a
run killed while saving would leave a truncated checkpoint that a resume then
loads); a run resumes from the newest one. Beside each zip, ``ppo_N_steps.state.json``
holds what the zip lacks (:func:`lfd.learners._sb3.training_state`: the generators' and the
env's states), so that a resumed run is the run that was stopped: same seed, same policy,
whether it was stopped or not.
"""

from __future__ import annotations

import json
import logging
import re
import time
from dataclasses import asdict, dataclass, replace
from enum import Enum
from pathlib import Path

import numpy as np

from automata.atomic import OutputError, atomic_path, write_json_atomic
from automata.jsonfile import loads
from envs import EnvSpec
from lfd.learners._sb3 import (
    make_ppo,
    restore_training_state,
    rollout_callback,
    set_torch_threads,
    training_state,
)
from lfd.learners.base import Fitted, Learner, Progress, TrainResult, read_to_resume, setting, validate_fields
from lfd.learners.memory import MemorySB3Policy, memory_manifest
from lfd.policies import PolicyManifest, SB3Policy, save_policy

log = logging.getLogger(__name__)


class Preset(str, Enum):
    seed = "seed"
    fast = "fast"


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters; ``batch_size = n_steps * n_envs / n_minibatches``."""

    total_timesteps: int
    learning_rate: float
    n_steps: int
    n_envs: int
    n_minibatches: int
    n_epochs: int
    gamma: float
    gae_lambda: float
    clip_range: float
    ent_coef: float
    net_arch: tuple[int, ...] = (64, 64)
    activation: str = "tanh"  # "tanh" (SB3's default) or "relu"
    random_start: bool = True

    @property
    def batch_size(self) -> int:
        return self.n_steps * self.n_envs // self.n_minibatches


_SEED = PPOConfig(
    total_timesteps=200_000,
    learning_rate=1.5e-4,
    n_steps=128,
    n_envs=8,
    n_minibatches=32,
    n_epochs=10,
    gamma=0.99,
    gae_lambda=0.95,
    clip_range=0.2,
    ent_coef=0.0,
)
PRESETS: dict[Preset, PPOConfig] = {
    Preset.seed: _SEED,
    # Tuned on SlipperyDistShift1-v0 (seeds 0-9 reached 99% of the optimal value
    # in 12k-27k steps; with tanh and (64, 64) most seeds' greedy policy looped).
    Preset.fast: replace(
        _SEED,
        total_timesteps=40_000,
        learning_rate=1e-3,
        n_envs=16,
        n_minibatches=8,
        net_arch=(128, 128),
        activation="relu",
    ),
}

MODEL_FILE = "model.zip"
CURVE_FILE = "curve.json"


@dataclass(frozen=True)
class ExpertConfig:
    """Settings of the PPO expert."""

    preset: Preset = setting(Preset.fast, "seed (the study's settings) or fast (tuned)")
    total_timesteps: int | None = setting(None, "override the preset's step budget", min=1)
    checkpoint_every: int = setting(10_000, "environment steps between checkpoints", min=1)
    curve_every: int | None = setting(
        None, "steps between learning-curve points (default: every rollout)", min=1
    )
    task: str | None = setting(
        None,
        "learn a task (a built-in name or a task file): the observation adds the one-hot state of its "
        "DFA, and the reward is paid only where the DFA accepts",
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    def ppo(self) -> PPOConfig:
        """The preset's PPO settings with the budget override applied."""
        cfg = PRESETS[self.preset]
        return (
            cfg if self.total_timesteps is None else replace(cfg, total_timesteps=int(self.total_timesteps))
        )


def _state_path(zip_path: Path) -> Path:
    """The training state beside a checkpoint ``ppo_N_steps.zip``: ``ppo_N_steps.state.json``."""
    return zip_path.with_name(zip_path.stem + ".state.json")


def _latest_checkpoint(ckpt_dir: Path) -> tuple[Path, int] | None:
    best = None
    for p in ckpt_dir.glob("ppo_*_steps.zip"):
        m = re.match(r"ppo_(\d+)_steps\.zip$", p.name)
        if m and (best is None or int(m.group(1)) > best[1]):
            best = (p, int(m.group(1)))
    return best


class PPOExpert(Learner):
    """PPO on MiniGrid's reward: the expert whose demonstrations every other method learns from."""

    Config = ExpertConfig
    summary = "PPO on the environment's reward (the demonstrator)"
    uses_demos = False
    resumes = True

    def describe(self, config: ExpertConfig) -> dict:
        return {**asdict(config), "ppo": asdict(config.ppo())}

    def stamp(self, config: ExpertConfig) -> dict:
        """A run may continue with a larger budget (the learning rate is constant)."""
        d = self.describe(config)
        d.pop("total_timesteps")
        d["ppo"].pop("total_timesteps")
        return d

    def budget(self, config: ExpertConfig) -> int:
        return config.ppo().total_timesteps

    def fit(
        self, demos, env: EnvSpec, config: ExpertConfig, seed: int, out: Path, progress=None, resume=True
    ):
        from stable_baselines3 import PPO

        import envs

        set_torch_threads(1)
        cfg = config.ppo()
        ckpt_dir = out / "checkpoints"
        if ckpt_dir.exists() and not ckpt_dir.is_dir():
            raise OutputError(f"{ckpt_dir}: is not a folder; the checkpoints go there (remove it)")
        ckpt_dir.mkdir(parents=True, exist_ok=True)
        mdp = env.mdp()
        task = memory = None
        if config.task is not None:
            from lfd.tasks import get_task

            task = get_task(config.task)
            memory = task.memory(mdp)
            dfa = task.dfa_for(mdp)
            # Episodes with random starts also start in a random live automaton state that has not
            # accepted yet: the sparse reward of a later stage is then found without first solving
            # the earlier ones (the automaton state is observed, so the policy is trained on the
            # product's states).
            live = np.flatnonzero(dfa.live() & ~dfa.accepting)
        venv = envs.SB3TabularVecEnv(
            mdp,
            num_envs=cfg.n_envs,
            obs="compact",
            random_start=cfg.random_start,
            seed=seed,
            memory=memory,
            accept_reward=memory is not None,
            memory_starts=live if (memory is not None and cfg.random_start) else None,
        )

        def wrap(model):
            return (
                SB3Policy(model, name=self.name)
                if memory is None
                else MemorySB3Policy(model, memory, self.name)
            )

        ck = _latest_checkpoint(ckpt_dir) if resume else None
        if ck is not None:
            model = read_to_resume(
                ck[0],
                lambda p: PPO.load(p, env=venv, device="cpu"),
                "not a readable checkpoint",
                "remove it, and the run resumes from an earlier one (if there is none, from scratch)",
            )
            log.info("resuming from %s at %d steps", ck[0], ck[1])
            state_path = _state_path(ck[0])
            if state_path.exists():
                read_to_resume(
                    state_path,
                    lambda p: restore_training_state(model, venv, loads(p.read_text())),
                    "not the training state of the checkpoint beside it",
                    f"remove it and {ck[0].name} (the run then resumes from an earlier checkpoint)",
                )
            else:
                log.warning(
                    "%s has no %s beside it (a checkpoint of an older version): the run resumes "
                    "from it, but not as the stopped run would have gone on",
                    ck[0], state_path.name,
                )  # fmt: skip
            # PPO trains whole rollouts: a budget ends at the first multiple of a rollout's steps
            # at or above it (40,000 steps in rollouts of 2,048 end at 40,960), and a checkpoint
            # there is this budget's own
            rollout = cfg.n_steps * cfg.n_envs
            if ck[1] > -(-cfg.total_timesteps // rollout) * rollout:
                log.warning(
                    "%s holds a checkpoint at %d steps, beyond this run's budget of %d: the "
                    "policy is that checkpoint's (--no-resume trains %d steps from scratch)",
                    ckpt_dir, ck[1], cfg.total_timesteps, cfg.total_timesteps,
                )  # fmt: skip
        else:
            model = make_ppo(venv, seed, cfg)
        curve: list[dict] = []
        curve_path = out / CURVE_FILE
        if ck is not None and curve_path.exists():
            curve = read_to_resume(
                curve_path,
                lambda p: [c for c in json.loads(p.read_text()) if c["timesteps"] <= ck[1]],
                "not this run's learning curve",
                "remove it (the resumed run then logs its curve from the checkpoint on)",
            )
        every = config.curve_every
        # The last point of a shorter budget is off the schedule of `curve_every` (every point at
        # least `every` steps after the one before): left out, the curve is an uninterrupted run's.
        on_schedule, last_curve = [], -1
        for c in curve:
            if every is None or c["timesteps"] - last_curve >= every:
                on_schedule.append(c)
                last_curve = c["timesteps"]
        curve = on_schedule
        last_ckpt = model.num_timesteps

        def record(final: bool = False) -> None:
            """Curve points and checkpoints after each PPO update."""
            nonlocal last_ckpt, last_curve
            n = model.num_timesteps
            if n > last_curve and (final or every is None or n - last_curve >= every):
                last_curve = n
                point = {"timesteps": int(n), **_exact(wrap(model), mdp, task)}
                curve.append({**point, "wall_time": time.perf_counter() - t0})
            if n - last_ckpt >= config.checkpoint_every:
                last_ckpt = n
                zip_path = ckpt_dir / f"ppo_{n}_steps.zip"
                write_json_atomic(_state_path(zip_path), training_state(model, venv))
                with atomic_path(zip_path, suffix=".zip") as tmp:
                    model.save(tmp)
                write_json_atomic(curve_path, curve)

        t0 = time.perf_counter()
        remaining = cfg.total_timesteps - model.num_timesteps
        if remaining > 0:
            cb = rollout_callback(record, progress, cfg.total_timesteps)
            model.learn(remaining, callback=cb, reset_num_timesteps=False)
            record(final=True)
        write_json_atomic(curve_path, curve)
        if memory is None:
            manifest = PolicyManifest.make(self.name, "sb3-ppo", MODEL_FILE, env, "compact")
        else:
            manifest = memory_manifest(self.name, "sb3-ppo-memory", MODEL_FILE, env, memory, task=task.name)
        save_policy(out, manifest, model.save)
        pol = wrap(model)
        ex = _exact(pol, mdp, task)
        exact = ex["exact_value"]
        info = {
            "preset": config.preset.value,
            "timesteps": int(model.num_timesteps),
            "resumed_from": ck[1] if ck else None,
            "exact_value": exact,
            "optimal_value": mdp.optimal_value,
            "fraction_of_optimal": exact / mdp.optimal_value if mdp.optimal_value > 0 else None,
            **({"task": task.name, "p_task": ex["p_task"]} if task is not None else {}),
        }
        return Fitted(pol, env_interactions=int(model.num_timesteps), curve=tuple(curve), info=info)


def _exact(policy, mdp, task) -> dict:
    """The exact return of the greedy policy (and its P(task) on a task)."""
    if task is None:
        return {"exact_value": float(policy.exact_value(mdp))}
    from lfd.tasks import task_stats

    st = task_stats(policy.finite_memory(mdp, stochastic=False), mdp, task.dfa)
    return {"exact_value": st.expected_return, "p_task": st.p_task}


def train_expert(
    env: str | EnvSpec,
    out: str | Path,
    preset: Preset | str = Preset.fast,
    timesteps: int | None = None,
    seed: int = 0,
    checkpoint_every: int = 10_000,
    resume: bool = True,
    eval_episodes: int = 500,
    curve_every: int | None = None,
    progress: Progress | None = None,
) -> TrainResult:
    """Train the PPO expert on ``env`` into ``out`` (the ``expert`` learner with these settings)."""
    cfg = ExpertConfig(Preset(preset), timesteps, checkpoint_every, curve_every)
    return PPOExpert("expert").train(
        None, env, cfg, seed=seed, out=out, eval_episodes=eval_episodes, progress=progress, resume=resume
    )


def steps_to_fraction(curve: list[dict], fraction: float, optimal: float) -> dict | None:
    """The first point of a learning curve whose exact value reaches ``fraction * optimal``."""
    for c in curve:
        if c["exact_value"] >= fraction * optimal:
            return c
    return None
