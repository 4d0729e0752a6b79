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


def render_gif(policy, env: str, out: str | Path, seed: int = 0, fps: int = 6) -> Path:
    """One episode of ``policy`` in the MiniGrid env ``env`` as an animated GIF."""
    import envs
    from envs import CompactObsWrapper

    genv = CompactObsWrapper(envs.make_env(env, render_mode="rgb_array", highlight=False))
    obs, info = genv.reset(seed=seed)
    policy.reset(seed)
    frames = [genv.render()]
    t, done = 0, False
    while not done:
        obs, _, term, trunc, info = genv.step(policy.act(obs, info, t))
        frames.append(genv.render())
        t, done = t + 1, term or trunc
    frames += [frames[-1]] * fps  # hold the last frame for a second
    with atomic_path(out, suffix=".gif") as tmp:
        iio.imwrite(tmp, frames, extension=".gif", duration=int(1000 / fps), loop=0)
    return Path(out)
