"""stable-baselines3's ``VecEnv`` over the numpy :class:`~envs.vector.TabularSimulator`.

This module imports stable-baselines3 (and so torch). ``envs`` exposes
:class:`SB3TabularVecEnv` lazily (``from envs import SB3TabularVecEnv`` imports this
module on first use), so that ``import envs`` stays free of both.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from envs.memory import LabelMemory
from envs.observations import ObsType
from envs.tabular import TabularMDP
from envs.vector import MemoryObs, ObsServer, ObsSpec, TabularSimulator


class SB3TabularVecEnv(VecEnv):
    """stable-baselines3 ``VecEnv`` over a :class:`TabularSimulator`.

    ``infos[i]`` holds ``label`` and, at the end of an episode,
    ``terminal_observation`` and ``TimeLimit.truncated``, as SB3 and imitation expect.

    ``memory`` (a :class:`~envs.memory.LabelMemory`: a history feature, or a task automaton)
    is tracked per copy from the labels and its features are appended to a flat observation
    (``infos[i]["memory"]`` is the memory after the step); ``accept_reward=True`` pays
    MiniGrid's reward only where the memory accepts (a task automaton's accepting states);
    ``memory_starts`` (memory states) starts each episode's memory in one of them, drawn uniformly,
    instead of the initial one (with ``random_start``: training in every state of the product of
    the model and a task automaton).
    """

    def __init__(
        self,
        mdp: TabularMDP,
        num_envs: int = 8,
        obs: ObsSpec = ObsType.COMPACT,
        fixed_horizon: bool = False,
        random_start: bool = False,
        seed: int | None = None,
        memory: LabelMemory | None = None,
        accept_reward: bool = False,
        memory_starts: np.ndarray | None = None,
    ) -> None:
        self.mdp, self.obs = mdp, ObsServer(mdp, obs)
        self.sim = TabularSimulator(mdp, num_envs, fixed_horizon, random_start, seed)
        self.render_mode = None
        self.mem = MemoryObs(self.obs, memory, mdp, num_envs, accept_reward, memory_starts, self.sim.rng)
        super().__init__(num_envs, self.mem.space, gym.spaces.Discrete(mdp.n_actions))
        self._actions: np.ndarray | None = None
        self._seed = seed

    def reset(self):
        if self._seed is not None:
            self.sim.seed(self._seed)
            self._seed = None
        self.sim.reset()
        self.mem.reset(self.sim.s)
        self.reset_infos = [{"label": self.mdp.labels[self.mdp.label_of[s]]} for s in self.sim.s]
        return self.mem.observe(self.sim.s)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        s2, r, term, trunc = self.sim.step(self._actions)
        r, m2 = self.mem.step(s2, r)
        labels = self.mdp.label_of[s2]
        infos: list[dict[str, Any]] = [{"label": self.mdp.labels[li]} for li in labels]
        if m2 is not None:
            for i, m in enumerate(m2.tolist()):
                infos[i]["memory"] = m
        done = term | trunc
        if done.any():
            final = self.mem.observe(s2) if m2 is not None else None
            for i in np.flatnonzero(done):
                infos[i]["terminal_observation"] = self.obs.one(s2[i]) if final is None else final[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            self.sim.reset(done)
            self.mem.reset(self.sim.s, done)
        return self.mem.observe(self.sim.s), r, done, infos

    def seed(self, seed: int | None = None):
        self.sim.seed(seed)
        return [seed] * self.num_envs

    def observe(self) -> np.ndarray:
        """The observations of the copies' current states (what the last ``reset`` or ``step``
        returned)."""
        return self.mem.observe(self.sim.s)

    def get_state(self) -> dict:
        """Everything the env needs to go on exactly where it is, JSON-able: the simulator's and
        the memories' states and generators (:meth:`set_state`; a resumed training run)."""
        tr = self.mem.tracker
        return {
            "sim": self.sim.get_state(),
            "memory": None if tr is None else tr.get_state(),
            "shared_rng": tr is not None and tr.rng is self.sim.rng,
            "seed": self._seed,
        }

    def set_state(self, state: dict) -> None:
        """Go on from :meth:`get_state`'s dict; ``ValueError`` when it does not fit this env."""
        keys = {"sim", "memory", "shared_rng", "seed"}
        if not isinstance(state, dict) or set(state) != keys:
            raise ValueError(f"an env state has the keys {sorted(keys)}, got {state!r:.80}")
        tr = self.mem.tracker
        if (tr is None) != (state["memory"] is None):
            raise ValueError(
                "the state is of an env " + ("without" if tr is not None else "with") + " a memory"
            )
        if not (state["seed"] is None or type(state["seed"]) is int) or type(state["shared_rng"]) is not bool:
            raise ValueError("seed: expected an integer or null, shared_rng: a boolean")
        put_sim = self.sim.state_setter(state["sim"])
        put_memory = None if tr is None else tr.state_setter(state["memory"])
        put_sim()  # every part checked: nothing changed before this line
        if put_memory is not None:
            put_memory()
            if state["shared_rng"]:
                tr.rng = self.sim.rng
        self._seed = state["seed"]

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None):
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
