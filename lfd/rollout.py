"""Running one episode of a policy (see :mod:`lfd.policies`) in a MiniGrid env."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Episode:
    """``states`` and ``labels`` have one entry per step plus the start; ``actions`` and
    ``rewards`` one per step."""

    states: list[int]
    actions: list[int]
    rewards: list[float]
    labels: list[str]

    @property
    def total_return(self) -> float:
        return float(sum(self.rewards))

    @property
    def outcome(self) -> str:
        """``goal``, ``lava`` or ``time limit`` once the episode is over (``running`` before)."""
        last = self.labels[-1]
        return {"atGoal": "goal", "lava": "lava"}.get(last, "time limit" if self.actions else "running")


def run_episode(
    env,
    policy,
    seed: int,
    on_step: Callable[[Episode, bool], None] | None = None,
    options: dict | None = None,
) -> Episode:
    """Reset ``env`` (a :class:`envs.SlipperyGridEnv` wrapped by :func:`policy_env`) and
    ``policy`` with ``seed``, then act until the episode terminates or is truncated.

    ``on_step(episode, done)`` is called after the reset and after every step (for pictures);
    ``options`` go to the env's reset (``{"start_state": s}`` starts in state ``s``).
    """
    obs, info = env.reset(seed=seed, options=options)
    policy.reset(seed)
    ep = Episode([info["state"]], [], [], [info["label"]])
    if on_step is not None:
        on_step(ep, False)
    t, done = 0, False
    while not done:
        a = policy.act(obs, info, t)
        obs, r, term, trunc, info = env.step(a)
        ep.states.append(info["state"])
        ep.actions.append(a)
        ep.rewards.append(r)
        ep.labels.append(info["label"])
        t, done = t + 1, term or trunc
        if on_step is not None:
            on_step(ep, done)
    return ep


def policy_env(policy, env):
    """``env`` (an unwrapped :class:`envs.SlipperyGridEnv`) wrapped to show ``policy`` what it reads:
    the compact observation, or, for a policy with an ``obs_config`` (a view such as the egocentric
    one, :class:`lfd.policies.SB3Policy`), that view built from MiniGrid's own observation
    (:class:`envs.ObsTypeWrapper`, MiniGrid's ``gen_obs``), not from the tables it was trained on."""
    from envs import CompactObsWrapper, ObsTypeWrapper

    cfg = getattr(policy, "obs_config", None)
    return CompactObsWrapper(env) if cfg is None else ObsTypeWrapper(env, cfg)


def model_traces(policy, mdp, n: int, seed: int = 0) -> list[tuple[str, ...]]:
    """``n`` label traces of ``policy`` run on the tabular model itself (no MiniGrid rendering):
    the policy sees its observation (the compact one, or its view) and ``info["state"]``/``info["label"]`` as in the
    env, and is reset with ``seed + i`` for episode ``i``; the model's randomness comes from
    one generator seeded with ``seed``."""
    import numpy as np

    from envs import TabularSimulator
    from lfd.exact import markov_table

    table = markov_table(policy, mdp)
    if table is not None:
        return _markov_traces(table, mdp, n, seed)
    sim = TabularSimulator(mdp, 1, seed=seed)
    nxt, cum, A = sim._next, sim._cum, mdp.n_actions
    names = [mdp.labels[i] for i in mdp.label_of]
    feats = policy.inputs(mdp) if getattr(policy, "obs_config", None) is not None else mdp.features
    term = mdp.terminal
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        policy.reset(seed + i)
        s = int(sim.sample_starts(1)[0])
        labels = [names[s]]
        for t in range(mdp.horizon):
            r = s * A + int(policy.act(feats[s], {"state": s, "label": labels[-1]}, t))
            s = int(nxt[r, int((rng.random() >= cum[r]).sum())])
            labels.append(names[s])
            if term[s]:
                break
        out.append(tuple(labels))
    return out


def _markov_traces(pi, mdp, n: int, seed: int) -> list[tuple[str, ...]]:
    """:func:`model_traces` for a Markov policy table, all ``n`` episodes stepped at once."""
    import numpy as np

    from envs import TabularSimulator

    sim = TabularSimulator(mdp, n, seed=seed)
    sim.reset()
    rng = np.random.default_rng(seed + 1)
    pi = np.asarray(pi)
    det = pi.dtype.kind in "iu"
    timed = pi.ndim == (2 if det else 3)
    states = [sim.s.copy()]
    alive = np.ones(n, dtype=bool)
    ends = np.full(n, mdp.horizon, dtype=np.int64)
    for t in range(mdp.horizon):
        pt = pi[min(t, len(pi) - 1)] if timed else pi
        if det:
            a = pt[sim.s]
        else:
            cum = np.cumsum(pt[sim.s], axis=1)
            a = np.minimum((rng.random(n)[:, None] * cum[:, -1:] >= cum).sum(axis=1), mdp.n_actions - 1)
        s2, *_ = sim.step(a)
        states.append(s2.copy())
        done = alive & mdp.terminal[s2]
        ends[done] = t + 1
        alive &= ~done
        if not alive.any():
            break
    S = np.stack(states, axis=1)
    names = np.array([mdp.labels[i] for i in mdp.label_of], dtype=object)
    return [tuple(names[S[i, : ends[i] + 1]]) for i in range(n)]


def total_variation(a: list[tuple[str, ...]], b: list[tuple[str, ...]]) -> float:
    """``1/2 sum_x |p(x) - q(x)|`` between the empirical distributions of two samples of traces."""
    from collections import Counter

    ca, cb = Counter(a), Counter(b)
    na, nb = len(a), len(b)
    # In integers, exactly: a float sum in the order of a set of strings would change in its last
    # digits from one process to the next (Python salts string hashes per process).
    return 0.5 * sum(abs(ca[x] * nb - cb[x] * na) for x in ca.keys() | cb.keys()) / (na * nb)
