"""One evaluation function for every policy: Monte Carlo in the MiniGrid env, and the exact
statistics through the model (:mod:`lfd.exact`) where the policy has them."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

import envs
from lfd.rollout import policy_env, run_episode

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EvalResult:
    """Monte Carlo statistics over ``episodes`` episodes.

    ``mean_return`` and ``return_se`` (standard error) are of MiniGrid's episode
    return; ``success_rate`` the fraction ending at the goal, ``lava_rate`` in
    lava (or any terminal cell without reward, such as a legend's terminal letter); ``mean_steps`` the mean episode length; ``optimal_value`` the env's optimum.

    The ``exact_*`` fields are the policy's exact statistics as it acts (:func:`lfd.exact.exact`;
    ``exact_value`` its expected return), and the ``stochastic_*`` ones those of a neural policy
    sampling from its action distribution instead of taking the argmax; None where there are none.
    """

    policy: str
    env: str
    episodes: int
    seed: int
    mean_return: float
    return_se: float
    success_rate: float
    lava_rate: float
    mean_steps: float
    exact_value: float | None
    optimal_value: float
    exact_success: float | None = None
    exact_lava: float | None = None
    exact_steps: float | None = None
    stochastic_return: float | None = None
    stochastic_success: float | None = None
    stochastic_lava: float | None = None

    def __repr__(self) -> str:
        ex = "" if self.exact_value is None else f", exact {self.exact_value:.4f}"
        return (
            f"EvalResult({self.policy!r} on {self.env}, {self.episodes} episodes: return {self.mean_return:.4f} "
            f"± {self.return_se:.4f}{ex} of optimal {self.optimal_value:.4f}, success {self.success_rate:.1%}, "
            f"lava {self.lava_rate:.1%}, {self.mean_steps:.1f} steps)"
        )

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate(
    policy,
    env: str,
    episodes: int = 500,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
) -> EvalResult:
    """Run ``policy`` for ``episodes`` episodes in the MiniGrid env ``env`` (an env id
    or a layout); episode ``i`` is seeded ``seed + i``.

    ``progress(k)`` is called after each episode, for progress bars.
    """
    spec = envs.EnvSpec.resolve(env)
    genv = policy_env(policy, envs.make_env(spec))  # what the policy reads, from MiniGrid's own
    mdp = genv.unwrapped.mdp
    rets = np.zeros(episodes)
    steps = np.zeros(episodes, dtype=np.int64)
    goal = np.zeros(episodes, dtype=bool)
    lava = np.zeros(episodes, dtype=bool)
    for i in range(episodes):
        ep = run_episode(genv, policy, seed + i)
        rets[i] = ep.total_return
        steps[i] = len(ep.actions)
        last = ep.states[-1]  # the goal and lava by the model, whatever a legend calls them
        goal[i] = bool(mdp.terminal[last] and mdp.R[last] > 0)
        lava[i] = bool(mdp.terminal[last] and not mdp.R[last] > 0)
        if progress is not None:
            progress(i + 1)
    from lfd.exact import exact as exact_stats

    ex = exact_stats(policy, mdp)
    st = exact_stats(policy, mdp, stochastic=True)
    res = EvalResult(
        policy=getattr(policy, "name", type(policy).__name__),
        env=spec.name,
        episodes=episodes,
        seed=seed,
        mean_return=float(rets.mean()),
        return_se=float(rets.std(ddof=1) / np.sqrt(episodes)) if episodes > 1 else 0.0,
        success_rate=float(goal.mean()),
        lava_rate=float(lava.mean()),
        mean_steps=float(steps.mean()),
        exact_value=None if ex is None else ex.expected_return,
        optimal_value=mdp.optimal_value,
        exact_success=None if ex is None else ex.p_success,
        exact_lava=None if ex is None else ex.p_lava,
        exact_steps=None if ex is None else ex.expected_steps,
        stochastic_return=None if st is None else st.expected_return,
        stochastic_success=None if st is None else st.p_success,
        stochastic_lava=None if st is None else st.p_lava,
    )
    log.info("evaluated %s on %s: return %.4f +- %.4f", res.policy, env, res.mean_return, res.return_se)
    return res
