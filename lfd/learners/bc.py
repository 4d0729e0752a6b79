"""Behavioural cloning with imitation's ``BC``: the baseline that needs no environment
interaction.

D. A. Pomerleau, "Efficient Training of Artificial Neural Networks for Autonomous
Navigation", Neural Computation 3(1), 1991.

The policy is an SB3 ``ActorCriticPolicy`` on the compact observation, trained by
maximum likelihood on the demonstrations' (observation, action) pairs. With ``history``
(``seen`` or ``last-k``, :class:`envs.HistoryConfig`) a history feature of the labels is
appended to the observation (:mod:`lfd.learners.memory`), which a user can add without
knowing the task.

With ``obs`` (:mod:`lfd.learners._obs`) the policy reads another observation, such as MiniGrid's
egocentric view, which has one shape on every layout: trained on demonstrations on many layouts
(:func:`lfd.demos.record_layout_demos`), on the union of their models, it runs on any layout
(its manifest says which observation it reads, and it is evaluated exactly on each layout's model).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from automata.atomic import write_csv_atomic
from envs import EnvSpec
from lfd.demos import Demos
from lfd.learners._obs import (
    check_obs_history,
    demo_trajectories,
    layout_names,
    net_kwargs,
    obs_config,
    obs_setting,
    training_model,
    view_input_setting,
)
from lfd.learners._sb3 import set_torch_threads
from lfd.learners.base import Fitted, Learner, setting, validate_fields
from lfd.learners.memory import (
    MemorySB3Policy,
    history_memory,
    history_setting,
    memory_manifest,
    memory_trajectories,
)
from lfd.policies import ActorCriticModel, PolicyManifest, SB3Policy, save_policy

POLICY_FILE = "policy.zip"


@dataclass(frozen=True)
class BCConfig:
    """Settings of behavioural cloning."""

    n_epochs: int = setting(50, "passes over the demonstrations", min=1)
    batch_size: int = setting(64, "minibatch size (capped at the number of transitions)", min=1)
    lr: float = setting(1e-3, "Adam learning rate", above=0)
    ent_weight: float = setting(1e-3, "weight of the entropy bonus", min=0)
    l2_weight: float = setting(0.0, "weight of the L2 penalty", min=0)
    net_arch: tuple[int, ...] = setting((64, 64), "MLP hidden sizes", min=1)
    history: str = history_setting()
    obs: str = obs_setting()
    view_input: str = view_input_setting()

    def __post_init__(self) -> None:
        validate_fields(self)
        check_obs_history(self.obs, self.history)


def train_bc(
    demos: Demos, env: str | EnvSpec, cfg: BCConfig = BCConfig(), seed: int = 0, progress=None
) -> tuple[SB3Policy | MemorySB3Policy, list[dict]]:
    """Train BC; returns the policy and the curve (exact return of the greedy policy per epoch, on
    the training layouts: their mean on several, :func:`envs.union_mdp`)."""
    import torch
    from imitation.algorithms import bc
    from imitation.data import rollout
    from imitation.util import logger as imit_logger
    from stable_baselines3.common.policies import ActorCriticPolicy

    import envs

    set_torch_threads(1)
    torch.manual_seed(seed)
    spec = EnvSpec.resolve(env)
    mdp = training_model(demos, spec, cfg.history)
    memory = history_memory(cfg.history, mdp)
    view = obs_config(cfg.obs)
    venv = envs.SB3TabularVecEnv(mdp, num_envs=1, obs=view or "compact", memory=memory)
    trajs = (
        demo_trajectories(demos, mdp, cfg.obs) if memory is None else memory_trajectories(demos, mdp, memory)
    )
    transitions = rollout.flatten_trajectories(trajs)
    policy = ActorCriticPolicy(
        venv.observation_space,
        venv.action_space,
        lr_schedule=lambda _: cfg.lr,
        net_arch=list(cfg.net_arch),
        **net_kwargs(cfg.obs, cfg.view_input, mdp),
    )
    trainer = bc.BC(
        observation_space=venv.observation_space,
        action_space=venv.action_space,
        demonstrations=transitions,
        # imitation needs at least one full batch of transitions
        rng=np.random.default_rng(seed),
        policy=policy,
        batch_size=min(cfg.batch_size, len(transitions)),
        ent_weight=cfg.ent_weight,
        l2_weight=cfg.l2_weight,
        optimizer_kwargs={"lr": cfg.lr},
        custom_logger=imit_logger.configure(format_strs=[]),
    )
    t0 = time.perf_counter()
    model = ActorCriticModel(trainer.policy)
    pol = (
        SB3Policy(model, name="bc", obs=view) if memory is None else MemorySB3Policy(model, memory, name="bc")
    )
    curve = []
    for epoch in range(1, cfg.n_epochs + 1):
        with warnings.catch_warnings():
            # imitation 1.0.1 logs its loss terms with float() on tensors that require grad.
            warnings.filterwarnings(
                "ignore",
                message="Converting a tensor with requires_grad=True to a scalar",
                category=UserWarning,
            )
            trainer.train(n_epochs=1, progress_bar=False)
        curve.append(
            {"epoch": epoch, "true_return": pol.exact_value(mdp), "wall_time": time.perf_counter() - t0}
        )
        if progress is not None:
            progress(epoch, cfg.n_epochs)
    return pol, curve


class BC(Learner):
    """Behavioural cloning: supervised learning of the demonstrated actions."""

    Config = BCConfig
    summary = "behavioural cloning (maximum likelihood of the demonstrated actions)"
    multi_layout = True  # over the union of the demonstrations' layouts

    def budget(self, config: BCConfig) -> int:
        return config.n_epochs

    def fit(self, demos, env: EnvSpec, config: BCConfig, seed: int, out: Path, progress=None, resume=True):
        pol, curve = train_bc(demos, env, config, seed=seed, progress=progress)
        pol.name = self.name
        if isinstance(pol, MemorySB3Policy):
            manifest = memory_manifest(
                self.name, "sb3-actor-critic-memory", POLICY_FILE, env, pol.memory, history=config.history
            )
        else:
            view = obs_config(config.obs) or "compact"
            manifest = PolicyManifest.make(
                self.name, "sb3-actor-critic", POLICY_FILE, env, view, layouts=layout_names(demos)
            )
        save_policy(out, manifest, pol.model.save)
        write_csv_atomic(out / "curve.csv", curve)
        return Fitted(pol, curve=tuple(curve))
