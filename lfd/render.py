"""Pictures from MiniGrid's ``rgb_array`` rendering."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import imageio.v3 as iio

from lfd.io import atomic_path


def render_layout_png(env_id: str, out: str | Path) -> None:
    import envs  # noqa: F401  (registers the ids)

    env = gym.make(env_id, render_mode="rgb_array", highlight=False)
    env.reset(seed=0)
    frame = env.render()
    env.close()
    with atomic_path(out) as tmp:
        iio.imwrite(tmp, frame, extension=".png")
