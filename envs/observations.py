"""Observations computed from the tabular state, without MiniGrid's renderer.

Every observation of :class:`~envs.gridworld.SlipperyGridEnv` is a function of the
agent's state ``s = (x, y, dir)`` (the env never changes its grid and the agent never
carries anything). So each observation type is precomputed once per model as a table
``table[s, ...]`` of shape ``[S, ...]``, and a vector env serves ``table[s]`` at
numpy speed. The types (:class:`ObsType`):

=========================  =========================================================
``index``                  int64 ``[S]``: the state index (``Discrete(S)``)
``compact``                float32 ``[S, W + H + 4]``: one-hot x, y, dir
                           (:func:`envs.tabular.compact_features`)
``egocentric``             uint8 ``[S, V, V, 3]``: MiniGrid's partial view
                           ``gen_obs()["image"]``, (object, colour, state) per cell,
                           indexed ``[s, i, j]`` with ``i`` the view column and ``j``
                           the view row (the agent at ``(V // 2, V - 1)``, facing up)
``full``                   uint8 ``[S, W, H, 3]``: the whole grid ``grid.encode()``
                           indexed ``[s, x, y]``, the agent's cell replaced by
                           ``(agent, red, dir)`` as MiniGrid's ``FullyObsWrapper`` does
``egocentric+compact``     float32 ``[S, V*V*3 + W + H + 4]``: the two, each flattened
                           (C order) and concatenated in this order
``full+compact``           float32 ``[S, W*H*3 + W + H + 4]``, likewise
=========================  =========================================================

A flat combination holds MiniGrid's integer codes as float32, unscaled (object ids go
up to 10, colours to 5, door states to 2). ``ObsConfig(flat=True)`` serves a single grid
type the same way, flattened (C order) into float32 ``[V*V*3]`` or ``[W*H*3]``: the input
of a network (a ``Box`` that SB3 does not take for an image, so it never transposes it).
With ``ObsConfig(as_dict=True)`` the table
is instead a dict of the parts, keyed by their type's value (``{"egocentric": [S, V, V,
3], "compact": [S, W + H + 4]}``), for a gymnasium ``Dict`` space. (SB3's
``MultiInputPolicy`` applies NatureCNN to a uint8 image part, whose 8x8 kernel does not
fit a 7x7 view: give it a small CNN of your own as ``features_extractor_class``.)

The egocentric view reproduces ``MiniGridEnv.gen_obs`` (minigrid 3.x): ``gen_obs_grid``
slices the ``V x V`` square ahead of the agent (cells outside the grid are ``Wall()``),
rotates it so the agent faces up, and, when ``see_through_walls`` is ``False``, runs
``Grid.process_vis`` (a cell is visible if a visible neighbour that does not block the
view, ``see_behind()``, propagates to it, scanning rows from the agent outwards); the
agent's own cell is then emptied and ``Grid.encode(vis_mask)`` gives ``(0, 0, 0)``
(unseen) for invisible cells. Here the per-cell codes and ``see_behind`` flags come from
the env's own grid objects (:func:`envs.gridworld.build_grid`, ``Grid.encode``), so
every object a layout places is encoded as MiniGrid encodes it, and the slice, rotation
and occlusion run vectorised over all states at once.

A model that is the union of several layouts (:func:`envs.multilayout.union_mdp`) has the
concatenation of its layouts' tables: ``table[offset_i + s]`` is layout ``i``'s ``table[s]``.
The egocentric view has the same shape on every layout; ``compact`` and ``full`` need
layouts of one size.
"""

from __future__ import annotations

import logging
import weakref
from dataclasses import asdict, dataclass
from enum import Enum
from typing import Any

import gymnasium as gym
import numpy as np
from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX
from minigrid.core.grid import Grid
from minigrid.core.world_object import Wall

from envs.gridworld import SlipperyGridEnv, build_grid
from envs.tabular import DIR_VEC, TabularMDP

log = logging.getLogger(__name__)


class ObservationError(ValueError):
    """An unknown observation type or a configuration that does not fit the env."""


class ObsType(str, Enum):
    """What the agent observes; see the module docstring for shapes and dtypes."""

    INDEX = "index"
    COMPACT = "compact"
    EGOCENTRIC = "egocentric"
    FULL = "full"
    EGOCENTRIC_COMPACT = "egocentric+compact"
    FULL_COMPACT = "full+compact"

    @property
    def parts(self) -> tuple[ObsType, ...]:
        """The base types this one concatenates, in order (itself for a base type)."""
        return tuple(ObsType(p) for p in self.value.split("+"))

    @classmethod
    def parse(cls, value: ObsType | str) -> ObsType:
        """``value`` as an :class:`ObsType`; an unknown name raises :class:`ObservationError`."""
        try:
            return cls(value)
        except ValueError:
            allowed = ", ".join(t.value for t in cls)
            raise ObservationError(f"unknown observation type {value!r}; choose from {allowed}") from None


