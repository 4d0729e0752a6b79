"""Finite memories driven by labels, appended to the observation.

A :class:`LabelMemory` is a deterministic finite automaton over label names with a feature
vector per state: ``m' = delta[m, x]`` where ``x`` is the index of the label just read among
:attr:`LabelMemory.labels` (any other label reads as one extra symbol, ``x = K``). It follows
the trace convention of :mod:`automata.traces`: the memory of a state ``s_t`` has read the labels
``L(s_0) .. L(s_t)``, the start cell's label first, so the first memory is
``delta[initial, L(s_0)]``. Being deterministic and finite, it keeps exact evaluation exact: a
policy on ``(s, m)`` run on a :class:`~envs.TabularMDP` is a Markov chain over ``(s, m)``.

Two *history features* need no knowledge of any task (:class:`HistoryConfig`,
``none | seen | last-k``):

* ``seen``: the set of labels seen so far, one bit per label (and one for any other label):
  ``M = 2^(K+1)`` states, features ``[K + 1]``.
* ``last-k``: the last ``k`` labels, each one-hot over "nothing yet", the ``K`` labels and
  "other": ``M = (K + 2)^k`` states, features ``[k (K + 2)]``, the most recent label first.

A task automaton is a memory too (:func:`lfd.tasks.task_memory` builds one from a DFA, with
:attr:`LabelMemory.accepting`): the observation then carries the one-hot automaton state.

Where memories are used: :class:`envs.sb3.SB3TabularVecEnv` and :class:`envs.TabularVectorEnv`
(``memory=``) track one memory per copy and serve ``[obs(s), features(m)]``;
:class:`envs.wrappers.MemoryObsWrapper` does the same in the MiniGrid env from
``info["label"]``; :meth:`LabelMemory.table` gives the transition table ``[M, S]`` on a model for
exact evaluation.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from envs.tabular import TabularMDP


class LabelMemoryError(ValueError):
    """A malformed memory or history setting."""


@dataclass(frozen=True, eq=False)
class LabelMemory:
    """A deterministic finite memory over labels (see the module docstring).

    Attributes:
        labels: the ``K`` labels it reads by name; any other label is symbol ``K``.
        delta: ``[M, K + 1]`` int, the next memory after reading each symbol.
        initial: the memory before the first label.
        features: ``[M, F]`` float32, the observation of each memory.
        name: what it is (``seen``, ``last-2``, ``task``...).
        accepting: ``[M]`` bool for a task automaton (where the task is accepted), else None.
    """

    labels: tuple[str, ...]
    delta: np.ndarray
    initial: int
    features: np.ndarray
    name: str = "memory"
    accepting: np.ndarray | None = None

    def __post_init__(self) -> None:
        M, K = len(self.features), len(self.labels)
        if self.delta.shape != (M, K + 1):
            raise LabelMemoryError(f"delta must be [M, K + 1] = [{M}, {K + 1}], got {self.delta.shape}")
        if M and (self.delta.min() < 0 or self.delta.max() >= M):
            raise LabelMemoryError("delta points outside the memory's states")
        if not 0 <= self.initial < M:
            raise LabelMemoryError(f"initial memory {self.initial} is not a state (M={M})")
        if self.features.ndim != 2:
            raise LabelMemoryError(f"features must be [M, F], got {self.features.shape}")
        if self.accepting is not None and self.accepting.shape != (M,):
            raise LabelMemoryError(f"accepting must be [M] = [{M}], got {self.accepting.shape}")
        object.__setattr__(self, "features", np.asarray(self.features, dtype=np.float32))
        for arr in (self.delta, self.features, self.accepting):
            if arr is not None:
                arr.setflags(write=False)

    def __repr__(self) -> str:
        return f"LabelMemory({self.name!r}, {self.n_memory} states over {list(self.labels)}, {self.n_features} features)"

    @property
    def n_memory(self) -> int:
        return len(self.features)

    @property
    def n_features(self) -> int:
        return self.features.shape[1]

    def symbol(self, label: str) -> int:
        """The symbol index of a label (``K`` for a label it does not name)."""
        try:
            return self.labels.index(label)
        except ValueError:
            return len(self.labels)

    def step(self, m: int, label: str) -> int:
        """The memory after reading ``label`` in ``m``."""
        return int(self.delta[m, self.symbol(label)])

    def start(self, label: str) -> int:
        """The memory at the start cell, whose label is ``label``."""
        return self.step(self.initial, label)

    def symbols_of(self, mdp: TabularMDP) -> np.ndarray:
        """``[S]`` the symbol index of every state's label."""
        cols = np.array([self.symbol(lab) for lab in mdp.labels], dtype=np.int64)
        return cols[mdp.label_of]

    def table(self, mdp: TabularMDP) -> np.ndarray:
        """``next_m[m, s']`` of shape ``[M, S]``: the memory after entering ``s'`` from ``m``."""
        return self.delta[:, self.symbols_of(mdp)]

    def reachable(self, mdp: TabularMDP) -> np.ndarray:
        """``[S, M]`` bool: the pairs ``(s, m)`` some run reaches, from any start state under any
        actions (a policy on ``(s, m)`` needs its actions only there)."""
        S, M, A = mdp.n_states, self.n_memory, mdp.n_actions
        nxt = self.table(mdp)
        T = mdp.T.tocoo()
        src, dst = T.row // A, T.col
        keep = ~mdp.terminal[src]
        g = np.unique(src[keep] * S + dst[keep])
        src, dst = g // S, g % S
        order = np.argsort(src, kind="stable")
        src, dst = src[order], dst[order]
        start = np.searchsorted(src, np.arange(S + 1))
        seen = np.zeros((S, M), dtype=bool)
        fs = np.arange(S)
        fm = nxt[self.initial, fs]
        seen[fs, fm] = True
        while len(fs):
            cnt = start[fs + 1] - start[fs]
            pos = np.repeat(start[fs] - np.cumsum(cnt) + cnt, cnt) + np.arange(cnt.sum())
            s2 = dst[pos]
            m2 = nxt[np.repeat(fm, cnt), s2]
            new = np.unique(s2 * M + m2)
            new = new[~seen.ravel()[new]]
            fs, fm = new // M, new % M
            seen[fs, fm] = True
        return seen

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "format": "lfd-label-memory",
            "version": 1,
            "name": self.name,
            "labels": list(self.labels),
            "delta": self.delta.tolist(),
            "initial": int(self.initial),
            "features": self.features.tolist(),
        }
        if self.accepting is not None:
            d["accepting"] = self.accepting.tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any], source: str = "<dict>") -> LabelMemory:
        try:
            if d.get("format") != "lfd-label-memory":
                raise LabelMemoryError(f"not a label memory (format {d.get('format')!r})")
            acc = d.get("accepting")
            return cls(
                tuple(str(x) for x in d["labels"]),
                np.asarray(d["delta"], dtype=np.int64),
                int(d["initial"]),
                np.asarray(d["features"], dtype=np.float32),
                str(d.get("name", "memory")),
                None if acc is None else np.asarray(acc, dtype=bool),
            )
        except LabelMemoryError as e:
            raise LabelMemoryError(f"{source}: {e}") from None
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise LabelMemoryError(f"{source}: corrupt label memory ({type(e).__name__}: {e})") from None


