"""Pictures from MiniGrid's ``rgb_array`` rendering: a layout, and an episode as a GIF."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from automata.atomic import atomic_path
from envs import EnvSpec
from lfd.rollout import Episode, run_episode


def render_layout_png(env: str | EnvSpec | list[str | EnvSpec], out: str | Path) -> Path:
    """The layout at its start, as MiniGrid draws it; several layouts side by side, each captioned
    with its name (layouts of different heights are aligned at the top)."""
    import imageio.v3 as iio

    import envs

    many = isinstance(env, list)
    frames = []
    for e in env if many else [env]:
        genv = envs.make_env(e, render_mode="rgb_array", highlight=False)
        genv.reset(seed=0)
        f = genv.render()
        genv.close()
        frames.append(caption(f, EnvSpec.resolve(e).name) if many else f)
    if many:
        h = max(f.shape[0] for f in frames)
        gap = np.full((h, 16, 3), 255, np.uint8)
        padded = [np.pad(f, ((0, h - f.shape[0]), (0, 0), (0, 0)), constant_values=255) for f in frames]
        frame = np.concatenate([x for f in padded for x in (f, gap)][:-1], axis=1)
    else:
        frame = frames[0]
    with atomic_path(out, suffix=".png") as tmp:
        iio.imwrite(tmp, frame, extension=".png")
    return Path(out)


def caption(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with a strip of text above it."""
    from PIL import Image, ImageDraw

    h, w = frame.shape[:2]
    img = Image.new("RGB", (w, h + 22), (255, 255, 255))
    img.paste(Image.fromarray(frame), (0, 22))
    ImageDraw.Draw(img).text((4, 5), text, fill=(0, 0, 0))
    return np.asarray(img)


def render_gif(policy, env: str | EnvSpec, out: str | Path, seed: int = 0, fps: int = 6) -> Path:
    """One episode of ``policy`` in the MiniGrid env ``env`` as an animated GIF, each frame
    captioned with the policy, the layout, the step and, at the end, the outcome."""
    import imageio.v3 as iio

    import envs
    from lfd.rollout import policy_env

    spec = EnvSpec.resolve(env)
    # MiniGrid draws 32 pixels a cell; a large layout is drawn smaller (frames are held in memory)
    tile = max(4, min(32, 640 // max(spec.layout.width, spec.layout.height)))
    genv = policy_env(policy, envs.make_env(spec, render_mode="rgb_array", highlight=False, tile_size=tile))
    name = getattr(policy, "name", "policy")
    frames: list[np.ndarray] = []

    def grab(ep: Episode, done: bool) -> None:
        t = len(ep.actions)
        end = f" - {ep.outcome}" if done else ""
        frames.append(caption(genv.render(), f"{name} on {spec.short_name}   step {t}{end}"))

    run_episode(genv, policy, seed, on_step=grab)
    frames += [frames[-1]] * fps  # hold the last frame for a second
    with atomic_path(out, suffix=".gif") as tmp:
        iio.imwrite(tmp, frames, extension=".gif", duration=int(1000 / fps), loop=0)
    return Path(out)
