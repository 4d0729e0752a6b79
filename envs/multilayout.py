"""Several layouts as one tabular model, for training and evaluating on many layouts at once.

The **union** of ``L`` models (:func:`union_mdp`) is the block-diagonal :class:`TabularMDP`
whose states are those of every layout, stacked: state ``offsets[i] + s`` is state ``s`` of
layout ``i``, and no transition crosses from one layout to another. Its initial distribution
is the mixture ``sum_i w_i init_i`` (uniform weights by default), so an episode starts on
layout ``i`` with probability ``w_i`` and stays there. Everything that runs on a model runs on
the union unchanged:

* the numpy simulator and both vector envs (:class:`envs.TabularVectorEnv`,
  :class:`envs.SB3TabularVecEnv`): each copy draws a layout at every reset, a multi-layout env;
* observations (:func:`envs.observation_table`): the concatenation of the layouts' tables, so
  ``table[offsets[i] + s]`` is layout ``i``'s observation of ``s`` (the egocentric view has one
  shape on any layout; ``compact`` and ``full`` need layouts of one size);
* exact evaluation: the union's expected return is ``sum_i w_i`` times each layout's, and its
  P(success) the weighted mean of the layouts' (the blocks never interact).

The union has no grid of its own (``states`` of shape ``[S, 0]``); :func:`union_parts` gives its
layouts back. Labels are the union of the layouts' alphabets, in order of first appearance.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from envs.tabular import ModelError, TabularMDP

# union model -> its layouts' models and offsets (the union is compared by identity)
_PARTS: weakref.WeakKeyDictionary[TabularMDP, tuple[tuple[TabularMDP, ...], np.ndarray]] = (
    weakref.WeakKeyDictionary()
)


def union_mdp(mdps: Sequence[TabularMDP], weights: Sequence[float] | None = None, name: str | None = None):
    """The block-diagonal union of ``mdps`` (see the module docstring).

    Args:
        mdps: the layouts' models; they must share the horizon, the number of actions and the
            reward decay.
        weights: ``[L]`` probabilities of starting on each layout (default uniform).
        name: the union's name (default ``union of L layouts (first, ...)``).

    Returns:
        A :class:`TabularMDP` of ``sum_i S_i`` states; :func:`union_parts` gives ``mdps`` back.

    Raises:
        ModelError: no models, models that differ in horizon, actions or reward decay, or bad
            weights.
    """
    mdps = tuple(mdps)
    if not mdps:
        raise ModelError("a union needs at least one layout")
    first = mdps[0]
    for m in mdps[1:]:
        for attr in ("horizon", "n_actions", "reward_decay"):
            if getattr(m, attr) != getattr(first, attr):
                raise ModelError(
                    f"layouts of a union share {attr}: {first.name} has {getattr(first, attr)}, "
                    f"{m.name} has {getattr(m, attr)}"
                )
    L = len(mdps)
    w = np.full(L, 1.0 / L) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (L,) or (w < 0).any() or not np.isclose(w.sum(), 1.0):
        raise ModelError(f"weights must be {L} probabilities that sum to 1")
    labels: list[str] = []
    for m in mdps:
        labels += [x for x in m.labels if x not in labels]
    sizes = np.array([m.n_states for m in mdps])
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    label_of = np.concatenate([np.array([labels.index(x) for x in m.labels])[m.label_of] for m in mdps])
    T = sp.block_diag([m.T for m in mdps], format="csr")
    # block_diag stacks rows [S_i * A, S_i]: row offsets[i] * A + s * A + a is (s, a) of layout i.
    union = TabularMDP(
        states=np.zeros((int(offsets[-1]), 0), dtype=np.int64),
        T=T,
        R=np.concatenate([m.R for m in mdps]),
        labels=tuple(labels),
        label_of=label_of.astype(np.int64),
        init=np.concatenate([wi * m.init for wi, m in zip(w, mdps)]),
        horizon=first.horizon,
        terminal=np.concatenate([m.terminal for m in mdps]),
        n_actions=first.n_actions,
        reward_decay=first.reward_decay,
        name=name or f"union of {L} layouts ({first.name}{', ...' if L > 1 else ''})",
    )
    offsets.setflags(write=False)
    _PARTS[union] = (mdps, offsets)
    return union


def union_parts(mdp: TabularMDP) -> tuple[TabularMDP, ...] | None:
    """The layouts' models of a union made by :func:`union_mdp`, or None for any other model."""
    got = _PARTS.get(mdp)
    return None if got is None else got[0]


def union_offsets(mdp: TabularMDP) -> np.ndarray:
    """``[L + 1]``: layout ``i``'s states are ``offsets[i] .. offsets[i + 1] - 1`` of the union."""
    got = _PARTS.get(mdp)
    if got is None:
        raise ModelError(f"{mdp.name} is not a union of layouts")
    return got[1]


def layout_values(mdp: TabularMDP, per_state: np.ndarray) -> np.ndarray:
    """``[L]``: a per-state array of the union (``[S]``) summed over each layout's states, e.g.
    the occupancy of a state distribution per layout."""
    off = union_offsets(mdp)
    return np.add.reduceat(np.asarray(per_state, dtype=float), off[:-1])