def seen_labels(labels: tuple[str, ...] | list[str]) -> LabelMemory:
    """The set of labels seen so far: bit ``i`` for ``labels[i]``, bit ``K`` for any other."""
    labels = tuple(dict.fromkeys(labels))
    K1 = len(labels) + 1
    M = 1 << K1
    m = np.arange(M)[:, None]
    delta = m | (1 << np.arange(K1))[None, :]
    feats = ((m >> np.arange(K1)[None, :]) & 1).astype(np.float32)
    return LabelMemory(labels, delta.astype(np.int64), 0, feats, "seen")


def last_labels(labels: tuple[str, ...] | list[str], k: int) -> LabelMemory:
    """The last ``k`` labels: slot ``j`` (0 the most recent) one-hot over "nothing yet" (0), the
    labels (1..K) and any other label (K + 1)."""
    if k < 1:
        raise LabelMemoryError(f"last-k needs k >= 1, got {k}")
    labels = tuple(dict.fromkeys(labels))
    B = len(labels) + 2
    M = B**k
    if M > 1 << 16:
        raise LabelMemoryError(f"last-{k} over {len(labels)} labels has {M:,} memory states (at most 65,536)")
    m = np.arange(M)
    # m = sum_j slot_j * B^j; reading symbol x shifts every slot one place and puts x + 1 first.
    delta = (m[:, None] * B + (np.arange(B - 1)[None, :] + 1)) % M
    slots = (m[:, None] // (B ** np.arange(k))[None, :]) % B  # [M, k]
    feats = np.zeros((M, k * B), dtype=np.float32)
    feats[np.repeat(m, k), (np.arange(k) * B)[None, :].repeat(M, 0).ravel() + slots.ravel()] = 1.0
    return LabelMemory(labels, delta.astype(np.int64), 0, feats, f"last-{k}")


class History(str, Enum):
    """A generic history feature (see the module docstring)."""

    none = "none"
    seen = "seen"
    last = "last"


_LAST = re.compile(r"last-(\d+)\Z")


@dataclass(frozen=True)
class HistoryConfig:
    """``none``, ``seen`` or ``last-k`` (``k >= 1``), as a config field writes it."""

    kind: History = History.none
    k: int = 0

    @classmethod
    def parse(cls, value: HistoryConfig | str) -> HistoryConfig:
        if isinstance(value, HistoryConfig):
            return value
        v = str(value).strip()
        if v in (History.none.value, History.seen.value):
            return cls(History(v))
        m = _LAST.match(v)
        if m and int(m.group(1)) >= 1:
            return cls(History.last, int(m.group(1)))
        raise LabelMemoryError(f"history must be none, seen or last-k with k >= 1 (last-2), got {value!r}")

    def __str__(self) -> str:
        return f"last-{self.k}" if self.kind is History.last else self.kind.value

    def memory(self, labels: tuple[str, ...] | list[str]) -> LabelMemory | None:
        """The memory over ``labels`` (None for ``none``)."""
        if self.kind is History.none:
            return None
        return seen_labels(labels) if self.kind is History.seen else last_labels(labels, self.k)


def state_indices(values: Any, n: int, bound: int, what: str) -> np.ndarray:
    """``values`` as ``int64[n]`` with every entry in ``0 .. bound - 1`` (``ValueError`` otherwise):
    an index array of a saved state (:meth:`MemoryTracker.get_state`, a simulator's)."""
    if not (isinstance(values, list) and len(values) == n and all(type(v) is int for v in values)):
        raise ValueError(f"{what}: expected a list of {n} integers")
    a = np.asarray(values, dtype=np.int64)
    if n and (a.min() < 0 or a.max() >= bound):
        raise ValueError(f"{what}: entries must lie in 0..{bound - 1}")
    return a


def state_generator(state: Any) -> np.random.Generator:
    """A numpy generator in the saved ``bit_generator.state`` (``ValueError`` when it is not a
    PCG64 state, the bit generator of ``np.random.default_rng``)."""
    rng = np.random.default_rng()
    try:
        rng.bit_generator.state = state
    except (TypeError, ValueError, KeyError, OverflowError) as e:
        raise ValueError(f"rng: not a PCG64 state ({e})") from None
    return rng


class MemoryTracker:
    """One memory per copy of a vector env: ``m[n]``; :meth:`reset` and :meth:`step` follow the
    copies' states, :meth:`observe` appends the features to a batch of flat observations and
    :meth:`gate` keeps a reward only where the memory accepts."""

    def __init__(
        self,
        memory: LabelMemory,
        mdp: TabularMDP,
        n: int,
        starts: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.memory = memory
        self.next = memory.table(mdp)  # [M, S]
        self.first = self.next[memory.initial]  # [S]
        self.m = np.full(n, memory.initial, dtype=np.int64)
        self.starts = None if starts is None else np.asarray(starts, dtype=np.int64)
        if self.starts is not None and (
            not len(self.starts) or self.starts.min() < 0 or self.starts.max() >= memory.n_memory
        ):
            raise LabelMemoryError(f"memory start states must be states of the memory, got {starts}")
        self.rng = rng if rng is not None else np.random.default_rng(0)

    def reset(self, s: np.ndarray, mask: np.ndarray | None = None) -> None:
        """The memories of copies (``mask``; all by default) starting in states ``s``: the start
        cell's label read from the initial memory or, with ``starts``, from a memory state drawn
        uniformly among them."""
        idx = np.arange(len(self.m)) if mask is None else np.flatnonzero(mask)
        if self.starts is None:
            self.m[idx] = self.first[s[idx]]
        else:
            m0 = self.starts[self.rng.integers(len(self.starts), size=len(idx))]
            self.m[idx] = self.next[m0, s[idx]]

    def get_state(self) -> dict:
        """The copies' memories ``m[n]`` and the generator's state, JSON-able (a resumed run)."""
        return {"m": self.m.tolist(), "rng": self.rng.bit_generator.state}

    def state_setter(self, state: dict) -> Callable[[], None]:
        """Check :meth:`get_state`'s dict against this tracker (``ValueError`` when it does not
        fit) and return the function that puts it in place."""
        if not isinstance(state, dict) or set(state) != {"m", "rng"}:
            raise ValueError(f"a memory state has the keys m and rng, got {state!r:.80}")
        m = state_indices(state["m"], len(self.m), self.memory.n_memory, "m")
        rng = state_generator(state["rng"])

        def put() -> None:
            self.m, self.rng = m, rng

        return put

    def step(self, s2: np.ndarray) -> np.ndarray:
        self.m = self.next[self.m, s2]
        return self.m

    def observe(self, obs: np.ndarray, m: np.ndarray | None = None) -> np.ndarray:
        f = self.memory.features[self.m if m is None else m]
        return np.concatenate([np.asarray(obs, dtype=np.float32).reshape(len(f), -1), f], axis=1)

    def gate(self, reward: np.ndarray, m: np.ndarray) -> np.ndarray:
        if self.memory.accepting is None:
            raise LabelMemoryError(f"memory {self.memory.name!r} has no accepting states to gate the reward")
        return np.where(self.memory.accepting[m], reward, 0.0).astype(np.float32)
