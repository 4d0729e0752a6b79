"""Labeled slippery gridworlds: layouts, the MiniGrid env, wrappers, the exact
tabular model (:class:`TabularMDP`) compiled from any layout, and observations
(:class:`ObsType`: compact, egocentric, full and combinations) precomputed per state,
finite memories over labels appended to observations (:class:`LabelMemory`, the history
features of :class:`HistoryConfig`), generated lava layouts (:func:`generate_layouts`,
:func:`layout_family`), unions of several layouts as one model (:func:`union_mdp`, a
multi-layout env), models learned from interaction (:func:`learn_count_model`,
:class:`LearnedModel`, :mod:`envs.learned`), and families of environments with sampled
dynamics (:class:`GridFamily`, :class:`AcrobotFamily`).

Importing this package registers ``SlipperyDistShift1-v0``, ``SlipperyDistShift2-v0``
and ``SlipperyDistShift3-v0`` with gymnasium. It does not import torch or
stable-baselines3: :class:`SB3TabularVecEnv` (in :mod:`envs.sb3`) is loaded on first use.
"""

from typing import Any

from envs.families import AcrobotFamily, AcrobotParams, FamilyError, GridFamily
from envs.generate import (
    GenerationError,
    Split,
    generate_layouts,
    layout_family,
    load_layouts,
    safe_route,
    write_layouts,
)
from envs.gridworld import SlipperyGridEnv, build_grid
from envs.layouts import (
    DISTSHIFT1,
    DISTSHIFT2,
    DISTSHIFT3,
    DISTSHIFT3A,
    LAYOUTS,
    Layout,
    LayoutError,
    get_layout,
    load_layout,
    parse_layout,
)
from envs.learned import (
    Explore,
    ExploreConfig,
    LearnedModel,
    LearnedModelError,
    Prior,
    Support,
    Unknown,
    count_mdp,
    learn_count_model,
    mdp_from_automaton,
    run_exploration,
)
from envs.memory import (
    History,
    HistoryConfig,
    LabelMemory,
    LabelMemoryError,
    MemoryTracker,
    last_labels,
    seen_labels,
)
from envs.multilayout import union_mdp, union_parts
from envs.observations import ObsConfig, ObservationError, ObsType, observation_space, observation_table
from envs.registration import ENV_IDS, env_kwargs, register_envs
from envs.spec import EnvSpec, expand_env_names
from envs.tabular import ACTION_NAMES, ModelError, TabularMDP, compact_features, compile_mdp
from envs.vector import TabularSimulator, TabularVectorEnv
from envs.wrappers import (
    CompactObsWrapper,
    FixedHorizonWrapper,
    ImageObsWrapper,
    MemoryObsWrapper,
    ObsTypeWrapper,
    RGBPartialObsWrapper,
    StateIndexWrapper,
)

register_envs()

# Names served by a module that imports heavy dependencies, loaded on first access.
_LAZY = {"SB3TabularVecEnv": "envs.sb3"}


def __getattr__(name: str) -> Any:
    """Load :data:`_LAZY` names on first use (PEP 562), so ``import envs`` stays light."""
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'envs' has no attribute {name!r}")


def resolve(env: str | EnvSpec | Layout) -> dict:
    """Constructor kwargs for a registered env id, a built-in layout name, a layout file or a spec."""
    return EnvSpec.resolve(env).kwargs()


def make_mdp(env: str | EnvSpec | Layout, **overrides) -> TabularMDP:
    """The exact tabular model of an env id, a layout name, a layout file or a spec
    (compiled once per distinct env in a process)."""
    return EnvSpec.resolve(env, **overrides).mdp()


def make_env(env: str | EnvSpec | Layout, render_mode: str | None = None, **overrides) -> SlipperyGridEnv:
    """The MiniGrid env (unwrapped) of an env id, a layout name, a layout file or a spec.

    ``overrides`` may set the dynamics (``slip``, ``slip_forward``, ``max_steps``) and any
    other keyword of MiniGrid's env (such as ``highlight``)."""
    dyn = {k: overrides.pop(k) for k in ("slip", "slip_forward", "max_steps") if k in overrides}
    return SlipperyGridEnv(**EnvSpec.resolve(env, **dyn).kwargs(), render_mode=render_mode, **overrides)


__all__ = [
    "ACTION_NAMES",
    "DISTSHIFT1",
    "DISTSHIFT2",
    "DISTSHIFT3",
    "DISTSHIFT3A",
    "ENV_IDS",
    "LAYOUTS",
    "AcrobotFamily",
    "AcrobotParams",
    "CompactObsWrapper",
    "EnvSpec",
    "Explore",
    "ExploreConfig",
    "FamilyError",
    "FixedHorizonWrapper",
    "GenerationError",
    "GridFamily",
    "History",
    "HistoryConfig",
    "ImageObsWrapper",
    "LabelMemory",
    "LabelMemoryError",
    "Layout",
    "LayoutError",
    "LearnedModel",
    "LearnedModelError",
    "MemoryObsWrapper",
    "MemoryTracker",
    "ModelError",
    "ObsConfig",
    "ObsType",
    "ObsTypeWrapper",
    "ObservationError",
    "Prior",
    "RGBPartialObsWrapper",
    "SB3TabularVecEnv",
    "SlipperyGridEnv",
    "Split",
    "StateIndexWrapper",
    "Support",
    "TabularMDP",
    "TabularSimulator",
    "TabularVectorEnv",
    "Unknown",
    "build_grid",
    "compact_features",
    "compile_mdp",
    "count_mdp",
    "env_kwargs",
    "expand_env_names",
    "generate_layouts",
    "get_layout",
    "last_labels",
    "layout_family",
    "learn_count_model",
    "load_layout",
    "load_layouts",
    "make_env",
    "make_mdp",
    "mdp_from_automaton",
    "observation_space",
    "observation_table",
    "parse_layout",
    "register_envs",
    "resolve",
    "run_exploration",
    "safe_route",
    "seen_labels",
    "union_mdp",
    "union_parts",
    "write_layouts",
]
