"""The product policy as a controller for the gymnasium env, and its exact evaluation.

The controller keeps the PDFA state ``q`` online from ``info["label"]``: at the
first step ``q = delta(q0, L(s0))``, then ``q = delta(q, L(s'))`` after every
step, and acts with the synthesized ``pi(s, q)`` (or ``pi(t, s, q)``).

**Fallback when the run leaves the PDFA's support.** If the label just seen has
probability 0 in ``q`` (the trace can no longer be produced by the PDFA; this
happens after an unlucky slip, or on a layout the spec never saw), the
controller *re-synchronises*: it jumps to the PDFA state ``q*`` that maximises
the product value ``V(s', q*)`` among the product states at the current MDP
state ``s'`` (lowest ``q*`` on ties) and carries on from there. If the product
has no state at ``s'`` at all, the controller is *lost* (``q = -1``) and acts by
one-step lookahead, ``argmax_a sum_s'' T(s''|s', a) max_q V(s'', q)``, trying
to re-synchronise again after the next step.

All of this compiles into two tables, so the controller is a finite-state
machine that can be saved, loaded and evaluated exactly:

* ``next_q[q + 1, s']``: the PDFA state after reaching ``s'`` from ``q`` (row 0: lost).
* ``act[t, s, q + 1]``: the action (``t`` has length 1 for a stationary policy).

:meth:`ProductPolicy.expected_return` evaluates the closed loop of controller and
MDP exactly: MiniGrid's expected episode return, by backward induction over
``(t, s, q)``. :meth:`ProductPolicy.closed_loop` evaluates the closed loop over the
episode (``H = mdp.horizon`` actions) by a forward pass over the occupancy of
``(s, q + 1)`` and returns every achieved quantity at once (:class:`ClosedLoop`):
the probability that the trace is accepted, the objective's achieved value,
P(goal), P(lava), the expected return and the expected episode length.

**Predicted against achieved.** The acceptance mass is tracked only along runs
whose trace stays in the PDFA's support: on those runs the controller's ``q`` is
the PDFA's state and its action is the synthesized ``pi(t, x)``, so the closed
loop follows the product exactly; a run that leaves the support can never be
accepted again, whatever the fallback does afterwards. Hence for a policy
synthesized with the bound ``H = mdp.horizon`` the achieved value equals the
predicted ``value`` (up to the tie tolerance of value iteration, ``H * 1e-9``).
The fallback only changes what such a run does next: whether it still reaches
the goal (P(goal), return), not whether it is accepted.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from automata.atomic import write_text_atomic
from automata.jsonfile import loads
from automata.pdfa import PDFA, PDFAError
from envs.tabular import TabularMDP
from synthesis.product import Objective, ProductMDP, label_map
from synthesis.solve import Solution, clip_probability

FORMAT_NAME = "lfd-product-policy"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class ClosedLoop:
    """Exact statistics of a controller run on a :class:`TabularMDP` for one episode of
    ``horizon = mdp.horizon`` actions (see the module docstring).

    Attributes:
        value: the objective's achieved value: ``likelihood``, the expected probability of the
            trace under the PDFA; ``reach``, equal to ``p_accept``. Compare with the synthesized
            ``ProductPolicy.value``.
        p_accept: P(the trace stays in the PDFA's support and stops, within the episode, in a
            state with ``F > 0``): the ``reach`` objective, whatever the policy's objective.
        accepted_return: the MiniGrid return earned by accepted runs, weighted as ``value`` is:
            ``E[w(trace) R(s_T) (1 - decay T / H)]`` with ``w`` the trace's probability
            (``likelihood``) or acceptance indicator (``reach``); :mod:`synthesis.tradeoff`'s
            second objective.
        p_goal: P(the episode ends in a rewarding terminal state, the goal): MiniGrid's success.
        p_lava: P(the episode ends in a terminal state without reward: lava in the gridworlds).
        p_truncated: P(no terminal state within the episode); the three sum to 1.
        expected_return: MiniGrid's expected episode return (equals :meth:`ProductPolicy.expected_return`).
        expected_steps: the expected episode length, ``E[min(T, H)]``.
        horizon: ``H``, the episode's number of actions.
    """

    value: float
    p_accept: float
    accepted_return: float
    p_goal: float
    p_lava: float
    p_truncated: float
    expected_return: float
    expected_steps: float
    horizon: int

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(eq=False)
class ProductPolicy:
    """A synthesized controller (see the module docstring).

    Attributes:
        pdfa: the specification.
        next_q: ``[Q + 1, S]`` int, PDFA-state tracking with the fallback built in.
        act: ``[H or 1, S, Q + 1]`` int, the action at step ``t`` in ``(s, q)``.
        objective, horizon: how it was synthesized; ``value`` its objective value.
        env: the env id or layout it was synthesized for.
    """

    pdfa: PDFA
    next_q: np.ndarray
    act_table: np.ndarray
    objective: Objective
    horizon: int | None
    value: float
    env: str = ""
    name: str = "synthesis"
    meta: dict = field(default_factory=dict)
    manifest: dict | None = None  # the workbench's policy manifest, stored under "manifest"
    q: int = -1

    # --- the Policy protocol of lfd.policies ---------------------------------
    def reset(self, seed: int | None = None) -> None:
        self.q = -1

    def act(self, obs: Any, info: dict, t: int) -> int:
        s = int(info["state"])
        self.q = int(self.next_q[self.pdfa.q0 + 1 if t == 0 else self.q + 1, s])
        return int(self.act_table[min(t, len(self.act_table) - 1), s, self.q + 1])

    def exact_value(self, mdp: TabularMDP) -> float:
        """The closed loop's exact expected MiniGrid return on ``mdp``.

        Raises:
            ValueError: the controller was compiled for a model with other states.
        """
        if self.next_q.shape[1] != mdp.n_states:
            raise ValueError(
                f"the controller was compiled for a model of {self.next_q.shape[1]} states; "
                f"{mdp.name} has {mdp.n_states}"
            )
        return self.expected_return(mdp)

    # --- exact closed-loop evaluation ----------------------------------------
    def expected_return(self, mdp: TabularMDP) -> float:
        """MiniGrid's expected episode return of controller + MDP, by backward induction
        over ``(t, s, q)`` with the step-count-dependent reward."""
        S, A, H = mdp.n_states, mdp.n_actions, mdp.horizon
        Q1 = self.next_q.shape[0]
        D = mdp.T  # CSR [S*A, S]
        coo = D.tocoo()
        src_s, a_of, dst = coo.row // A, coo.row % A, coo.col
        p = coo.data
        V = np.zeros((S, Q1))  # V[s, q+1] at step t+1
        for t in range(H - 1, -1, -1):
            act = self.act_table[min(t, len(self.act_table) - 1)]  # [S, Q1]
            Vn = np.zeros((S, Q1))
            r_step = mdp.R * mdp.step_reward(t + 1)
            for q1 in range(Q1):
                chosen = act[src_s, q1] == a_of  # transitions of the chosen action
                ss, s2, pp = src_s[chosen], dst[chosen], p[chosen]
                q2 = self.next_q[q1, s2] + 1
                cont = np.where(mdp.terminal[s2], 0.0, V[s2, q2])
                np.add.at(Vn[:, q1], ss, pp * (r_step[s2] + cont))
            Vn[mdp.terminal] = 0.0
            V = Vn
        s0 = mdp.start_state
        q_first = self.next_q[self.pdfa.q0 + 1, s0] + 1
        return float(V[s0, q_first])

    def closed_loop(self, mdp: TabularMDP) -> ClosedLoop:
        """Exact closed-loop statistics over one episode (``mdp.horizon`` actions) on ``mdp``,
        the model the controller was synthesized for (same states), by a forward pass over the
        occupancy ``d[s, q + 1]`` of the controller's states, and its acceptance-weighted part
        ``w[s, q + 1]`` (see :class:`ClosedLoop`); costs ``O(H * reached (s, q) * branching)``."""
        S, A, H = mdp.n_states, mdp.n_actions, mdp.horizon
        if self.next_q.shape[1] != S:
            raise ValueError(
                f"the controller was compiled for {self.next_q.shape[1]} MDP states, the model has {S}"
            )
        pdfa = self.pdfa
        Q1 = self.next_q.shape[0]
        x_of = label_map(mdp, pdfa)
        xs = np.maximum(x_of, 0)
        known = x_of >= 0
        # Emission weights of reading L(s') in q, rows q + 1 (row 0, lost: no weight).
        P_ind = (pdfa.P > 0).astype(float)
        P_obj = pdfa.P if self.objective is Objective.likelihood else P_ind
        F_ind = (pdfa.F > 0).astype(float)
        F_obj = pdfa.F if self.objective is Objective.likelihood else F_ind
        w_obj = np.zeros((Q1, S))
        w_ind = np.zeros((Q1, S))
        w_obj[1:] = np.where(known, P_obj[:, xs], 0.0)
        w_ind[1:] = np.where(known, P_ind[:, xs], 0.0)
        stop_obj = np.concatenate([[0.0], F_obj])  # [Q1]
        stop_ind = np.concatenate([[0.0], F_ind])
        goal = mdp.terminal & (mdp.R > 0)
        lava = mdp.terminal & ~(mdp.R > 0)
        indptr, indices, data = mdp.T.indptr, mdp.T.indices, mdp.T.data
        # Start: d0 over (s, q1) from init; the weights of the first label.
        s_init = np.flatnonzero(mdp.init > 0)
        q1_init = self.next_q[pdfa.q0 + 1, s_init] + 1
        flat0 = s_init * Q1 + q1_init
        d = np.bincount(flat0, mdp.init[s_init], minlength=S * Q1)
        wo = np.bincount(flat0, mdp.init[s_init] * w_obj[pdfa.q0 + 1, s_init], minlength=S * Q1)
        wi = np.bincount(flat0, mdp.init[s_init] * w_ind[pdfa.q0 + 1, s_init], minlength=S * Q1)
        tot = dict(value=0.0, p_accept=0.0, acc_ret=0.0, goal=0.0, lava=0.0, ret=0.0, steps=0.0)
        # A start in a terminal state stops at once (0 steps, no reward).
        at_term = mdp.terminal[s_init]
        if at_term.any():
            f = flat0[at_term]
            tot["value"] += float((wo[f] * stop_obj[q1_init[at_term]]).sum())
            tot["p_accept"] += float((wi[f] * stop_ind[q1_init[at_term]]).sum())
            tot["goal"] += float(d[f][goal[s_init[at_term]]].sum())
            tot["lava"] += float(d[f][lava[s_init[at_term]]].sum())
            d[f] = wo[f] = wi[f] = 0.0
        Ht = len(self.act_table)
        for t in range(H):
            idx = np.flatnonzero(d)
            if not len(idx):
                break
            tot["steps"] += float(d[idx].sum())
            s, q1 = idx // Q1, idx % Q1
            a = self.act_table[min(t, Ht - 1)][s, q1].astype(np.int64)
            rows = s * A + a
            cnt = indptr[rows + 1] - indptr[rows]
            pos = np.repeat(indptr[rows] - np.cumsum(cnt) + cnt, cnt) + np.arange(cnt.sum())
            src = np.repeat(np.arange(len(idx)), cnt)
            s2, p = indices[pos], data[pos]
            qs = q1[src]
            q2 = self.next_q[qs, s2] + 1
            dest = s2 * Q1 + q2
            mass = d[idx][src] * p
            mo = wo[idx][src] * p * w_obj[qs, s2]
            mi = wi[idx][src] * p * w_ind[qs, s2]
            term = mdp.terminal[s2]
            if term.any():
                r = float(mdp.step_reward(t + 1))
                g = goal[s2] & term
                tot["goal"] += float(mass[g].sum())
                tot["lava"] += float(mass[lava[s2] & term].sum())
                tot["ret"] += r * float((mass[g] * mdp.R[s2[g]]).sum())
                acc_o = mo[term] * stop_obj[q2[term]]
                tot["value"] += float(acc_o.sum())
                tot["p_accept"] += float((mi[term] * stop_ind[q2[term]]).sum())
                tot["acc_ret"] += r * float((acc_o * mdp.R[s2[term]]).sum())
                live = ~term
                dest, mass, mo, mi = dest[live], mass[live], mo[live], mi[live]
            d = np.bincount(dest, mass, minlength=S * Q1)
            wo = np.bincount(dest, mo, minlength=S * Q1)
            wi = np.bincount(dest, mi, minlength=S * Q1)
        # Probabilities clipped to [0, 1]: the rows of T sum to 1 only up to round-off, which H
        # steps accumulate into a few units in the last place.
        clip = clip_probability
        return ClosedLoop(
            value=clip(tot["value"]),
            p_accept=clip(tot["p_accept"]),
            accepted_return=tot["acc_ret"],
            p_goal=clip(tot["goal"]),
            p_lava=clip(tot["lava"]),
            p_truncated=clip(float(d.sum())),
            expected_return=tot["ret"],
            expected_steps=tot["steps"],
            horizon=H,
        )

    def through(self, state_map: np.ndarray) -> ProductPolicy:
        """The same controller acting on another model whose state ``i`` it reads as its own
        state ``state_map[i]``: tables ``next_q[:, state_map]`` and ``act[:, state_map, :]``.

        Uses: a controller synthesised on a learned model with extra states (the unknown sink of
        :mod:`envs.learned`) cut to the system's states, ``through(np.arange(S))``; and the closed
        loop of a system with a state estimator, whose joint state ``(s, m)`` the controller reads
        as the model state ``m`` (``lfd.models``). The PDFA tracking in ``next_q`` was compiled
        from the labels of the controller's own states, so the result is exact on a model whose
        state ``i`` has the label of ``state_map[i]``.
        """
        m = np.asarray(state_map, dtype=np.int64)
        S = self.next_q.shape[1]
        if m.ndim != 1 or (len(m) and (m.min() < 0 or m.max() >= S)):
            raise ValueError(f"state_map must be a 1-d array of this controller's states [0, {S})")
        return ProductPolicy(
            pdfa=self.pdfa,
            next_q=self.next_q[:, m],
            act_table=self.act_table[:, m, :],
            objective=self.objective,
            horizon=self.horizon,
            value=self.value,
            env=self.env,
            name=self.name,
            meta=dict(self.meta),
            manifest=self.manifest,
        )

    # --- serialisation --------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "env": self.env,
            "objective": self.objective.value,
            "horizon": self.horizon,
            "value": self.value,
            "meta": self.meta,
            "pdfa": self.pdfa.to_dict(),
            "next_q": self.next_q.tolist(),
            "act": self.act_table.astype(int).tolist(),
            **({"manifest": self.manifest} if self.manifest is not None else {}),
        }

    def save(self, path: str | Path) -> None:
        write_text_atomic(path, json.dumps(self.to_dict()) + "\n")

    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> ProductPolicy:
        try:
            if d.get("format") != FORMAT_NAME:
                raise ValueError(f"not a product policy (format {d.get('format')!r})")
            if d.get("version") != FORMAT_VERSION:
                raise ValueError(f"unsupported version {d.get('version')!r}")
            pdfa = PDFA.from_dict(d["pdfa"], source=f"{source} (pdfa)")
            nq = np.asarray(d["next_q"], dtype=np.int64)
            act = np.asarray(d["act"], dtype=np.int64)
            if (
                nq.shape[0] != pdfa.n_states + 1
                or act.ndim != 3
                or act.shape[1:] != (nq.shape[1], nq.shape[0])
            ):
                raise ValueError("tables do not fit the PDFA")
            h = d["horizon"]
            if h is not None and (not isinstance(h, int) or isinstance(h, bool) or h < 1):
                raise ValueError(f"'horizon' must be a number of steps >= 1 or null, got {h!r}")
            if not isinstance(d.get("env", ""), str):
                raise ValueError(f"'env' must be an env's name, got {d['env']!r}")
            return cls(
                pdfa,
                nq,
                act,
                Objective(d["objective"]),
                d["horizon"],
                float(d["value"]),
                d.get("env", ""),
                meta=d.get("meta", {}),
                manifest=d.get("manifest"),
            )
        except PDFAError:
            raise
        except (KeyError, TypeError, ValueError) as e:
            raise PDFAError(f"{source}: corrupt product policy ({e})") from None

    @classmethod
    def load(cls, path: str | Path) -> ProductPolicy:
        p = Path(path)
        try:
            d = loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError, a key twice
            raise PDFAError(f"{p}: cannot read a product policy ({e})") from None
        return cls.from_dict(d, source=str(p))


def controller(
    mdp: TabularMDP, pdfa: PDFA, product: ProductMDP, sol: Solution, env: str = ""
) -> ProductPolicy:
    """Compile the synthesized policy into a :class:`ProductPolicy` for ``mdp``."""
    V0 = sol.V[0] if sol.V.ndim == 2 else sol.V
    return compile_controller(mdp, pdfa, product, sol.policy, V0, sol.horizon, sol.value, env=env)


def compile_controller(
    mdp: TabularMDP,
    pdfa: PDFA,
    product: ProductMDP,
    policy: np.ndarray,
    V0: np.ndarray,
    horizon: int | None,
    value: float,
    env: str = "",
) -> ProductPolicy:
    """Compile a product policy into a :class:`ProductPolicy` for ``mdp``.

    Args:
        policy: ``[N + 2]`` (stationary) or ``[H, N + 2]`` int, the action ``pi(x)`` / ``pi(t, x)``.
        V0: ``[N + 2]`` the value at ``t = 0`` that ranks the PDFA states for re-synchronisation.
        horizon, value: recorded in the controller (the step bound and the predicted value).
    """
    S, A, Q = mdp.n_states, mdp.n_actions, pdfa.n_states
    if product.n_mdp_states != S or product.n_pdfa_states != Q:
        raise ValueError("the product was not built from this MDP and PDFA")
    x_of = label_map(mdp, pdfa)  # [S]
    idx = product.index_array  # [S, Q]
    Vsq = np.where(idx >= 0, V0[np.maximum(idx, 0)], -np.inf)  # [S, Q]
    has = (idx >= 0).any(axis=1)
    resync = np.where(has, Vsq.argmax(axis=1), -1)  # [S]
    # Tracking table.
    next_q = np.empty((Q + 1, S), dtype=np.int64)
    next_q[0] = resync
    for q in range(Q):
        ok = (x_of >= 0) & (pdfa.P[q, np.maximum(x_of, 0)] > 0)
        nq = np.where(ok, pdfa.delta[q, np.maximum(x_of, 0)], resync)
        # A tracked state the product never reached (e.g. off the initial support): re-synchronise.
        reached = np.where(nq >= 0, idx[np.arange(S), np.maximum(nq, 0)] >= 0, False)
        next_q[q + 1] = np.where(reached, nq, resync)
    # Lookahead for the lost state: best value over q at each successor.
    best = np.where(has, np.max(np.where(idx >= 0, Vsq, -np.inf), axis=1), 0.0)
    look = (mdp.T @ best).reshape(S, A).argmax(axis=1)
    policy = np.asarray(policy)
    pol = policy if policy.ndim == 2 else policy[None, :]
    if not len(pol):
        raise ValueError("a controller needs at least one step (horizon >= 1)")
    Ht = len(pol)
    act = np.empty((Ht, S, Q + 1), dtype=np.int8)
    act[:, :, 0] = look[None, :]
    safe_idx = np.maximum(idx, 0)
    for t in range(Ht):
        act[t, :, 1:] = np.where(idx >= 0, pol[t][safe_idx], look[:, None])
    return ProductPolicy(
        pdfa=pdfa,
        next_q=next_q,
        act_table=act,
        objective=product.objective,
        horizon=horizon,
        value=float(value),
        env=env,
        meta={"product_states": product.n_states, "product_transitions": product.n_transitions},
    )
