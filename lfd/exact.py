"""Exact evaluation of a policy through the model, for every kind of policy.

Every policy the workbench runs on a tabular layout is a function of the tabular state
(plus, for a product policy, the automaton state it tracks from the labels), so its closed
loop with the exact :class:`~envs.TabularMDP` is a Markov chain and its statistics over one
episode of ``H`` actions can be computed exactly instead of sampled:

* a **Markov policy table** ``pi`` (``[S]`` or ``[H, S]`` actions, ``[S, A]`` or ``[H, S, A]``
  probabilities) by one forward pass of the state distribution ``d_t`` (:func:`markov_stats`);
* a **neural policy** (SB3, on the compact observation or on a view such as MiniGrid's
  egocentric one, :class:`envs.ObsConfig`) by reading its action distribution at every state,
  ``pi[s, a]``, from the network run on the layout's observation table (the view is a function
  of the state, :func:`envs.observation_table`): greedy (its argmax, how the workbench runs it)
  and stochastic (sampling from it). On a union of layouts (:func:`envs.union_mdp`) the
  statistics are the weighted mean over its layouts;
* a **product policy** by its own closed loop over ``(t, s, q)``
  (:meth:`synthesis.policy.ProductPolicy.closed_loop`);
* a **policy with a label memory** (a history feature or a task automaton beside the compact
  observation, :class:`lfd.learners.memory.MemorySB3Policy`) by the forward pass over
  ``(s, m)`` of :func:`lfd.tasks.task_stats`.

:func:`exact` dispatches on the kind. Monte Carlo in the MiniGrid env stays as a cross-check
(tests check agreement within 3 standard errors for every kind).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from envs import TabularMDP


@dataclass(frozen=True)
class ExactResult:
    """A policy's exact statistics over one episode (``H`` actions at most).

    Attributes:
        expected_return: MiniGrid's expected return, ``E[1 - 0.9 T / H; goal]``.
        p_success: P(the episode ends at the goal).
        p_lava: P(the episode ends in lava, or any terminal state that pays nothing).
        p_truncated: P(the time limit ends the episode); the three sum to 1.
        expected_steps: ``E[min(T, H)]``, the expected episode length.
    """

    expected_return: float
    p_success: float
    p_lava: float
    p_truncated: float
    expected_steps: float

    def to_dict(self) -> dict:
        return asdict(self)


def _rows_for(mdp: TabularMDP, pi_t: np.ndarray):
    """The Markov chain ``P[s, s']`` of one step under ``pi_t`` (``[S]`` actions or ``[S, A]`` probabilities)."""
    import scipy.sparse as sp

    S, A = mdp.n_states, mdp.n_actions
    if pi_t.ndim == 1:
        return mdp.T[np.arange(S) * A + pi_t]
    W = sp.csr_matrix((pi_t.ravel(), (np.repeat(np.arange(S), A), np.arange(S * A))), shape=(S, S * A))
    return (W @ mdp.T).tocsr()


def markov_stats(mdp: TabularMDP, pi: np.ndarray) -> ExactResult:
    """Exact statistics of a Markov policy table (see the module docstring) from the initial
    distribution: ``d_{t+1} = d_t P_t``, the mass entering the goal at step ``t + 1`` paid
    ``1 - decay (t + 1) / H``."""
    H, S, A = mdp.horizon, mdp.n_states, mdp.n_actions
    p = np.asarray(pi)
    det = p.dtype.kind in "iu"
    if det and p.shape not in ((S,), (H, S)):
        raise ValueError(f"a deterministic policy must be [S] or [H, S] = [{H}, {S}], got {p.shape}")
    if not det and p.shape not in ((S, A), (H, S, A)):
        raise ValueError(f"a stochastic policy must be [S, A] or [H, S, A] = [{H}, {S}, {A}], got {p.shape}")
    stationary = p.ndim == (1 if det else 2)
    goal = mdp.terminal & (mdp.R > 0)
    term = mdp.terminal
    d = np.asarray(mdp.init, dtype=float).copy()
    ret = steps = 0.0
    P = _rows_for(mdp, p) if stationary else None
    for t in range(H):
        live = d * ~term
        steps += live.sum()
        Pt = P if stationary else _rows_for(mdp, p[t])
        nxt = live @ Pt
        ret += float(nxt[goal].sum()) * float(mdp.step_reward(t + 1))
        d = nxt + d * term  # terminal mass stays where it is
    p_goal = float(d[goal].sum())
    p_term = float(d[term].sum())
    return ExactResult(float(ret), p_goal, p_term - p_goal, float(d[~term].sum()), float(steps))


def action_probs(policy, mdp: TabularMDP) -> np.ndarray | None:
    """``[S, A]``: the action distribution of an SB3 policy at every state, or None if it has none."""
    import torch

    model = getattr(policy, "model", None)
    net = getattr(model, "policy", None)
    if net is None or not hasattr(net, "get_distribution"):
        return None
    if hasattr(policy, "inputs"):  # what it reads in every state (the compact one, or a view)
        feats = policy.inputs(mdp)
    else:
        feats = mdp.features
        if feats.shape[1] != model.observation_space.shape[0]:
            raise ValueError(
                f"the policy reads {model.observation_space.shape[0]} features and {mdp.name} has {feats.shape[1]}"
            )
    out = []
    with torch.no_grad():
        for i in range(0, len(feats), 65_536):
            dist = net.get_distribution(torch.as_tensor(feats[i : i + 65_536])).distribution
            out.append(dist.probs.numpy().astype(np.float64))
    probs = np.concatenate(out)
    return probs / probs.sum(axis=1, keepdims=True)


def markov_table(policy, mdp: TabularMDP) -> np.ndarray | None:
    """The policy as a Markov table on ``mdp`` as it acts (``[S]``/``[H, S]`` actions or
    ``[S, A]``/``[H, S, A]`` probabilities), or None for a policy with memory (a product policy)."""
    if hasattr(policy, "closed_loop"):
        return None
    pi = getattr(policy, "pi", None)
    if pi is not None:
        return np.asarray(pi)
    if hasattr(policy, "table"):
        return policy.table(mdp) if getattr(policy, "deterministic", True) else action_probs(policy, mdp)
    return None


def exact(policy, mdp: TabularMDP, stochastic: bool = False) -> ExactResult | None:
    """The policy's exact statistics on ``mdp`` as it acts (``stochastic=True``: an SB3 policy
    sampling from its action distribution instead of taking the argmax); None for a policy
    whose kind has no exact evaluation.

    Raises:
        ValueError: the policy does not fit ``mdp`` (another state space or observation size).
    """
    if hasattr(policy, "closed_loop"):
        if stochastic:
            return None
        cl = policy.closed_loop(mdp)
        return ExactResult(cl.expected_return, cl.p_goal, cl.p_lava, cl.p_truncated, cl.expected_steps)
    if hasattr(policy, "finite_memory"):  # a policy with a label memory (lfd.tasks.exact)
        from automata.dfa import universal
        from lfd.tasks.exact import ExactError, task_stats

        try:
            fm = policy.finite_memory(mdp, stochastic=stochastic)
        except ExactError as e:
            raise ValueError(str(e)) from None
        st = task_stats(fm, mdp, universal(mdp.labels))
        return ExactResult(st.expected_return, st.p_goal, st.p_fail, st.p_truncated, st.expected_steps)
    pi = getattr(policy, "pi", None)
    if pi is not None:
        if stochastic:
            return None
        pi = np.asarray(pi)
        H = mdp.horizon
        if pi.ndim == (2 if pi.dtype.kind in "iu" else 3) and len(pi) != H:
            pi = pi[np.minimum(np.arange(H), len(pi) - 1)]
        n = pi.shape[-1] if pi.dtype.kind in "iu" else pi.shape[-2]
        if n != mdp.n_states:
            raise ValueError(f"the policy has {n} states and {mdp.name} has {mdp.n_states}")
        return markov_stats(mdp, pi)
    if hasattr(policy, "table"):
        if stochastic:
            probs = action_probs(policy, mdp)
            return None if probs is None else markov_stats(mdp, probs)
        return markov_stats(mdp, policy.table(mdp))
    return None
