"""Fast vectorized envs that step many copies of a :class:`TabularMDP` in numpy.

MiniGrid spends most of a step rendering the observation; these envs sample
``s' ~ T[s, a, :]`` for all copies at once and never render, so PPO and GAIL can
train on the exact model. One numpy core, :class:`TabularSimulator`, serves two
adapters:

* :class:`TabularVectorEnv`, gymnasium's ``VectorEnv`` API (same-step autoreset:
  ``info["final_obs"]`` / ``info["_final_obs"]`` hold the last observation);
* :class:`envs.sb3.SB3TabularVecEnv`, stable-baselines3's ``VecEnv`` API
  (``infos[i]["terminal_observation"]``), which PPO and imitation train on. It lives in
  its own module so that ``import envs`` does not import torch or stable-baselines3.

Observations are any :class:`~envs.observations.ObsType` (``"index"``, ``"compact"``,
``"egocentric"``, ``"full"``, ``"egocentric+compact"``, ...) or
:class:`~envs.observations.ObsConfig`: each env serves ``table[s]`` from the model's
precomputed :func:`~envs.observations.observation_table`, so a MiniGrid view costs one
gather, and equals what the MiniGrid env (wrapped in
:class:`~envs.wrappers.ObsTypeWrapper`) shows in the same state. Rewards, termination and truncation follow the MiniGrid env; with
``fixed_horizon=True`` goal and lava are absorbing and every episode lasts
exactly ``H`` steps, like :class:`envs.wrappers.FixedHorizonWrapper`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from envs.memory import LabelMemory, LabelMemoryError, MemoryTracker, state_generator, state_indices
from envs.observations import ObsConfig, ObsType, observation_space, observation_table
from envs.tabular import TabularMDP

ObsSpec = ObsConfig | ObsType | str


class TabularSimulator:
    """Steps ``n`` copies of an MDP. Arrays: ``s[n]`` states, ``t[n]`` steps taken.

    Args:
        mdp: the model.
        n: number of copies.
        fixed_horizon: goal/lava absorbing and episodes of exactly ``H`` steps.
        random_start: start each episode in a uniformly random non-terminal state
            (for training) instead of the model's initial distribution.
        seed: seeds the numpy generator.
    """

    def __init__(
        self,
        mdp: TabularMDP,
        n: int,
        fixed_horizon: bool = False,
        random_start: bool = False,
        seed: int | None = None,
    ) -> None:
        self.mdp, self.n = mdp, int(n)
        self.fixed_horizon, self.random_start = bool(fixed_horizon), bool(random_start)
        self.rng = np.random.default_rng(seed)
        T = mdp.T
        nnz = np.diff(T.indptr)
        K = int(nnz.max())
        rows = np.repeat(np.arange(T.shape[0]), nnz)
        pos = np.arange(T.nnz) - T.indptr[rows]
        # Padded [S*A, K] tables of successors and cumulative probabilities. From
        # each row's last real entry on, the cumulative value is 2, so rounding in
        # the sum can never select a padded slot.
        self._next = np.zeros((T.shape[0], K), dtype=np.int64)
        self._next[rows, pos] = T.indices
        probs = np.zeros((T.shape[0], K))
        probs[rows, pos] = T.data
        self._cum = np.cumsum(probs, axis=1)
        self._cum[np.arange(K)[None, :] >= (nnz - 1)[:, None]] = 2.0
        self._nonterminal = np.flatnonzero(~mdp.terminal)
        self._init_cum = np.cumsum(mdp.init)
        self.s = np.zeros(self.n, dtype=np.int64)
        self.t = np.zeros(self.n, dtype=np.int64)

    def seed(self, seed: int | None) -> None:
        self.rng = np.random.default_rng(seed)

    def get_state(self) -> dict:
        """Where the copies are, JSON-able: ``s[n]``, ``t[n]`` and the generator's state, what
        :meth:`state_setter` needs to go on exactly as this simulator would (a resumed run)."""
        return {"s": self.s.tolist(), "t": self.t.tolist(), "rng": self.rng.bit_generator.state}

    def state_setter(self, state: dict) -> Callable[[], None]:
        """Check :meth:`get_state`'s dict against this simulator (``ValueError`` when it does not
        fit) and return the function that puts it in place, so that a caller can check several
        parts before it changes any."""
        if not isinstance(state, dict) or set(state) != {"s", "t", "rng"}:
            raise ValueError(f"a simulator state has the keys rng, s and t, got {state!r:.80}")
        s = state_indices(state["s"], self.n, self.mdp.n_states, "s")
        t = state_indices(state["t"], self.n, self.mdp.horizon + 1, "t")
        rng = state_generator(state["rng"])

        def put() -> None:
            self.s, self.t, self.rng = s, t, rng

        return put

    def sample_starts(self, k: int) -> np.ndarray:
        if self.random_start:
            return self._nonterminal[self.rng.integers(len(self._nonterminal), size=k)]
        return np.minimum(
            np.searchsorted(self._init_cum, self.rng.random(k), side="right"), self.mdp.n_states - 1
        )

    def reset(self, mask: np.ndarray | None = None) -> None:
        if mask is None:
            mask = np.ones(self.n, dtype=bool)
        k = int(mask.sum())
        if k:
            self.s[mask] = self.sample_starts(k)
            self.t[mask] = 0

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance every copy; returns ``(s_next, reward, terminated, truncated)``, each ``[n]``.

        Does not reset: call :meth:`reset` with the done mask.
        """
        a = np.asarray(actions, dtype=np.int64).reshape(self.n)
        rows = self.s * self.mdp.n_actions + a
        u = self.rng.random(self.n)
        k = (u[:, None] >= self._cum[rows]).sum(axis=1)
        s2 = self._next[rows, k]
        self.t += 1
        was_terminal = self.mdp.terminal[self.s]
        reward = np.where(was_terminal, 0.0, self.mdp.R[s2] * self.mdp.step_reward(self.t))
        terminated = np.zeros(self.n, dtype=bool) if self.fixed_horizon else self.mdp.terminal[s2].copy()
        truncated = self.t >= self.mdp.horizon
        self.s = s2
        return s2, reward.astype(np.float32), terminated, truncated


