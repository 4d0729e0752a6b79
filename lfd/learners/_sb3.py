"""Shared stable-baselines3 pieces: one PPO constructor for the expert and GAIL's generator, and
one training callback for the PPO learners (the expert, MULTIPOLAR)."""

from __future__ import annotations


def make_ppo(venv, seed: int, params, policy="MlpPolicy", **policy_kwargs):
    """SB3's ``PPO(policy, venv, ...)`` on the CPU, quiet, from ``params``: anything with
    ``learning_rate``, ``n_steps``, ``batch_size``, ``n_epochs``, ``gamma``, ``gae_lambda``,
    ``clip_range``, ``ent_coef``, ``net_arch`` and optionally ``activation`` (``"tanh"``, SB3's
    default, or ``"relu"``), such as the expert's :class:`PPOConfig` or :class:`GAILConfig`.

    ``policy`` is ``"MlpPolicy"`` or an ``ActorCriticPolicy`` subclass (MULTIPOLAR's), and
    ``policy_kwargs`` go to it beside ``net_arch`` and ``activation_fn``."""
    import torch
    from stable_baselines3 import PPO

    act = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[getattr(params, "activation", "tanh")]
    return PPO(
        policy,
        venv,
        learning_rate=params.learning_rate,
        n_steps=params.n_steps,
        batch_size=params.batch_size,
        n_epochs=params.n_epochs,
        gamma=params.gamma,
        gae_lambda=params.gae_lambda,
        clip_range=params.clip_range,
        ent_coef=params.ent_coef,
        policy_kwargs={"net_arch": list(params.net_arch), "activation_fn": act, **policy_kwargs},
        seed=seed,
        device="cpu",
        verbose=0,
    )


def set_torch_threads(n: int = 1) -> None:
    """Small MLPs train many times faster here with one thread (measured: 25x)."""
    import torch

    torch.set_num_threads(n)


def rollout_callback(record, progress, total: int):
    """An SB3 callback that calls ``record()`` when each rollout starts and reports
    ``progress(num_timesteps, total)`` after every step (where ``progress`` is given).

    SB3 calls ``on_rollout_end`` before the PPO update of that rollout, so ``record`` sees the
    model after each update (call it once more after ``learn`` for the last one)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _Cb(BaseCallback):
        def _on_rollout_start(self) -> None:
            record()

        def _on_step(self) -> bool:
            if progress is not None:
                progress(self.model.num_timesteps, total)
            return True

    return _Cb()


STATE_VERSION = 1


def training_state(model, venv) -> dict:
    """What a PPO run needs besides its saved zip to go on exactly as it would have, JSON-able:
    the global generators that SB3 draws from (torch's for the policy's actions, numpy's for the
    minibatches, Python's), the env's state (``venv``: an :class:`envs.SB3TabularVecEnv`) and which
    copies just started an episode. Take it at a rollout boundary, after an update (SB3 does not
    save these: ``PPO.load`` seeds the generators again from the run's seed, and ``force_reset``
    restarts every episode, so a resumed run used to be another run)."""
    import base64
    import random

    import numpy as np
    import torch

    name, keys, pos, has_gauss, gauss = np.random.get_state()
    version, internal, pgauss = random.getstate()
    return {
        "version": STATE_VERSION,
        "num_timesteps": int(model.num_timesteps),
        "torch": base64.b64encode(torch.get_rng_state().numpy().tobytes()).decode("ascii"),
        "numpy": [name, [int(k) for k in keys], int(pos), int(has_gauss), float(gauss)],
        "python": [version, list(internal), pgauss],
        "env": venv.get_state(),
        "episode_starts": [bool(b) for b in model._last_episode_starts],
    }


def restore_training_state(model, venv, state: dict) -> None:
    """Put :func:`training_state`'s dict back, after ``PPO.load`` and before ``learn``; a
    ``ValueError`` when it is not a state of this model's checkpoint (then nothing of the model
    has changed, though the generators may have)."""
    import base64
    import binascii
    import random

    import numpy as np
    import torch

    keys = {"version", "num_timesteps", "torch", "numpy", "python", "env", "episode_starts"}
    if not isinstance(state, dict) or set(state) != keys:
        raise ValueError(f"a training state has the keys {sorted(keys)}")
    if type(state["num_timesteps"]) is not int:
        raise ValueError(f"num_timesteps: expected an integer, got {state['num_timesteps']!r}")
    if state["version"] != STATE_VERSION:
        raise ValueError(f"version {state['version']!r}, not {STATE_VERSION}")
    if state["num_timesteps"] != model.num_timesteps:
        raise ValueError(
            f"it is the state at {state['num_timesteps']!r} steps, not at the checkpoint's {model.num_timesteps}"
        )
    starts = state["episode_starts"]
    if not (
        isinstance(starts, list) and len(starts) == venv.num_envs and all(type(b) is bool for b in starts)
    ):
        raise ValueError(f"episode_starts: expected {venv.num_envs} booleans")
    try:
        t = torch.frombuffer(bytearray(base64.b64decode(state["torch"], validate=True)), dtype=torch.uint8)
        name, mt, pos, has_gauss, gauss = state["numpy"]
        version, internal, pgauss = state["python"]
        # numpy's legacy set_state checks neither pos nor the keys' range: a pos out of 0..624
        # read memory out of bounds (a segfault in SB3's minibatch permutation).
        if not (
            name == "MT19937"
            and isinstance(mt, list)
            and len(mt) == 624
            and all(type(k) is int and 0 <= k < 2**32 for k in mt)
            and type(pos) is int
            and 0 <= pos <= 624
            and type(has_gauss) is int
            and has_gauss in (0, 1)
            and type(gauss) in (int, float)
        ):
            raise ValueError("numpy: not an MT19937 state of 624 keys and a position in 0..624")
        np_state = (name, np.asarray(mt, dtype=np.uint32), pos, has_gauss, float(gauss))
        py_state = (version, tuple(internal), pgauss)
        # Set on copies first: a state that does not fit fails before any generator changes.
        torch.Generator().set_state(t)
        np.random.RandomState().set_state(np_state)
        random.Random().setstate(py_state)
    except (TypeError, ValueError, IndexError, RuntimeError, OverflowError, binascii.Error) as e:
        raise ValueError(f"not a state of the random generators ({e})") from None
    venv.set_state(state["env"])
    torch.set_rng_state(t)
    np.random.set_state(np_state)
    random.setstate(py_state)
    model._last_obs = venv.observe()
    model._last_episode_starts = np.array(starts, dtype=bool)