@dataclass(frozen=True)
class ObsConfig:
    """An observation: its type and how MiniGrid builds the view.

    Attributes:
        type: the :class:`ObsType`.
        as_dict: serve the parts of the type as a dict (keyed by part name) instead of
            one array; a combined type is otherwise flattened into one float32 vector.
        see_through_walls: MiniGrid's flag; ``False`` hides cells behind walls in the
            egocentric view. ``True`` is :class:`~envs.gridworld.SlipperyGridEnv`'s
            default (and MiniGrid's DistShift envs'); MiniGrid's base class defaults to
            ``False``.
        view_size: MiniGrid's ``agent_view_size`` ``V`` (odd, at least 3).
        flat: serve every type as one flat float32 vector (C order; see the module
            docstring), a network's input; a combined type is flat anyway.
    """

    type: ObsType = ObsType.COMPACT
    as_dict: bool = False
    see_through_walls: bool = True
    view_size: int = 7
    flat: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "type", ObsType.parse(self.type))
        if isinstance(self.view_size, bool) or not isinstance(self.view_size, int | np.integer):
            raise ObservationError(f"view_size must be an odd int >= 3, got {self.view_size!r}")
        if self.view_size < 3 or self.view_size % 2 == 0:
            raise ObservationError(
                f"view_size must be an odd int >= 3 (as MiniGrid asserts), got {self.view_size}"
            )
        object.__setattr__(self, "view_size", int(self.view_size))
        object.__setattr__(self, "as_dict", bool(self.as_dict))
        object.__setattr__(self, "see_through_walls", bool(self.see_through_walls))
        object.__setattr__(self, "flat", bool(self.flat))
        if self.flat and self.as_dict:
            raise ObservationError("an observation is flat or a dict of parts, not both")
        if self.flat and ObsType.INDEX in self.type.parts:
            raise ObservationError("the state index is a Discrete observation; it has no flat form")

    @classmethod
    def of(cls, obs: ObsConfig | ObsType | str) -> ObsConfig:
        """An :class:`ObsConfig` from itself, an :class:`ObsType` or its name (other fields default)."""
        return obs if isinstance(obs, ObsConfig) else cls(type=ObsType.parse(obs))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (``type`` as its name), e.g. for a policy manifest."""
        return {**asdict(self), "type": self.type.value}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ObsConfig:
        unknown = set(d) - {"type", "as_dict", "see_through_walls", "view_size", "flat"}
        if unknown:
            raise ObservationError(f"unknown observation config field(s) {sorted(unknown)}")
        return cls(**d)


Source = TabularMDP | gym.Env


def _resolve(source: Source, obs: ObsConfig | ObsType | str) -> tuple[TabularMDP, ObsConfig]:
    """The model and the config; for an env, the view settings are the env's own."""
    if isinstance(source, TabularMDP):
        return source, ObsConfig.of(obs)
    env = source.unwrapped if isinstance(source, gym.Env) else None
    if not isinstance(env, SlipperyGridEnv):
        raise ObservationError(f"expected a TabularMDP or a SlipperyGridEnv, got {type(source).__name__}")
    from_env = {"see_through_walls": bool(env.see_through_walls), "view_size": int(env.agent_view_size)}
    if isinstance(obs, ObsConfig):
        clash = {k: (getattr(obs, k), v) for k, v in from_env.items() if getattr(obs, k) != v}
        if clash:
            detail = ", ".join(f"{k}={a} but the env has {b}" for k, (a, b) in clash.items())
            raise ObservationError(f"observation config does not fit the env: {detail}")
        return env.mdp, obs
    return env.mdp, ObsConfig(type=ObsType.parse(obs), **from_env)


def observation_space(source: Source, obs: ObsConfig | ObsType | str = ObsType.COMPACT) -> gym.Space:
    """The gymnasium space of one observation (not batched)."""
    mdp, cfg = _resolve(source, obs)
    spaces = {p.value: _part_space(mdp, cfg, p) for p in cfg.type.parts}
    if cfg.as_dict:
        return gym.spaces.Dict(spaces)
    if len(spaces) == 1 and not cfg.flat:
        return next(iter(spaces.values()))
    dim = sum(int(np.prod(s.shape)) for s in spaces.values())
    high = 1.0 if cfg.type is ObsType.COMPACT else 255.0
    return gym.spaces.Box(0.0, high, shape=(dim,), dtype=np.float32)


