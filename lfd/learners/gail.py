"""GAIL with imitation's ``GAIL`` and an SB3 PPO generator, on the fixed-horizon env.

GAIL: J. Ho and S. Ermon, "Generative Adversarial Imitation Learning", NeurIPS 2016.

**Why the horizon must be fixed.** imitation's GAIL reward is
``-log(1 - D(s, a)) > 0``: every step is paid. If episodes end at the goal, the
learner earns more by *not* reaching it, and wanders near the goal forever; this
is how the study we build on got a return of 0.00 after 1M steps. Here the
learner trains on :class:`envs.SB3TabularVecEnv` with ``fixed_horizon=True``:
goal and lava are absorbing and every episode lasts exactly ``H`` steps, and the
demonstrations are padded the same way (:meth:`lfd.demos.Demos.to_imitation`).
``fixed_horizon=False`` reproduces the failure (episodes end at the goal, with
``allow_variable_horizon=True``).

**Defaults, and what they fix.** Even with a fixed horizon, GAIL from scratch
failed here: the padded demonstrations sit in the absorbing goal state about 87%
of the time, so "is this the goal?" alone gives the discriminator ~94%
accuracy; it then (correctly) marks the start region, where the learner
lingers, as the generator's, and the only strong reward is the goal the learner
has not found. Measured with 100 demonstrations, 300k steps: ent_coef 0.01, lr
1e-3, gamma 0.95 stayed at return 0 (seeds 0, 1; discriminator accuracy 0.95);
random starts learned at ~130k steps and collapsed by 200k. The default
therefore warm-starts the generator's policy with BC on the same demonstrations
(``bc_init``; the PPO value function starts untrained) and then runs GAIL with
``ent_coef=0`` and lr 3e-4, which holds the expert's return to the end of the
budget (``make bench`` and the slow tests measure it on 3 seeds). The
generator's learning rate decays linearly to 0 over the budget
(``lr_schedule="linear"``): adversarial training does not converge to a fixed
point, and with a constant rate the greedy policy of a run that had held the
expert's return for most of its budget could break in the last round (DistShift2,
seed 0, 100k steps: success 1.0 from 26k to 96k steps, 0.0 at 98k;
``make bench BENCH=gail-lr`` compares the two schedules).

The discriminator (imitation's ``BasicRewardNet``) sees the compact observation
and the one-hot action, with a ``RunningNorm`` input normalisation. Each round
trains the generator for ``gen_train_timesteps`` steps, then the discriminator
``n_disc_updates_per_round`` times. The learning curve logs, per round,
the environment steps, the learner's *true* return and success probability
(exact, on the tabular model; logged only, never used to pick a policy), and the
discriminator's loss and accuracy, to ``curve.csv`` and TensorBoard (``tb/``).
The policy that counts is the one at the end of the budget.

With ``history`` (``seen`` or ``last-k``, :class:`envs.HistoryConfig`) a history feature of the
labels is appended to the observation of the generator, the discriminator and the BC warm start
(:mod:`lfd.learners.memory`); the vector env tracks it per copy.

With ``obs`` (:mod:`lfd.learners._obs`) the generator, the discriminator and the BC warm start read
another observation, such as MiniGrid's egocentric view; demonstrations on several layouts train
on the union of their layouts (:func:`envs.union_mdp`), a vector env whose every reset draws a
layout, and the curve's exact statistics are the mean over those layouts.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal, get_args

import numpy as np

from automata.atomic import OutputError, atomic_path, read_csv, write_csv_atomic, write_json_atomic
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
from lfd.learners._sb3 import make_ppo, restore_training_state, set_torch_threads, training_state
from lfd.learners.base import Fitted, Learner, Progress, read_to_resume, setting, validate_fields
from lfd.learners.memory import (
    MemorySB3Policy,
    history_memory,
    history_setting,
    memory_manifest,
    memory_trajectories,
)
from lfd.policies import MANIFEST_FILE, PolicyManifest, SB3Policy

log = logging.getLogger(__name__)
LRSchedule = Literal["constant", "linear"]


@dataclass(frozen=True)
class GAILConfig:
    """GAIL and PPO-generator settings (defaults sized for 100 demonstrations)."""

    total_timesteps: int = setting(
        300_000, "environment-step budget of the generator", aliases=("--timesteps",), min=1
    )
    n_envs: int = setting(8, "parallel copies of the env", min=1)
    n_steps: int = setting(
        256, "PPO rollout per env; a round trains the generator n_steps * n_envs steps", min=1
    )
    batch_size: int = setting(256, "PPO minibatch size", min=1)
    n_epochs: int = setting(10, "PPO epochs per rollout", min=1)
    learning_rate: float = setting(3e-4, "the generator's initial learning rate", above=0)
    gamma: float = setting(0.95, "PPO discount", above=0, max=1)
    gae_lambda: float = setting(0.95, "PPO's GAE lambda", min=0, max=1)
    ent_coef: float = setting(0.0, "PPO entropy bonus", min=0)
    clip_range: float = setting(0.2, "PPO clip range", above=0)
    net_arch: tuple[int, ...] = setting((64, 64), "the generator's MLP hidden sizes", min=1)
    demo_batch_size: int = setting(1024, "expert transitions per discriminator batch", min=1)
    n_disc_updates_per_round: int = setting(4, "discriminator updates per round", min=1)
    disc_lr: float = setting(3e-4, "discriminator learning rate", above=0)
    gen_replay_buffer_capacity: int = setting(8192, "generator samples kept for the discriminator", min=1)
    reward_hidden: tuple[int, ...] = setting((32, 32), "the discriminator's MLP hidden sizes", min=1)
    fixed_horizon: bool = setting(
        True,
        "goal and lava absorbing, every episode H steps (--variable-horizon: the earlier study's GAIL)",
        flag="--fixed-horizon/--variable-horizon",
    )
    random_start: bool = setting(False, "learner episodes start in random non-terminal states")
    bc_init: bool = setting(True, "warm-start the generator's policy with BC on the demonstrations")
    lr_schedule: LRSchedule = setting(
        "linear", "the generator's learning rate: constant, or linear decay to 0"
    )
    history: str = history_setting()
    obs: str = obs_setting()
    view_input: str = view_input_setting()

    def __post_init__(self) -> None:
        validate_fields(self)
        check_obs_history(self.obs, self.history)
        if self.lr_schedule not in get_args(LRSchedule):
            raise ValueError(f"lr_schedule must be one of {get_args(LRSchedule)}, got {self.lr_schedule!r}")
        if self.total_timesteps < self.gen_train_timesteps:
            raise ValueError(
                f"total_timesteps={self.total_timesteps} is less than one round "
                f"(n_steps * n_envs = {self.gen_train_timesteps} steps)"
            )

    @property
    def gen_train_timesteps(self) -> int:
        return self.n_steps * self.n_envs


MODEL_FILE, REWARD_FILE, STATE_FILE, CURVE_FILE = ("model.zip", "reward_net.pt", "state.json", "curve.csv")
TRAINER_FILE = "trainer_state.pkl"
CURVE_FIELDS = [
    "round",
    "timesteps",
    "true_return",
    "success",
    "stochastic_return",
    "disc_loss",
    "disc_acc",
    "disc_acc_expert",
    "disc_acc_gen",
    "wall_time",
]


def exact_stats(model, mdp, memory=None, obs=None) -> tuple[float, float, float]:
    """Exact expected return and goal probability of the greedy policy, and the
    expected return of the stochastic policy (with a history ``memory``: of the policy on it;
    with ``obs``, a view's :class:`envs.ObsConfig`: of the policy over that view)."""
    import torch

    if obs is not None or not mdp.has_grid:  # a view, or a union of layouts (lfd.learners._obs)
        from lfd.exact import exact

        pol = SB3Policy(model, obs=obs)
        greedy = exact(pol, mdp)
        return greedy.expected_return, greedy.p_success, exact(pol, mdp, stochastic=True).expected_return
    if memory is not None:
        from lfd.exact import exact

        pol = MemorySB3Policy(model, memory)
        greedy = exact(pol, mdp)
        return greedy.expected_return, greedy.p_success, exact(pol, mdp, stochastic=True).expected_return
    pi = SB3Policy(model).table(mdp)
    ret = mdp.policy_value(pi)
    succ = dataclasses.replace(mdp, reward_decay=0.0).policy_value(pi)
    with torch.no_grad():
        probs = model.policy.get_distribution(torch.as_tensor(mdp.features)).distribution.probs.numpy()
    stoch = mdp.policy_value(probs.astype(np.float64) / probs.sum(axis=1, keepdims=True))
    return ret, succ, stoch


def train_gail(
    demos: Demos,
    env: str | EnvSpec,
    out: str | Path,
    cfg: GAILConfig = GAILConfig(),
    seed: int = 0,
    resume: bool = True,
    progress: Progress | None = None,
) -> tuple[object, list[dict]]:
    """Train GAIL; write the generator ``model.zip``, ``reward_net.pt``, ``curve.csv``, TensorBoard
    logs, and ``trainer_state.pkl`` and ``state.json`` (for resuming) into ``out``, every 10 rounds
    and at the end. Returns the generator and the curve.

    A run that resumes from them is the run that was stopped, to the bit: ``trainer_state.pkl``
    (:func:`_trainer_state`) holds what neither SB3 nor imitation saves."""
    import torch
    from imitation.algorithms.adversarial.gail import GAIL
    from imitation.rewards.reward_nets import BasicRewardNet
    from imitation.util import logger as imit_logger
    from imitation.util.networks import RunningNorm
    from stable_baselines3 import PPO

    import envs

    try:
        from stable_baselines3.common.utils import ConstantSchedule
    except ImportError:  # older stable-baselines3
        from stable_baselines3.common.utils import get_schedule_fn as ConstantSchedule
    from torch.utils.tensorboard import SummaryWriter

    set_torch_threads(1)
    torch.manual_seed(seed)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    spec = EnvSpec.resolve(env)
    mdp = training_model(demos, spec, cfg.history)
    memory = history_memory(cfg.history, mdp)
    view = obs_config(cfg.obs)
    venv = envs.SB3TabularVecEnv(
        mdp,
        num_envs=cfg.n_envs,
        obs=view or "compact",
        fixed_horizon=cfg.fixed_horizon,
        random_start=cfg.random_start,
        seed=seed,
        memory=memory,
    )
    if memory is None:
        trajs = demo_trajectories(demos, mdp, cfg.obs, fixed_horizon=cfg.fixed_horizon)
    else:
        trajs = memory_trajectories(demos, mdp, memory, fixed_horizon=cfg.fixed_horizon)
    state_path = out / STATE_FILE
    start_round = 0
    resumed = False
    trainer_sha = None
    if resume and state_path.exists() and (out / MODEL_FILE).exists():
        try:
            st = json.loads(state_path.read_text())
            ok = isinstance(st, dict) and st.get("config") == _cfg_json(cfg) and st.get("seed") == seed
            rnd = int(st["round"]) if ok else 0
            trainer_sha = st.get("trainer_sha256") if ok else None
        except (ValueError, KeyError, TypeError):
            log.warning("%s is corrupt; starting over", state_path)
            ok, rnd = False, 0
        if ok:
            start_round, resumed = rnd, True
    if resumed:
        gen = read_to_resume(out / MODEL_FILE, lambda p: PPO.load(p, env=venv, device="cpu"))
    else:
        gen = make_ppo(venv, seed, cfg, **net_kwargs(cfg.obs, cfg.view_input, mdp))
    if cfg.bc_init and not resumed:
        from lfd.learners.bc import BCConfig, train_bc

        bc_cfg = BCConfig(net_arch=cfg.net_arch, history=cfg.history, obs=cfg.obs, view_input=cfg.view_input)
        policy, _ = train_bc(demos, spec, bc_cfg, seed=seed)
        gen.policy.load_state_dict(policy.model.policy.state_dict())
    reward_net = BasicRewardNet(
        venv.observation_space,
        venv.action_space,
        hid_sizes=cfg.reward_hidden,
        normalize_input_layer=RunningNorm,
    )
    if resumed:
        read_to_resume(
            out / REWARD_FILE, lambda p: reward_net.load_state_dict(torch.load(p, weights_only=True))
        )
    logger = imit_logger.configure(str(out / "imitation_log"), format_strs=[])
    n_trans = sum(len(t.acts) for t in trajs)
    demo_batch = min(cfg.demo_batch_size, n_trans)  # imitation needs at least one full batch
    trainer = GAIL(
        demonstrations=trajs,
        demo_batch_size=demo_batch,
        gen_replay_buffer_capacity=cfg.gen_replay_buffer_capacity,
        n_disc_updates_per_round=cfg.n_disc_updates_per_round,
        venv=venv,
        gen_algo=gen,
        reward_net=reward_net,
        disc_opt_kwargs={"lr": cfg.disc_lr},
        allow_variable_horizon=not cfg.fixed_horizon,
        custom_logger=logger,
        init_tensorboard=False,
    )
    trainer._endless_expert_iterator = _Batches(trainer._demo_data_loader)
    n_rounds = cfg.total_timesteps // cfg.gen_train_timesteps
    if resumed and start_round < n_rounds:
        if (out / TRAINER_FILE).exists():
            read_to_resume(
                out / TRAINER_FILE,
                lambda p: _restore_trainer(trainer, gen, venv, p, start_round, trainer_sha),
                "not the trainer state of this checkpoint",
                "pass --no-resume to start over",
            )
        else:
            log.warning(
                "%s has no %s (a checkpoint of an older version): the run resumes from its generator "
                "and reward net, but not as the stopped run would have gone on", out, TRAINER_FILE,
            )  # fmt: skip
    curve_rows = read_to_resume(out / CURVE_FILE, read_curve)[:start_round] if resumed else []
    if resumed and (len(curve_rows) < start_round or any(set(CURVE_FIELDS) - set(r) for r in curve_rows)):
        raise OutputError(
            f"{out / CURVE_FILE}: holds {len(curve_rows)} complete rounds (with every column of the "
            f"curve), not the {start_round} that {state_path.name} records; pass --no-resume to start over"
        )
    tb = SummaryWriter(str(out / "tb"))
    t0 = time.perf_counter() - (curve_rows[-1]["wall_time"] if curve_rows else 0.0)
    for r in range(start_round, n_rounds):
        gen.lr_schedule = ConstantSchedule(round_learning_rate(cfg, r, n_rounds))
        trainer.train_gen(cfg.gen_train_timesteps)
        stats: dict = {}
        for _ in range(cfg.n_disc_updates_per_round):
            stats = trainer.train_disc()
        ret, succ, stoch = exact_stats(gen, mdp, memory, view)
        row = {
            "round": r + 1,
            "timesteps": (r + 1) * cfg.gen_train_timesteps,
            "true_return": ret,
            "success": succ,
            "stochastic_return": stoch,
            "disc_loss": float(stats.get("disc_loss", np.nan)),
            "disc_acc": float(stats.get("disc_acc", np.nan)),
            "disc_acc_expert": float(stats.get("disc_acc_expert", np.nan)),
            "disc_acc_gen": float(stats.get("disc_acc_gen", np.nan)),
            "wall_time": time.perf_counter() - t0,
        }
        curve_rows.append(row)
        for k in ("true_return", "success", "stochastic_return", "disc_loss", "disc_acc"):
            tb.add_scalar(f"gail/{k}", row[k], row["timesteps"])
        if progress is not None:
            progress(row["timesteps"], n_rounds * cfg.gen_train_timesteps)
        if (r + 1) % 10 == 0 or r + 1 == n_rounds:
            _checkpoint(
                out, gen, reward_net, curve_rows, cfg, seed, r + 1, _trainer_state(trainer, gen, venv, r + 1)
            )
    tb.close()
    if resumed and start_round >= n_rounds:
        log.info("nothing to do: %s already holds %d rounds", out, start_round)
    return gen, curve_rows


class GAILLearner(Learner):
    """GAIL (Ho and Ermon, 2016) with imitation's GAIL and a BC-warm-started PPO generator."""

    Config = GAILConfig
    summary = "generative adversarial imitation learning (fixed horizon, BC warm start)"
    multi_layout = True  # on the union of the demonstrations' layouts
    resumes = True  # from its checkpoints (module docstring)

    def budget(self, config: GAILConfig) -> int:
        return config.total_timesteps // config.gen_train_timesteps * config.gen_train_timesteps

    def fit(self, demos, env: EnvSpec, config: GAILConfig, seed: int, out: Path, progress=None, resume=True):
        gen, curve = train_gail(demos, env, out, config, seed=seed, resume=resume, progress=progress)
        name = self.name if config.fixed_horizon else f"{self.name}-variable-horizon"
        memory = history_memory(config.history, env.mdp())
        # The last checkpoint saved the model; the manifest makes the folder a policy.
        if memory is None:
            view = obs_config(config.obs)
            manifest = PolicyManifest.make(
                self.name,
                "sb3-ppo",
                MODEL_FILE,
                env,
                view or "compact",
                name=name,
                layouts=layout_names(demos),
            )
            pol = SB3Policy(gen, name=name, obs=view)
        else:
            manifest = memory_manifest(
                self.name, "sb3-ppo-memory", MODEL_FILE, env, memory, name=name, history=config.history
            )
            pol = MemorySB3Policy(gen, memory, name=name)
        write_json_atomic(out / MANIFEST_FILE, manifest.to_dict())
        last = curve[-1]
        return Fitted(
            pol,
            env_interactions=int(last["timesteps"]),
            curve=tuple(curve),
            info={"final_disc_acc": last["disc_acc"]},
        )


def round_learning_rate(cfg: GAILConfig, r: int, n_rounds: int) -> float:
    """The generator's learning rate in round ``r`` (0-based) of ``n_rounds``."""
    if cfg.lr_schedule == "linear":
        return cfg.learning_rate * (1.0 - r / n_rounds)
    return cfg.learning_rate


def _cfg_json(cfg: GAILConfig) -> dict:
    """The config as stored for resuming. With a constant learning rate the budget
    may grow between runs; a linear schedule depends on the budget, so it may not."""
    d = json.loads(json.dumps(asdict(cfg)))
    if cfg.lr_schedule == "constant":
        d.pop("total_timesteps")
    return d


def _checkpoint(out: Path, gen, reward_net, rows, cfg, seed, rnd, trainer_state: dict) -> None:
    """The files a resumed run starts from; ``state.json`` last, so that a run stopped while saving
    leaves files of two rounds, which :func:`_restore_trainer` refuses, never a silent mix."""
    import hashlib
    import pickle

    import torch

    blob = pickle.dumps(trainer_state, protocol=pickle.HIGHEST_PROTOCOL)
    with atomic_path(out / TRAINER_FILE) as tmp:
        tmp.write_bytes(blob)
    with atomic_path(out / MODEL_FILE, suffix=".zip") as tmp:
        gen.save(tmp)
    with atomic_path(out / REWARD_FILE) as tmp, open(tmp, "wb") as fh:
        torch.save(reward_net.state_dict(), fh)  # to a file: the same bytes whatever tmp's name
    write_csv_atomic(out / CURVE_FILE, rows, CURVE_FIELDS)
    stamp = {
        "round": rnd,
        "seed": seed,
        "config": _cfg_json(cfg),
        "trainer_sha256": hashlib.sha256(blob).hexdigest(),
    }
    write_json_atomic(out / STATE_FILE, stamp)


class _Batches:
    """imitation's endless iterator over the demonstrations' data loader
    (``itertools.chain.from_iterable(itertools.repeat(loader))``: one shuffled pass after the
    other, drawn from torch's generator when a pass starts), which also knows where it is: the
    generator's state when the current pass started and the batches taken from it since."""

    def __init__(self, loader) -> None:
        self.loader = loader
        self._it = None
        self._start = None
        self._taken = 0

    def __iter__(self):
        return self

    def __next__(self):
        import torch

        while True:
            if self._it is None:
                self._start, self._taken = torch.get_rng_state(), 0
                self._it = iter(self.loader)
            try:
                batch = next(self._it)
            except StopIteration:
                self._it = None
                continue
            self._taken += 1
            return batch

    def position(self):
        return None if self._it is None else (self._start, self._taken)

    def seek(self, position) -> None:
        """Draw the pass again from its generator state and skip the batches taken (torch's
        generator is left as the pass left it: restore it afterwards)."""
        import torch

        self._it = None
        if position is None:
            return
        start, taken = position
        torch.set_rng_state(start)
        self._it, self._start, self._taken = iter(self.loader), start, 0
        for _ in range(taken):
            if next(self._it, None) is None:
                raise ValueError(f"the demonstrations' pass has fewer than the {taken} batches taken")
            self._taken += 1


_BUFFERING_KEYS = (
    "_trajectories",
    "_ep_lens",
    "_init_reset",
    "_traj_accum",
    "_saved_acts",
    "_timesteps",
    "n_transitions",
)
_REWARD_WRAPPER_KEYS = ("episode_rewards", "_cumulative_rew", "_old_obs", "_actions")


def _trainer_state(trainer, gen, venv, rnd: int) -> dict:
    """What GAIL needs besides the generator's zip and the reward net to go on exactly as it would
    have after round ``rnd``: the PPO run's generators and env (:func:`training_state`), the
    discriminator's optimizer, the replay buffer of generator samples, the partial trajectories
    of imitation's env wrappers and where the demonstrations' shuffled pass is. imitation saves
    none of these (its wrappers keep them in private attributes, read here by name)."""
    buf = trainer._gen_replay_buffer._buffer
    return {
        "round": rnd,
        "sb3": training_state(gen, venv),
        "disc_opt": trainer._disc_opt.state_dict(),
        "replay": {"arrays": buf._arrays, "n_data": buf._n_data, "idx": buf._idx},
        "buffering": {k: getattr(trainer.venv_buffering, k) for k in _BUFFERING_KEYS},
        "reward_wrapper": {k: getattr(trainer.venv_wrapped, k) for k in _REWARD_WRAPPER_KEYS},
        "demo_batches": trainer._endless_expert_iterator.position(),
        "steps": [trainer._global_step, trainer._disc_step],
    }


def _restore_trainer(trainer, gen, venv, path: Path, rnd: int, sha256: str | None) -> None:
    """Put :func:`_trainer_state`'s dict from ``path`` back: a ``ValueError`` when it is not the
    file that ``state.json`` records (its SHA-256, checked before it is unpickled: a file of
    another round, left by a run stopped while it saved, or a damaged one), or does not fit this
    trainer. Like SB3's ``model.zip``, it is a pickle: the run's folder is trusted."""
    import hashlib
    import pickle

    blob = path.read_bytes()
    if sha256 is None or hashlib.sha256(blob).hexdigest() != sha256:
        raise ValueError(
            f"it is not the file that {STATE_FILE} records (its SHA-256 differs: damaged, or of "
            "another round, left by a run stopped while it saved)"
        )
    st = pickle.loads(blob)
    keys = {"round", "sb3", "disc_opt", "replay", "buffering", "reward_wrapper", "demo_batches", "steps"}
    if not isinstance(st, dict) or set(st) != keys:
        raise ValueError(f"a trainer state has the keys {sorted(keys)}")
    if st["round"] != rnd:
        raise ValueError(
            f"it is the state after round {st['round']}, but {STATE_FILE} records round {rnd} "
            "(the run was stopped while it saved)"
        )
    buf = trainer._gen_replay_buffer._buffer
    arrays = st["replay"]["arrays"]
    if (
        not isinstance(arrays, dict)
        or arrays.keys() != buf._arrays.keys()
        or any(
            not isinstance(arrays[k], np.ndarray) or arrays[k].shape != v.shape or arrays[k].dtype != v.dtype
            for k, v in buf._arrays.items()
        )
    ):
        raise ValueError("the replay buffer is not of this trainer's shape")
    if set(st["buffering"]) != set(_BUFFERING_KEYS) or set(st["reward_wrapper"]) != set(_REWARD_WRAPPER_KEYS):
        raise ValueError("the env wrappers' state is not of this version of imitation")
    trainer._endless_expert_iterator.seek(st["demo_batches"])
    restore_training_state(gen, venv, st["sb3"])  # after seek: the generators as they were
    trainer._disc_opt.load_state_dict(st["disc_opt"])
    buf._arrays, buf._n_data, buf._idx = arrays, int(st["replay"]["n_data"]), int(st["replay"]["idx"])
    for k, v in st["buffering"].items():
        setattr(trainer.venv_buffering, k, v)
    for k, v in st["reward_wrapper"].items():
        setattr(trainer.venv_wrapped, k, v)
    trainer._global_step, trainer._disc_step = st["steps"]


def read_curve(path: Path) -> list[dict]:
    """GAIL's ``curve.csv`` with numbers parsed (empty if there is none)."""
    if not path.exists():
        return []
    return [
        {k: (int(v) if k in ("round", "timesteps") else float(v)) for k, v in row.items()}
        for row in read_csv(path)
    ]