class ObsServer:
    """``obs(s)``: the observations of states ``s[n]`` from the precomputed table,
    ``[n, ...]`` (or a dict of such arrays); ``one(s)`` for a single state."""

    def __init__(self, mdp: TabularMDP, obs: ObsSpec) -> None:
        self.config = ObsConfig.of(obs)
        self.space = observation_space(mdp, self.config)
        self.table = observation_table(mdp, self.config)

    def __call__(self, s: np.ndarray):
        if isinstance(self.table, dict):
            return {k: v[s] for k, v in self.table.items()}
        return self.table[s]

    def one(self, s: int):
        if isinstance(self.table, dict):
            return {k: v[s].copy() for k, v in self.table.items()}
        return self.table[s].copy()


class MemoryObs:
    """The observations of a vector env with an optional :class:`~envs.memory.LabelMemory`:
    without one, :class:`ObsServer`'s; with one, ``[obs(s), features(m)]`` float32 (a flat
    ``Box`` observation is needed), the memory tracked per copy, and with ``accept_reward`` the
    reward kept only where the memory accepts."""

    def __init__(
        self,
        server: ObsServer,
        memory: LabelMemory | None,
        mdp: TabularMDP,
        n: int,
        accept_reward: bool,
        starts: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.server = server
        self.tracker = None if memory is None else MemoryTracker(memory, mdp, n, starts, rng)
        self.accept_reward = bool(accept_reward)
        if memory is None:
            if accept_reward:
                raise LabelMemoryError(
                    "accept_reward needs a memory with accepting states (a task automaton)"
                )
            self.space = server.space
            return
        if memory.accepting is None and accept_reward:
            raise LabelMemoryError(f"accept_reward needs accepting states; memory {memory.name!r} has none")
        sp = server.space
        if not (isinstance(sp, gym.spaces.Box) and len(sp.shape) == 1):
            raise LabelMemoryError(
                f"a memory is appended to a flat Box observation; {server.config} gives {sp}"
            )
        lo = np.concatenate(
            [np.full(sp.shape, sp.low, dtype=np.float32).ravel(), np.zeros(memory.n_features)]
        )
        hi = np.concatenate(
            [np.full(sp.shape, sp.high, dtype=np.float32).ravel(), np.ones(memory.n_features)]
        )
        self.space = gym.spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)

    def reset(self, s: np.ndarray, mask: np.ndarray | None = None) -> None:
        if self.tracker is not None:
            self.tracker.reset(s, mask)

    def step(self, s2: np.ndarray, reward: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        if self.tracker is None:
            return reward, None
        m2 = self.tracker.step(s2).copy()
        return (self.tracker.gate(reward, m2) if self.accept_reward else reward), m2

    def observe(self, s: np.ndarray):
        base = self.server(s)
        return base if self.tracker is None else self.tracker.observe(base)


class TabularVectorEnv(VectorEnv):
    """gymnasium ``VectorEnv`` over a :class:`TabularSimulator` (same-step autoreset).

    ``info["label"]`` is an ``[n]`` array of label names of the states reached.
    ``obs`` is the observation (see the module docstring); ``self.obs.config`` is it
    as an :class:`~envs.observations.ObsConfig`. ``memory``, ``accept_reward`` and
    ``memory_starts`` as in :class:`envs.sb3.SB3TabularVecEnv` (``info["memory"]``: the memories
    after the step).
    """

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.SAME_STEP}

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
        self.num_envs = int(num_envs)
        self.mem = MemoryObs(self.obs, memory, mdp, self.num_envs, accept_reward, memory_starts, self.sim.rng)
        self.single_observation_space = self.mem.space
        self.single_action_space = gym.spaces.Discrete(mdp.n_actions)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self._labels = np.array(mdp.labels, dtype=object)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.sim.seed(seed)
        self.sim.reset()
        self.mem.reset(self.sim.s)
        return self.mem.observe(self.sim.s), {"label": self._labels[self.mdp.label_of[self.sim.s]]}

    def step(self, actions):
        s2, r, term, trunc = self.sim.step(actions)
        r, m2 = self.mem.step(s2, r)
        info: dict[str, Any] = {"label": self._labels[self.mdp.label_of[s2]]}
        if m2 is not None:
            info["memory"] = m2
        done = term | trunc
        if done.any():
            final = np.empty(self.num_envs, dtype=object)
            last = self.mem.observe(s2) if m2 is not None else None
            for i in np.flatnonzero(done):
                final[i] = self.obs.one(s2[i]) if last is None else last[i].copy()
            info["final_obs"], info["_final_obs"] = final, done.copy()
            self.sim.reset(done)
            self.mem.reset(self.sim.s, done)
        return self.mem.observe(self.sim.s), r, term, trunc, info
