"""The input layer of a network over MiniGrid's symbolic views: each cell's codes one-hot.

A flat view (:class:`envs.ObsConfig` with ``flat=True``) holds, per cell, MiniGrid's three
integer codes (object ``0..10``, colour ``0..5``, state ``0..3``; :mod:`minigrid.core.constants`),
then, for ``egocentric+compact`` / ``full+compact``, the one-hot position. Fed to an MLP as raw
numbers, "lava" (9) sits between "goal" (8) and "agent" (10), so the network must carve thresholds
out of one input per cell. :class:`OneHotCells` gives it one input per (cell, code value) instead:
``[B, n_cells * 3]`` codes become ``[B, n_cells * (11 + 6 + 4)]`` indicators (a code out of range
sets none), and the rest of the vector (the compact part) is passed on unchanged. This module
imports torch; it is loaded by the learners that train such a network, and by SB3 when it loads one.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

#: MiniGrid's code ranges: object types, colours, states (door states and the agent's direction).
CODE_SIZES = (11, 6, 4)


class OneHotCells(BaseFeaturesExtractor):
    """SB3 features extractor: ``obs [B, D]`` -> ``[B, n_cells * 21 + (D - 3 n_cells)]`` float32.

    Args:
        observation_space: the flat ``Box`` of ``D`` values.
        n_cells: how many cells the view part holds (``V * V``, or ``W * H``); its ``3 n_cells``
            codes come first in the vector (C order: cell-major, code-minor).
    """

    def __init__(self, observation_space: gym.spaces.Box, n_cells: int) -> None:
        dim = int(observation_space.shape[0])
        if not 0 < 3 * n_cells <= dim:
            raise ValueError(f"{n_cells} cells need {3 * n_cells} codes; the observation has {dim} values")
        self.n_cells, self.rest = int(n_cells), dim - 3 * int(n_cells)
        super().__init__(observation_space, features_dim=self.n_cells * sum(CODE_SIZES) + self.rest)
        self.register_buffer("_values", torch.cat([torch.arange(k, dtype=torch.float32) for k in CODE_SIZES]))
        self.register_buffer(
            "_channel", torch.cat([torch.full((k,), c, dtype=torch.long) for c, k in enumerate(CODE_SIZES)])
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        cells = obs[:, : 3 * self.n_cells].reshape(-1, self.n_cells, 3)
        codes = cells[:, :, self._channel]  # [B, n_cells, 21]: the code each indicator compares with
        onehot = (codes == self._values).to(obs.dtype).reshape(len(obs), -1)
        return torch.cat([onehot, obs[:, 3 * self.n_cells :]], dim=1)


def view_net_kwargs(obs: str, mdp) -> dict:
    """``policy_kwargs`` for SB3 (``features_extractor_class`` and its kwargs) of a network over
    ``obs`` (a view kind's name) on ``mdp`` (a layout or a union of layouts of one size for
    ``full``); empty for ``compact``."""
    if obs == "compact":
        return {}
    import numpy as np

    import envs

    first = obs.split("+")[0]
    shape = np.asarray(envs.observation_table(mdp, first)).shape[1:]  # [V, V, 3] or [W, H, 3]
    return {
        "features_extractor_class": OneHotCells,
        "features_extractor_kwargs": {"n_cells": int(shape[0] * shape[1])},
    }
