"""The observation setting of the neural learners (BC, GAIL), and the model they train on.

``obs`` is what the policy reads (:class:`envs.ObsType`): ``compact`` (the one-hot ``x``, ``y``,
``dir``, bound to the grid's size), ``egocentric`` (MiniGrid's 7x7x3 view, flat ``[147]``: the
same shape on every layout, so the policy runs on any layout, DistShift1-3 and held-out generated
ones included), ``full`` (the whole grid ``[W*H*3]``), and ``egocentric+compact`` /
``full+compact`` (a view with the one-hot position beside it). A view is served flat (float32,
MiniGrid's integer codes unscaled, :class:`envs.ObsConfig` with ``flat=True``), computed from the
tabular state (:func:`envs.observation_table`), and in the MiniGrid env from MiniGrid's own
observation (:class:`envs.ObsTypeWrapper`). Demonstrations on several layouts train on the union
of their layouts (:func:`envs.union_mdp`: a multi-layout env whose every reset draws a layout).
"""

from __future__ import annotations

from envs import ObsConfig, ObsType, TabularMDP, union_mdp
from lfd.learners.base import setting

OBS_CHOICES = tuple(t.value for t in ObsType if t is not ObsType.INDEX)


def _parse_obs(value: str) -> str:
    if value not in OBS_CHOICES:
        raise ValueError(f"obs must be one of {', '.join(OBS_CHOICES)}, got {value!r}")
    return value


def obs_setting() -> str:
    """The ``obs`` field of a config (see the module docstring)."""
    return setting(
        "compact",
        "what the policy observes: compact (one-hot x, y, dir; bound to the grid's size), egocentric "
        "(MiniGrid's 7x7x3 view, flat; runs on any layout), full (the whole grid), egocentric+compact, "
        "full+compact",
        parse=_parse_obs,
    )


def _parse_input(value: str) -> str:
    if value not in VIEW_INPUTS:
        raise ValueError(f"view_input must be one of {', '.join(VIEW_INPUTS)}, got {value!r}")
    return value


VIEW_INPUTS = ("one-hot", "codes")


def view_input_setting() -> str:
    """The ``view_input`` field of a config: how a view enters the network."""
    return setting(
        "one-hot",
        "how a view enters the network: one-hot (each cell's object, colour and state codes as "
        "indicators, lfd.learners._view_net) or codes (MiniGrid's integers as numbers); the compact "
        "observation is one-hot already",
        parse=_parse_input,
    )


def net_kwargs(obs: str, view_input: str, mdp: TabularMDP) -> dict:
    """SB3 ``policy_kwargs`` of the input layer for ``obs`` and ``view_input`` (imports torch)."""
    if obs == "compact" or view_input == "codes":
        return {}
    from lfd.learners._view_net import view_net_kwargs

    return view_net_kwargs(obs, mdp)


def obs_config(obs: str) -> ObsConfig | None:
    """The flat :class:`envs.ObsConfig` of ``obs``, or None for the compact observation."""
    return None if obs == "compact" else ObsConfig(type=ObsType(obs), flat=True)


def check_obs_history(obs: str, history: str) -> None:
    """A history feature is appended to the compact observation only."""
    if obs != "compact" and history != "none":
        raise ValueError(f"history={history} is appended to the compact observation; with obs={obs} use none")


def training_model(demos, env, history: str = "none") -> TabularMDP:
    """The model a learner trains on: ``env``'s for demonstrations of one layout, else the union of
    the demonstrations' layouts (:func:`envs.union_mdp`, uniform over the layouts).

    Raises:
        DemosError: a history feature (``history`` other than ``none``) with several layouts.
    """
    if demos is None or demos.n_layouts == 1:
        return env.mdp()
    if history != "none":
        from lfd.demos import DemosError

        raise DemosError(
            f"a history feature ({history}) is learned on one layout; these demonstrations span "
            f"{demos.n_layouts} layouts"
        )
    return union_mdp(
        [e.mdp() for e in demos.envs], name=f"{demos.n_layouts} layouts ({demos.envs[0].name}, ...)"
    )


def layout_names(demos) -> list[str]:
    """The names of the layouts a policy was trained on (for its manifest)."""
    return [e.name for e in demos.envs] if demos is not None else []


def demo_trajectories(demos, mdp: TabularMDP, obs: str, fixed_horizon: bool = False):
    """imitation trajectories of ``demos`` over ``obs`` (see :meth:`lfd.demos.Demos.to_imitation`)."""
    cfg = obs_config(obs)
    if demos.n_layouts == 1:
        return demos.to_imitation(mdp, fixed_horizon=fixed_horizon, obs=cfg or "compact")
    return demos.to_imitation(fixed_horizon=fixed_horizon, obs=cfg or "compact")