def _grid_size(mdp: TabularMDP, part: ObsType) -> tuple[int, int]:
    """``(W, H)`` of the model, or of every layout of a union (which must then share it)."""
    if mdp.has_grid:
        return mdp.width, mdp.height
    from envs.multilayout import union_parts

    parts = union_parts(mdp)
    if parts is None:
        raise ObservationError(f"model {mdp.name!r} has no grid; the {part.value} observation needs one")
    sizes = {(m.width, m.height) for m in parts}
    if len(sizes) > 1:
        shown = ", ".join(f"{w}x{h}" for w, h in sorted(sizes))
        raise ObservationError(
            f"the {part.value} observation has the grid's size, and the layouts of {mdp.name} have "
            f"several ({shown}); the egocentric view has one shape on any layout"
        )
    return next(iter(sizes))


def _part_space(mdp: TabularMDP, cfg: ObsConfig, part: ObsType) -> gym.Space:
    if part is ObsType.INDEX:
        return gym.spaces.Discrete(mdp.n_states)
    if part is ObsType.EGOCENTRIC:
        return gym.spaces.Box(0, 255, shape=(cfg.view_size, cfg.view_size, 3), dtype=np.uint8)
    w, h = _grid_size(mdp, part)
    if part is ObsType.COMPACT:
        return gym.spaces.Box(0.0, 1.0, shape=(w + h + 4,), dtype=np.float32)
    return gym.spaces.Box(0, 255, shape=(w, h, 3), dtype=np.uint8)


# Tables cached per model (a frozen dataclass compared by identity) and config.
_CACHE: weakref.WeakKeyDictionary[TabularMDP, dict[ObsConfig, Any]] = weakref.WeakKeyDictionary()


def observation_table(
    source: Source, obs: ObsConfig | ObsType | str = ObsType.COMPACT
) -> np.ndarray | dict[str, np.ndarray]:
    """The observation of every state: ``table[s]`` is what the env shows in state ``s``.

    Args:
        source: a :class:`TabularMDP` compiled from a layout, or a
            :class:`~envs.gridworld.SlipperyGridEnv` (possibly wrapped), whose
            ``see_through_walls`` and ``agent_view_size`` are then used.
        obs: the observation (an :class:`ObsConfig`, an :class:`ObsType` or its name).

    Returns:
        An array ``[S, ...]`` (see the module docstring), or with ``as_dict`` a dict of
        such arrays; read-only, computed once per model and config.

    Raises:
        ObservationError: an unknown type, a config that contradicts the env, or a
            model without its layout.
    """
    mdp, cfg = _resolve(source, obs)
    per_model = _CACHE.setdefault(mdp, {})
    if cfg not in per_model:
        parts = {p: _part_table(mdp, cfg, p) for p in cfg.type.parts}
        per_model[cfg] = _readonly(assemble(parts, cfg, batch_dims=1))
        log.debug("observation table %s for %s", cfg, mdp.name)
    return per_model[cfg]


def assemble(
    parts: dict[ObsType, np.ndarray], cfg: ObsConfig, batch_dims: int = 0
) -> np.ndarray | dict[str, np.ndarray]:
    """Combine per-part observations (each with ``batch_dims`` leading axes) as ``cfg`` says:
    a dict keyed by part name, the single part itself, or a flat float32 concatenation."""
    if cfg.as_dict:
        return {p.value: a for p, a in parts.items()}
    if len(parts) == 1 and not cfg.flat:
        return next(iter(parts.values()))
    flat = [
        np.asarray(a).reshape(np.shape(a)[:batch_dims] + (-1,)).astype(np.float32) for a in parts.values()
    ]
    return np.concatenate(flat, axis=-1)


def _readonly(table):
    for a in table.values() if isinstance(table, dict) else (table,):
        a.setflags(write=False)
    return table


def _part_table(mdp: TabularMDP, cfg: ObsConfig, part: ObsType) -> np.ndarray:
    if part is ObsType.INDEX:
        return np.arange(mdp.n_states, dtype=np.int64)
    if not mdp.has_grid:
        from envs.multilayout import union_parts

        layouts = union_parts(mdp)
        if layouts is not None:
            if part is not ObsType.EGOCENTRIC:
                _grid_size(mdp, part)  # the layouts share one size, or an error that says so
            base = ObsConfig(type=part, see_through_walls=cfg.see_through_walls, view_size=cfg.view_size)
            return np.concatenate([np.asarray(observation_table(m, base)) for m in layouts])
    if part is ObsType.COMPACT:
        return np.array(mdp.features, dtype=np.float32)
    if mdp.layout is None:
        raise ObservationError(f"model {mdp.name!r} has no layout; grid observations need one")
    grid = build_grid(mdp.layout)
    if part is ObsType.EGOCENTRIC:
        return egocentric_views(grid, mdp.states, cfg.view_size, cfg.see_through_walls)
    return full_views(grid, mdp.states)


