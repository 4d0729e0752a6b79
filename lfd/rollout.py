"""Running one episode of a policy (see :mod:`lfd.policies`) in a MiniGrid env."""

from __future__ import annotations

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


def run_episode(env, policy, seed: int) -> Episode:
    """Reset ``env`` (a compact-observation wrapped :class:`envs.SlipperyGridEnv`) and
    ``policy`` with ``seed``, then act until the episode terminates or is truncated."""
    obs, info = env.reset(seed=seed)
    policy.reset(seed)
    ep = Episode([info["state"]], [], [], [info["label"]])
    t, done = 0, False
    while not done:
        a = policy.act(obs, info, t)
        obs, r, term, trunc, info = env.step(a)
        ep.states.append(info["state"])
        ep.actions.append(a)
        ep.rewards.append(r)
        ep.labels.append(info["label"])
        t, done = t + 1, term or trunc
    return ep
