"""Expert demonstrations: recording, the three file formats, and loading.

A demonstrations directory holds:

* ``trajectories/``: imitation's trajectory format (a HuggingFace dataset, read
  with ``imitation.data.serialize.load``). ``obs`` are the compact observations
  ``[T+1, W+H+4]``, ``acts`` ``[T]``, ``rews`` ``[T]``, and ``infos[t]`` holds
  the ``state`` index and ``label`` reached at step ``t+1`` (and, for demonstrations
  on several layouts, the ``layout``'s name).
* ``traces.jsonl`` and ``traces.abbadingo``: the label traces, following the
  convention of :mod:`automata.traces` (the start cell's label first, the label
  of the last cell reached last).
* ``meta.json``: the env (:meth:`envs.EnvSpec.to_dict`: the map itself, its hash
  and the dynamics, so the directory names its env wherever it is read from),
  the number of demonstrations, seed, policy, ``starts`` where some demonstrations
  start at random (:class:`Starts`), and the ``states`` / ``labels`` of every
  trajectory (for MCE-IRL and for checks; ``states[i][0]`` is where it started).

The whole directory is written into a temporary folder and renamed into place.

**Demonstrations on several layouts** (:func:`record_layout_demos`; ``lfd demos record oracle
--env generated:train:0-99``) are one directory too: ``meta.json`` then also holds ``layouts``
(every layout's :meth:`envs.EnvSpec.to_dict`, so each trajectory's layout is named by its map and
dynamics) and ``layout_of`` (``[n]``, the index into ``layouts`` of every trajectory). A
trajectory's states are those of its own layout's model, and ``env`` is the first layout (the one
a learner is evaluated on unless told otherwise, :meth:`Demos.with_env`). The trace files hold
every trajectory's trace, in order, so that ALERGIA learns one specification from all of them.

**Failures** (:func:`record_failures`): episodes of a noisy version of a policy
(:class:`NoisyPolicy`: a uniformly random action with probability ``epsilon`` at each step) or of
a random policy (``epsilon = 1``) that did not reach the goal (lava, or the time limit), kept
until ``n`` are recorded. :meth:`Demos.concat` puts them beside the demonstrations in the same
folder and files; :attr:`Demos.accepted` labels them rejected (their last state is not the goal),
so the trace files carry them as rejected traces. ``meta["failure_episodes"]`` lists their indices
(kept through :meth:`Demos.concat`, :meth:`Demos.subset` and the saved folder), and
:meth:`Demos.without_failures` drops them: :meth:`lfd.learners.base.Learner.train` gives a learner
the demonstrations without them unless it learns from failures (``learns_from_failures``, the
synthesis learners), so that an imitation learner never imitates a recorded failure.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import envs
from automata import TraceFormat, write_traces
from automata.atomic import DIR_MODE, write_json_atomic
from automata.jsonfile import loads
from envs import EnvSpec, LayoutError
from lfd.rollout import policy_env, run_episode

META, TRAJ_DIR, JSONL, ABBADINGO = "meta.json", "trajectories", "traces.jsonl", "traces.abbadingo"


class DemosError(ValueError):
    """A missing, empty, corrupt or mismatched demonstrations directory."""


@dataclass
class Demos:
    """``n`` recorded episodes on ``env``. ``states[i]`` ``[T_i+1]``, ``actions[i]`` ``[T_i]``,
    ``rewards[i]`` ``[T_i]``, ``labels[i]`` ``T_i + 1`` label names.

    On several layouts, ``layouts`` holds them and ``layout_of[i]`` is the index into ``layouts``
    of episode ``i`` (whose states are those of that layout's model); ``env`` is one of them, the
    env a learner is evaluated on. On one layout ``layouts`` is empty (see :attr:`envs`)."""

    env: EnvSpec
    states: list[np.ndarray]
    actions: list[np.ndarray]
    rewards: list[np.ndarray]
    labels: list[list[str]]
    meta: dict = field(default_factory=dict)
    layouts: tuple[EnvSpec, ...] = ()
    layout_of: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        self.layouts = tuple(self.layouts)
        self.layout_of = tuple(int(i) for i in self.layout_of)
        if self.layouts:
            if len(self.layout_of) != len(self.states):
                raise DemosError(
                    f"{len(self.states)} demonstrations but {len(self.layout_of)} layout indices"
                )
            if self.layout_of and (min(self.layout_of) < 0 or max(self.layout_of) >= len(self.layouts)):
                raise DemosError(f"a layout index is outside 0..{len(self.layouts) - 1}")
            shas = [e.sha256 for e in self.layouts]
            if len(set(shas)) != len(shas):
                raise DemosError("a layout is listed twice among the demonstrations' layouts")
            if self.env.sha256 not in shas:
                raise DemosError(f"{self.env.name} is not one of the demonstrations' layouts")
        elif self.layout_of:
            raise DemosError("layout indices without layouts")

    def __len__(self) -> int:
        return len(self.states)

    @property
    def envs(self) -> tuple[EnvSpec, ...]:
        """The layouts the demonstrations were recorded on (``(env,)`` for one)."""
        return self.layouts or (self.env,)

    @property
    def n_layouts(self) -> int:
        return len(self.envs)

    @property
    def layout_index(self) -> np.ndarray:
        """``[n]`` int64: the index into :attr:`envs` of each demonstration's layout."""
        return np.asarray(self.layout_of if self.layouts else [0] * len(self), dtype=np.int64)

    def env_of(self, i: int) -> EnvSpec:
        """The layout demonstration ``i`` was recorded on."""
        return self.envs[int(self.layout_index[i])]

    def _same(self, env, states, actions, rewards, labels, meta, layout_of) -> Demos:
        """Demonstrations on this one's layouts (those ``layout_of`` uses, in order; one layout: none)."""
        if not self.layouts:
            return Demos(env, states, actions, rewards, labels, meta)
        used = sorted(set(layout_of))
        if len(used) == 1:
            only = self.layouts[used[0]]
            return Demos(only, states, actions, rewards, labels, meta)
        where = {j: k for k, j in enumerate(used)}
        layouts = tuple(self.layouts[j] for j in used)
        if env.sha256 not in {e.sha256 for e in layouts}:
            env = layouts[0]
        return Demos(env, states, actions, rewards, labels, meta, layouts, [where[j] for j in layout_of])

    def on_layouts(self, k: int) -> Demos:
        """The demonstrations recorded on the first ``k`` of :attr:`envs` (e.g. 1 of 10 of 100)."""
        if not 1 <= k <= self.n_layouts:
            raise DemosError(f"asked for the demonstrations of {k} layouts, have {self.n_layouts}")
        keep = [i for i, j in enumerate(self.layout_index) if j < k]
        return self._pick(keep)

    def with_env(self, env: str | EnvSpec) -> Demos:
        """The same demonstrations with ``env`` (one of their layouts) as the env to evaluate on."""
        spec = EnvSpec.resolve(env)
        match = [e for e in self.envs if e.sha256 == spec.sha256]
        if not match:
            shown = self.envs[0].name + (f" and {self.n_layouts - 1} more" if self.n_layouts > 1 else "")
            raise DemosError(f"demonstrations recorded on {shown}, not {spec.name}")
        return dataclasses.replace(self, env=match[0])

    @property
    def env_id(self) -> str:
        """The env's name: its id, or the layout's name."""
        return self.env.name

    @property
    def traces(self) -> list[list[str]]:
        return self.labels

    @property
    def accepted(self) -> list[bool]:
        """Whether each demonstration succeeded: it ended in a rewarding terminal state (the goal).
        The others (lava, the time limit) are rejected traces."""
        mdps = [e.mdp() for e in self.envs]
        return [
            bool(m.terminal[s[-1]] and m.R[s[-1]] > 0)
            for s, m in zip(self.states, (mdps[j] for j in self.layout_index))
        ]

    @property
    def accepted_traces(self) -> list[list[str]]:
        return [t for t, ok in zip(self.labels, self.accepted) if ok]

    @property
    def failure_episodes(self) -> list[int]:
        """The indices of the episodes recorded as failures (:func:`record_failures`), increasing."""
        return [int(i) for i in self.meta.get("failure_episodes", [])]

    def without_failures(self) -> Demos:
        """These demonstrations without the episodes recorded as failures (``self`` if none)."""
        drop = set(self.failure_episodes)
        if not drop:
            return self
        return self._pick([i for i in range(len(self)) if i not in drop])

    def _pick(self, keep: list[int]) -> Demos:
        pick = lambda xs: [xs[i] for i in keep]  # noqa: E731
        where = {old: new for new, old in enumerate(keep)}
        meta = dict(self.meta, n=len(keep))
        meta["failure_episodes"] = [where[i] for i in self.failure_episodes if i in where]
        if not meta["failure_episodes"]:
            del meta["failure_episodes"]
        layout_of = [int(self.layout_index[i]) for i in keep]
        return self._same(
            self.env,
            pick(self.states),
            pick(self.actions),
            pick(self.rewards),
            pick(self.labels),
            meta,
            layout_of,
        )

    def only_accepted(self) -> Demos:
        """The demonstrations that reached the goal (all of them if none failed)."""
        keep = [i for i, ok in enumerate(self.accepted) if ok]
        if len(keep) == len(self):
            return self
        return self._pick(keep)

    def concat(self, other: Demos) -> Demos:
        """These episodes followed by ``other``'s, recorded on the same env (e.g. the failures of
        :func:`record_failures`); ``meta`` is this one's, with ``other``'s under ``"appended"``."""
        if [e.sha256 for e in other.envs] != [e.sha256 for e in self.envs] and not (
            other.n_layouts == 1 and self.n_layouts == 1 and other.env.sha256 == self.env.sha256
        ):
            raise DemosError(f"cannot join episodes of {other.env.name} to demonstrations of {self.env.name}")
        meta = dict(self.meta, n=len(self) + len(other))
        skip = ("n", "failure_episodes")
        meta["appended"] = [
            *self.meta.get("appended", []),
            {k: v for k, v in other.meta.items() if k not in skip},
        ]
        failed = self.failure_episodes + [len(self) + i for i in other.failure_episodes]
        if failed:
            meta["failure_episodes"] = failed
        return Demos(
            self.env,
            self.states + other.states,
            self.actions + other.actions,
            self.rewards + other.rewards,
            self.labels + other.labels,
            meta,
            self.layouts,
            self.layout_of + other.layout_of,
        )

    def subset(self, k: int) -> Demos:
        """The first ``k`` demonstrations."""
        if not 1 <= k <= len(self):
            raise DemosError(f"asked for {k} demonstrations, have {len(self)}")
        return self._pick(list(range(k)))

    def padded(self, horizon: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """``(states [H+1], actions [H], rewards [H])`` per trajectory, padded to ``horizon`` steps by
        repeating the absorbing last state with action 0 and reward 0 (longer ones are cut)."""
        out = []
        for s, a, r in zip(self.states, self.actions, self.rewards):
            s, a, r = np.asarray(s), np.asarray(a), np.asarray(r, dtype=np.float32)
            pad = max(horizon - len(a), 0)
            s = np.concatenate([s, np.repeat(s[-1:], pad)])[: horizon + 1]
            a = np.concatenate([a, np.zeros(pad, dtype=a.dtype)])[:horizon]
            r = np.concatenate([r, np.zeros(pad, dtype=np.float32)])[:horizon]
            out.append((s, a, r))
        return out

    def to_imitation(self, mdp=None, fixed_horizon: bool = False, obs="compact", union_states: bool = False):
        """imitation ``TrajectoryWithRew`` list.

        ``obs="compact"`` gives one-hot features ``[T+1, W+H+4]``, ``"index"`` state indices
        ``[T+1]``, and an :class:`envs.ObsConfig` (or :class:`envs.ObsType`) that observation of
        each state, computed on the trajectory's own layout (:func:`envs.observation_table`), e.g.
        the flat egocentric view ``[T+1, 147]``. With ``fixed_horizon=True`` every trajectory is
        padded to ``H`` steps (:meth:`padded`), as imitation needs when the learner runs under
        :class:`envs.FixedHorizonWrapper`. ``mdp`` (one layout's model) may be given only for
        demonstrations of one layout. ``infos[t]["state"]`` is the state in its layout's model,
        or with ``union_states`` in the union of :attr:`envs` (:func:`envs.union_mdp`, in order).
        """
        from imitation.data.types import TrajectoryWithRew

        if mdp is not None and self.n_layouts > 1:
            raise DemosError(f"these demonstrations span {self.n_layouts} layouts; they have no one model")
        mdps = [mdp] if mdp is not None else [e.mdp() for e in self.envs]
        if isinstance(obs, str) and obs == "index" and self.n_layouts > 1 and not union_states:
            raise DemosError("the state indices of several layouts are not one observation")
        plain = isinstance(obs, str) and obs in ("compact", "index")
        tables = [None if plain else np.asarray(envs.observation_table(m, obs)) for m in mdps]
        offsets = np.concatenate([[0], np.cumsum([m.n_states for m in mdps])])
        if fixed_horizon:
            trajs = self.padded(mdps[0].horizon)
        else:
            trajs = [
                (np.asarray(s), np.asarray(a), np.asarray(r, dtype=np.float32))
                for s, a, r in zip(self.states, self.actions, self.rewards)
            ]
        out = []
        for (s, a, r), j in zip(trajs, self.layout_index):
            m, table, off = mdps[j], tables[j], int(offsets[j]) if union_states else 0
            if table is not None:
                o = table[s]
            else:
                o = m.features[s] if obs == "compact" else s + off
            extra = {"layout": self.envs[j].name} if self.n_layouts > 1 else {}
            infos = np.array(
                [{"state": int(x) + off, "label": m.labels[m.label_of[x]], **extra} for x in s[1:]],
                dtype=object,
            )
            out.append(TrajectoryWithRew(obs=o, acts=a, infos=infos, terminal=True, rews=r))
        return out


@dataclass(frozen=True)
class Starts:
    """Where demonstrations start.

    Attributes:
        random_fraction: the fraction of demonstrations that start in a uniformly random
            non-terminal state of the model (cell and heading); the others start at the layout's
            start. They are interleaved deterministically: demonstration ``i`` starts at random
            exactly when ``floor((i + 1) f) > floor(i f)``, so the first ``k`` of them (what
            :meth:`Demos.subset` keeps) hold ``floor(k f)`` random starts, and with ``f < 1`` the
            first one starts at the layout's start. Demonstration ``i``'s random state is drawn
            with ``numpy.random.default_rng([seed, i])``.
    """

    random_fraction: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= float(self.random_fraction) <= 1.0:
            raise DemosError(f"random_fraction must be in [0, 1], got {self.random_fraction}")

    def is_random(self, i: int) -> bool:
        f = float(self.random_fraction)
        return int(np.floor((i + 1) * f + 1e-12)) > int(np.floor(i * f + 1e-12))

    def start_state(self, mdp, seed: int, i: int) -> int | None:
        """Demonstration ``i``'s start state, or None for the layout's start."""
        if not self.is_random(i):
            return None
        live = np.flatnonzero(~mdp.terminal)
        return int(live[np.random.default_rng([seed, i]).integers(len(live))])

    def to_dict(self) -> dict:
        return {"random_fraction": float(self.random_fraction)}


def record_demos(
    policy,
    env: str | EnvSpec,
    n: int = 100,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
    starts: Starts | None = None,
) -> Demos:
    """Roll out ``policy`` (see :mod:`lfd.policies`) for ``n`` episodes in the MiniGrid env, from
    the layout's start or, with ``starts``, some from random states (:class:`Starts`); episode
    ``i`` is seeded ``seed + i``. A policy recorded from random starts must act well from any
    state (the exact optimum of a Markov model does; for a task, :class:`lfd.tasks.TaskOracle`)."""
    spec = EnvSpec.resolve(env)
    genv = policy_env(policy, envs.make_env(spec))
    mdp = genv.unwrapped.mdp
    starts = starts or Starts()
    S, A, R, L = [], [], [], []
    for i in range(n):
        s0 = starts.start_state(mdp, seed, i)
        ep = run_episode(genv, policy, seed + i, options=None if s0 is None else {"start_state": s0})
        S.append(np.array(ep.states, dtype=np.int64))
        A.append(np.array(ep.actions, dtype=np.int64))
        R.append(np.array(ep.rewards, dtype=np.float32))
        L.append(ep.labels)
        if progress is not None:
            progress(i + 1)
    meta = {"n": n, "seed": seed, "policy": getattr(policy, "name", type(policy).__name__)}
    if starts.random_fraction > 0:
        meta["starts"] = starts.to_dict()
    return Demos(spec, S, A, R, L, meta)


def record_layout_demos(
    policy,
    layouts,
    n: int = 10,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
    starts: Starts | None = None,
) -> Demos:
    """``n`` demonstrations on each of several layouts (see the module docstring), layout by
    layout: episode ``i`` on layout ``j`` is seeded ``seed + j * n + i``.

    Args:
        policy: a policy to run on every layout (one whose observation fits each, such as a
            policy over the egocentric view), or a function ``policy(spec) -> Policy`` giving
            each layout's own (the oracle of each, ``lambda sp: oracle_policy(sp.mdp())``).
        layouts: env names (ranges such as ``generated:train:0-99`` expanded,
            :func:`envs.expand_env_names`) or :class:`envs.EnvSpec`; a layout given twice is refused.
        n: demonstrations per layout.
        progress: called with the number of demonstrations recorded so far.
        starts: where they start on each layout (:class:`Starts`; default: the layout's start).

    Raises:
        DemosError: no layouts, or one layout given twice.
    """
    specs = [EnvSpec.resolve(x) for x in _flat(layouts)]
    if not specs:
        raise DemosError("no layouts to record demonstrations on")
    if n < 1:
        raise DemosError(f"asked for {n} demonstrations per layout; give at least 1")
    seen: dict[str, str] = {}
    for sp in specs:
        if sp.sha256 in seen:
            raise DemosError(f"{sp.name} is the same layout as {seen[sp.sha256]}; give each layout once")
        seen[sp.sha256] = sp.name
    S, A, R, L, of = [], [], [], [], []
    name = None
    for j, sp in enumerate(specs):
        pol = policy if hasattr(policy, "act") else policy(sp)
        name = getattr(pol, "name", type(pol).__name__)
        done = j * n
        d = record_demos(
            pol,
            sp,
            n=n,
            seed=seed + j * n,
            progress=None if progress is None else lambda k, done=done: progress(done + k),
            starts=starts,
        )
        S += d.states
        A += d.actions
        R += d.rewards
        L += d.labels
        of += [j] * n
    meta = {"n": n * len(specs), "n_per_layout": n, "seed": seed, "policy": name}
    if starts is not None and starts.random_fraction > 0:
        meta["starts"] = starts.to_dict()
    if len(specs) == 1:
        return Demos(specs[0], S, A, R, L, meta)
    return Demos(specs[0], S, A, R, L, meta, tuple(specs), of)


def _flat(layouts) -> list:
    """``layouts`` with each name's ranges expanded in place (specs kept as they are)."""
    out: list = []
    for x in [layouts] if isinstance(layouts, str | EnvSpec) else list(layouts):
        out += envs.expand_env_names([x]) if isinstance(x, str) else [x]
    return out


#: The default ``epsilon`` of :func:`record_failures`: a random action at 30% of the steps.
FAILURE_EPSILON = 0.3


class NoisyPolicy:
    """``policy`` that takes a uniformly random action with probability ``epsilon`` at each step
    (``epsilon = 1``: a random policy). ``policy`` is asked for its action at every step all the
    same, so a policy that tracks the run (a product policy follows the labels) stays in step.
    The noise is seeded by :meth:`reset` (same seed, same episode)."""

    def __init__(self, policy, n_actions: int, epsilon: float = FAILURE_EPSILON) -> None:
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")
        self.policy, self.n_actions, self.epsilon = policy, int(n_actions), float(epsilon)
        self.name = f"{getattr(policy, 'name', type(policy).__name__)}+epsilon={epsilon:g}"
        self.rng = np.random.default_rng(0)
        self.obs_config = getattr(policy, "obs_config", None)  # it reads what the policy reads

    def reset(self, seed: int | None = None) -> None:
        self.policy.reset(seed)
        self.rng = np.random.default_rng(None if seed is None else [int(seed), 0x5EED])

    def act(self, obs, info, t: int) -> int:
        a = int(self.policy.act(obs, info, t))
        if self.rng.random() < self.epsilon:
            return int(self.rng.integers(self.n_actions))
        return a


def record_failures(
    policy,
    env: str | EnvSpec,
    n: int,
    epsilon: float = FAILURE_EPSILON,
    seed: int = 0,
    max_episodes: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> Demos:
    """``n`` failing episodes (lava, or the time limit) of ``NoisyPolicy(policy, epsilon)`` in the
    MiniGrid env (``policy=None``: a uniformly random policy, whatever ``epsilon``). Episode ``i``
    is seeded ``seed + i`` (give a seed past the demonstrations', such as ``seed + n_demos``, for
    episodes of their own); episodes that reach the goal are dropped, until ``n`` failures are
    kept or ``max_episodes`` (default ``1000 * n``) have run, which raises :class:`DemosError`.
    ``progress(k)`` is called with the number of failures kept so far. Join them to the
    demonstrations with :meth:`Demos.concat`; :attr:`Demos.accepted` labels them rejected."""
    if n < 1:
        raise DemosError(f"asked for {n} failures; give at least 1")
    spec = EnvSpec.resolve(env)
    mdp = spec.mdp()
    if policy is None:
        from lfd.policies import TabularPolicy

        policy, epsilon = (
            TabularPolicy(np.full((mdp.n_states, mdp.n_actions), 1 / mdp.n_actions), name="random"),
            1.0,
        )
    noisy = NoisyPolicy(policy, mdp.n_actions, epsilon)
    genv = policy_env(policy, envs.make_env(spec))
    limit = 1000 * n if max_episodes is None else max_episodes
    S, A, R, L = [], [], [], []
    i = 0
    while len(S) < n:
        if i >= limit:
            raise DemosError(
                f"only {len(S)} of {n} episodes of {noisy.name} on {spec.name} failed in {i} episodes; "
                "raise epsilon (1 is a random policy)"
            )
        ep = run_episode(genv, noisy, seed + i)
        i += 1
        last = ep.states[-1]
        if mdp.terminal[last] and mdp.R[last] > 0:
            continue  # reached the goal
        S.append(np.array(ep.states, dtype=np.int64))
        A.append(np.array(ep.actions, dtype=np.int64))
        R.append(np.array(ep.rewards, dtype=np.float32))
        L.append(ep.labels)
        if progress is not None:
            progress(len(S))
    meta = {"n": n, "seed": seed, "policy": noisy.name, "epsilon": epsilon, "failures": n, "episodes_run": i}
    meta["failure_episodes"] = list(range(n))
    return Demos(spec, S, A, R, L, meta)


DEMO_FILES = (TRAJ_DIR, JSONL, ABBADINGO, META)
PARTIAL = ".partial"


def check_demos_out(out_dir: str | Path) -> Path:
    """Check that ``out_dir`` may receive demonstrations: absent, empty, or an earlier
    demonstrations folder that holds nothing else. Raises :class:`automata.atomic.OutputError`."""
    from automata.atomic import OutputError, check_output_dir

    out = check_output_dir(out_dir, "demonstrations", META)
    if out.is_dir():
        other = sorted(e.name for e in out.iterdir() if e.name not in DEMO_FILES)
        if other:
            raise OutputError(
                f"{out}: holds files besides demonstrations ({', '.join(other[:3])}); not replacing it "
                "(choose another folder or remove them)"
            )
    return out


def save_demos(demos: Demos, out_dir: str | Path) -> Path:
    """Write the three formats and ``meta.json`` (see the module docstring) into a temporary
    folder beside ``out_dir``, then rename it into place.

    ``out_dir`` must be absent, empty, or an earlier demonstrations folder holding nothing
    else (:func:`check_demos_out`); nothing else is ever deleted. Temporary folders that a
    killed run left behind (``.NAME.*.partial``) are removed first.
    """
    import datasets
    from imitation.data import serialize

    datasets.disable_progress_bars()
    out = check_demos_out(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    for stale in out.parent.glob(f".{out.name}.*{PARTIAL}"):
        shutil.rmtree(stale, ignore_errors=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=PARTIAL, dir=out.parent))
    try:
        serialize.save(tmp / TRAJ_DIR, demos.to_imitation())
        # a demonstration that did not reach the goal is a rejected trace (labelled as such)
        write_traces(tmp / JSONL, demos.labels, TraceFormat.jsonl, accepted=demos.accepted)
        write_traces(tmp / ABBADINGO, demos.labels, TraceFormat.abbadingo, accepted=demos.accepted)
        meta = dict(demos.meta, env_id=demos.env_id, env=demos.env.to_dict(), n=len(demos), format_version=2)
        meta["states"] = [s.tolist() for s in demos.states]
        meta["actions"] = [a.tolist() for a in demos.actions]
        meta["rewards"] = [r.tolist() for r in demos.rewards]
        meta["labels"] = demos.labels
        if demos.layouts:
            meta["format_version"] = 3
            meta["layouts"] = [e.to_dict() for e in demos.layouts]
            meta["layout_of"] = list(demos.layout_of)
        write_json_atomic(tmp / META, meta)
        os.chmod(tmp, DIR_MODE)  # mkdtemp made it 0700
        if out.is_dir():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", suffix=PARTIAL, dir=out.parent))
            os.rmdir(old)
            os.replace(out, old)  # an earlier demonstrations folder, or an empty one (checked above)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _indices(values, mp: Path, i: int | None, what: str) -> np.ndarray:
    """A trajectory's states or actions (or ``layout_of``, ``i=None``) as int64; floats (``29.5``)
    and booleans are refused, where ``np.asarray(..., dtype=int64)`` would truncate them."""
    where = f"{mp}: trajectory {i}" if i is not None else str(mp)
    if not isinstance(values, list):
        raise DemosError(f"{where}: expected a list of {what}s, got {type(values).__name__}")
    for t, v in enumerate(values):
        if not isinstance(v, int) or isinstance(v, bool):
            raise DemosError(f"{where}: every {what} must be an integer index, got {v!r} at position {t}")
    return np.asarray(values, dtype=np.int64)


def load_demos(demos_dir: str | Path, env: str | EnvSpec | None = None) -> Demos:
    """Read a demonstrations directory; check it exists, is non-empty and (if given) was
    recorded on ``env`` (the same map and dynamics). Raises :class:`DemosError` otherwise."""
    d = Path(demos_dir)
    if not d.is_dir():
        raise DemosError(f"{d}: no such demonstrations directory")
    mp = d / META
    if not mp.exists():
        raise DemosError(
            f"{d}: not a demonstrations directory (no {META}); record one with `lfd demos record`"
        )
    try:
        meta = loads(mp.read_text(encoding="utf-8"))
        states = [_indices(s, mp, i, "state") for i, s in enumerate(meta.pop("states"))]
        actions = [_indices(a, mp, i, "action") for i, a in enumerate(meta.pop("actions"))]
        rewards = [np.asarray(r, dtype=np.float32) for r in meta.pop("rewards")]
        labels = meta.pop("labels")
        rec = EnvSpec.from_dict(meta.pop("env"), source=str(mp))
        layouts = tuple(
            EnvSpec.from_dict(e, source=f"{mp} (layouts[{i}])") for i, e in enumerate(meta.pop("layouts", []))
        )
        layout_of = _indices(meta.pop("layout_of", []), mp, None, "layout_of entry").tolist()
    except DemosError:
        raise
    except LayoutError as e:
        raise DemosError(str(e)) from None
    except (OSError, KeyError, TypeError, ValueError, RecursionError) as e:  # JSONDecodeError: a ValueError
        raise DemosError(f"{mp}: corrupt ({type(e).__name__}: {e})") from None
    if not states:
        raise DemosError(f"{d}: holds no demonstrations")
    if layouts and (len(layout_of) != len(states) or min(layout_of) < 0 or max(layout_of) >= len(layouts)):
        raise DemosError(f"{mp}: layout_of must give a layout index in 0..{len(layouts) - 1} per trajectory")
    if layouts and rec.sha256 not in {e.sha256 for e in layouts}:
        raise DemosError(f"{mp}: its env is not one of its layouts")
    if not layouts and layout_of:
        raise DemosError(f"{mp}: layout_of without layouts")
    models = [(sp.name, sp.mdp()) for sp in layouts or (rec,)]
    if not len(states) == len(actions) == len(rewards) == len(labels):
        raise DemosError(f"{mp}: states, actions, rewards and labels list different numbers of trajectories")
    for i, (s, a, lab) in enumerate(zip(states, actions, labels)):
        name, mdp = models[layout_of[i] if layouts else 0]
        S, A = mdp.n_states, mdp.n_actions
        if s.ndim != 1 or a.ndim != 1 or len(s) != len(a) + 1 or len(lab) != len(s):
            raise DemosError(f"{mp}: trajectory {i} has inconsistent lengths")
        if len(s) and (s.min() < 0 or s.max() >= S):
            raise DemosError(f"{mp}: trajectory {i} has a state outside 0..{S - 1} ({name} has {S} states)")
        if len(a) and (a.min() < 0 or a.max() >= A):
            raise DemosError(f"{mp}: trajectory {i} has an action outside 0..{A - 1}")
        if list(lab) != (want := mdp.label_names(s)):
            t = next(t for t, (x, y) in enumerate(zip(lab, want)) if x != y)
            raise DemosError(
                f"{mp}: trajectory {i}, step {t}: label {lab[t]!r}, but its state {int(s[t])} is "
                f"labelled {want[t]!r} in {name}"
            )
    try:
        demos = Demos(rec, states, actions, rewards, labels, meta, layouts, layout_of)
    except DemosError as e:
        raise DemosError(f"{mp}: {e}") from None
    if env is not None:
        want = EnvSpec.resolve(env)
        if not layouts and want.sha256 != rec.sha256:
            raise DemosError(f"{d}: recorded on {rec.name}, not {want.name}")
        if layouts:
            try:
                demos = demos.with_env(want)
            except DemosError as e:
                raise DemosError(f"{d}: {e}") from None
    return demos