def _cell_tables(grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """``codes[x, y]`` = ``grid.encode()`` (uint8 ``[W, H, 3]``) and ``see[x, y]``: whether
    the cell lets the view pass (empty, or ``obj.see_behind()``)."""
    codes = grid.encode()
    see = np.array(
        [
            [(c := grid.get(x, y)) is None or c.see_behind() for y in range(grid.height)]
            for x in range(grid.width)
        ],
        dtype=bool,
    )
    return codes, see


def egocentric_views(
    grid: Grid, states: np.ndarray, view_size: int = 7, see_through_walls: bool = True
) -> np.ndarray:
    """MiniGrid's ``gen_obs()["image"]`` for every state (agent carrying nothing).

    Args:
        grid: the env's grid (:func:`envs.gridworld.build_grid`).
        states: ``[S, 3]`` int, ``(x, y, dir)`` per state (``TabularMDP.states``).
        view_size: ``V``, MiniGrid's ``agent_view_size``.
        see_through_walls: MiniGrid's flag; ``False`` applies ``Grid.process_vis``.

    Returns:
        uint8 ``[S, V, V, 3]``, ``[s, i, j]`` the view cell in column ``i``, row ``j``.
    """
    V, h = int(view_size), int(view_size) // 2
    codes, see = _cell_tables(grid)
    # Cells outside the grid are Wall(), as Grid.slice fills them.
    pad = V
    outside = Wall()
    codes_p = np.empty((grid.width + 2 * pad, grid.height + 2 * pad, 3), dtype=np.uint8)
    codes_p[...] = np.asarray(outside.encode(), dtype=np.uint8)
    codes_p[pad:-pad, pad:-pad] = codes
    see_p = np.full(codes_p.shape[:2], outside.see_behind(), dtype=bool)
    see_p[pad:-pad, pad:-pad] = see

    # After slicing and rotating, view cell (i, j) lies f = V-1-j cells ahead of the agent
    # and l = i - V//2 cells to its right (right = the next direction clockwise).
    x, y, d = (np.asarray(states)[:, k].astype(np.int64) for k in range(3))
    fwd, right = DIR_VEC[d], DIR_VEC[(d + 1) % 4]
    f = (V - 1 - np.arange(V))[None, None, :]
    lat = (np.arange(V) - h)[None, :, None]
    wx = x[:, None, None] + f * fwd[:, 0, None, None] + lat * right[:, 0, None, None] + pad
    wy = y[:, None, None] + f * fwd[:, 1, None, None] + lat * right[:, 1, None, None] + pad
    view = codes_p[wx, wy]  # [S, V, V, 3]
    n = len(x)
    if see_through_walls:
        mask = np.ones((n, V, V), dtype=bool)
    else:
        mask = _process_vis(see_p[wx, wy], agent=(h, V - 1))
    view = np.where(mask[..., None], view, np.uint8(0))
    # The agent's own cell shows what it carries: nothing, i.e. empty.
    view[:, h, V - 1] = (OBJECT_TO_IDX["empty"], 0, 0)
    return np.ascontiguousarray(view, dtype=np.uint8)


def _process_vis(see: np.ndarray, agent: tuple[int, int]) -> np.ndarray:
    """``Grid.process_vis`` for a batch of views: ``see[n, i, j]`` -> visibility ``[n, i, j]``.

    The same scan as MiniGrid's (rows from the agent's outwards; in each row a pass
    left to right, then right to left), each step applied to all views at once.
    """
    n, W, H = see.shape
    mask = np.zeros((n, W, H), dtype=bool)
    mask[:, agent[0], agent[1]] = True
    for j in reversed(range(H)):
        for i in range(W - 1):
            m = mask[:, i, j] & see[:, i, j]
            mask[:, i + 1, j] |= m
            if j > 0:
                mask[:, i + 1, j - 1] |= m
                mask[:, i, j - 1] |= m
        for i in reversed(range(1, W)):
            m = mask[:, i, j] & see[:, i, j]
            mask[:, i - 1, j] |= m
            if j > 0:
                mask[:, i - 1, j - 1] |= m
                mask[:, i, j - 1] |= m
    return mask


def full_views(grid: Grid, states: np.ndarray) -> np.ndarray:
    """MiniGrid's ``FullyObsWrapper`` image for every state: uint8 ``[S, W, H, 3]``,
    ``grid.encode()`` with the agent's cell set to ``(agent, red, dir)``."""
    st = np.asarray(states)
    codes = grid.encode()
    out = np.repeat(codes[None], len(st), axis=0)
    out[np.arange(len(st)), st[:, 0], st[:, 1]] = np.stack(
        [
            np.full(len(st), OBJECT_TO_IDX["agent"]),
            np.full(len(st), COLOR_TO_IDX["red"]),
            st[:, 2],
        ],
        axis=1,
    )
    return out
