"""MULTIPOLAR: a new policy learned quickly from other agents' policies, used as black boxes.

M. Barekatain, R. Yonetani and M. Hamaya, "MULTIPOLAR: Multi-Source Policy Aggregation
for Transfer Reinforcement Learning between Diverse Environmental Dynamics", IJCAI 2020
(arXiv:1909.13111; the authors' code: github.com/omron-sinicx/multipolar).

**The policy.** ``K`` deterministic source policies ``mu_i`` (trained elsewhere, under
other dynamics) are asked for their action in the current state; for ``A`` discrete
actions the target policy's logits are

    ``u(s) = f_b(s) + (1/K) sum_i w_i * onehot(mu_i(s))``,      ``u(s)``: ``[A]``

with a scale vector ``w_i[A]`` per source (``scales[K, A]``, initialised to 1 as in the
authors' code, learned or fixed) and a residual network ``f_b``: the actor MLP of SB3's
``MlpPolicy`` of the same size as PPO's from-scratch baseline, whose last layer starts at
SB3's small orthogonal gain 0.01. The policy samples from ``softmax(u(s))``; the value
network is the usual MLP. :class:`MultipolarPolicy` is an SB3 ``ActorCriticPolicy``
subclass trained by SB3's PPO on the target env. With ``K = 0`` it is SB3's ``MlpPolicy``
exactly (same parameters, same updates); without the residual (``residual=False``,
the paper's "MULTIPOLAR without f_b" ablation) ``u(s)`` is the aggregation alone.

**Sources are black boxes**: only their actions are used, never their parameters, values
or probabilities. :func:`as_source` turns any of these into a function
``obs[N, D] -> actions[N]`` and calls nothing else on them:

* a saved policy (a path; anything :func:`lfd.policies.load` reads) that acts on the
  observation: SB3 models are asked ``predict(obs, deterministic=True)``; tabular
  policies on state indices get the state decoded from the compact observation
  (``act(obs, {"state": s}, 0)``); policies that follow a label sequence (synthesis)
  cannot be sources;
* an object with ``predict(obs, deterministic=True)`` (an SB3 model);
* a callable ``obs[N, D] -> actions[N]``.

**The learner** (registry name ``multipolar``, ``uses_demos = False``) trains the policy
with PPO (the expert's presets, :mod:`lfd.learners.expert`) on the gridworld's exact
vector env with the compact observation, and saves a policy folder of kind
``multipolar``: ``policy.pt`` (SB3's policy file without the sources), the sources'
own policy folders copied into ``sources/0 ..``, and the manifest. With no sources it is
the residual network alone, PPO from scratch. On Acrobot (6-d observation) the same
policy is trained by :mod:`lfd.experiments.multipolar` with :func:`make_multipolar_ppo`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from envs import EnvSpec, TabularMDP
from lfd.learners._sb3 import make_ppo, rollout_callback, set_torch_threads
from lfd.learners.base import Fitted, Learner, setting
from lfd.learners.expert import PRESETS, PPOConfig, Preset
from lfd.policies import (
    MANIFEST_FILE,
    ObsKind,
    PolicyError,
    PolicyManifest,
    SB3Policy,
    load,
    read_manifest,
    register_kind,
    save_policy,
    save_sb3_policy,
)

log = logging.getLogger(__name__)

KIND = "multipolar"
POLICY_FILE = "policy.pt"
SOURCES_DIR = "sources"

Source = Callable[[np.ndarray], np.ndarray]


# --- sources as black boxes ----------------------------------------------------------
class PredictSource:
    """A source asked only ``model.predict(obs, deterministic=True)`` (SB3's interface)."""

    def __init__(self, model: Any, name: str = "source") -> None:
        self._model, self.name = model, name

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        a, _ = self._model.predict(obs, deterministic=True)
        return np.asarray(a)


class CallSource:
    """A callable ``obs[N, D] -> actions[N]``."""

    def __init__(self, fn: Callable[[np.ndarray], Any], name: str = "source") -> None:
        self._fn, self.name = fn, name

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(self._fn(obs))


class StateSource:
    """A policy on state indices (``act(obs, {"state": s}, 0)``), its state decoded from the
    compact observation (one-hot x, y, dir) of ``mdp``'s grid."""

    def __init__(self, policy: Any, mdp: TabularMDP, name: str = "source") -> None:
        self._policy, self._mdp, self.name = policy, mdp, name

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        W, H = self._mdp.width, self._mdp.height
        x = obs[:, :W].argmax(1)
        y = obs[:, W : W + H].argmax(1)
        d = obs[:, W + H : W + H + 4].argmax(1)
        states = self._mdp.index[y, x, d]
        return np.array([self._policy.act(o, {"state": int(s)}, 0) for o, s in zip(obs, states)])


def load_source(path: str | Path, env: EnvSpec | None = None) -> Source:
    """A saved policy as a source; with ``env`` (the target), refused with one line if it
    cannot run there (:class:`~lfd.policies.PolicyError`)."""
    loaded = load(path)
    m = loaded.manifest
    name = f"{m.method}@{m.env_spec.name}"
    target = env.mdp() if env is not None else None
    if m.observation.kind is ObsKind.labels:
        raise PolicyError(
            f"{path}: a {m.method} policy follows the run's label sequence; a MULTIPOLAR source must act "
            "on the current observation"
        )
    why = m.observation.mismatch(target) if target is not None else None
    if why is not None:
        raise PolicyError(
            f"{path}: a {m.method} source trained on {m.env_spec.name} cannot run on {env.name}: {why}"
        )
    if m.observation.kind is ObsKind.state:
        return StateSource(loaded.policy, target if target is not None else m.env_spec.mdp(), name)
    return as_source(loaded.policy, name=name)


def as_source(src: Any, name: str | None = None) -> Source:
    """Any source of the module docstring as ``obs[N, D] -> actions[N]``."""
    if isinstance(src, (PredictSource, CallSource, StateSource)):
        return src
    if isinstance(src, (str, Path)):
        return load_source(src)
    if isinstance(src, SB3Policy):
        return PredictSource(src.model, name or src.name)
    if getattr(src, "predict", None) is not None:
        return PredictSource(src, name or type(src).__name__)
    if callable(src):
        return CallSource(src, name or getattr(src, "__name__", "source"))
    raise PolicyError(
        f"{type(src).__name__}: not a source (a saved policy's path, a model with predict, or a callable)"
    )


# --- the policy ------------------------------------------------------------------------
def multipolar_policy_class():
    """The SB3 policy class :class:`~lfd.learners._multipolar_policy.MultipolarPolicy`
    (importing it imports torch and SB3; ``lfd.learners.multipolar.MultipolarPolicy`` too)."""
    from lfd.learners._multipolar_policy import MultipolarPolicy

    return MultipolarPolicy


def __getattr__(name: str) -> Any:
    """``MultipolarPolicy`` on first access (PEP 562), so that importing this module stays light."""
    if name == "MultipolarPolicy":
        return multipolar_policy_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class ScaleMode(str, Enum):
    """``learned``: the scales are trained with PPO; ``fixed``: they stay at ``scale_init``."""

    learned = "learned"
    fixed = "fixed"


def make_multipolar_ppo(
    venv,
    seed: int,
    params,
    sources: Sequence[Any] = (),
    residual: bool = True,
    scales: ScaleMode | str = ScaleMode.learned,
    scale_init: float = 1.0,
):
    """SB3's PPO with :class:`MultipolarPolicy` (``params`` as for :func:`lfd.learners._sb3.make_ppo`,
    the constructor of the from-scratch baseline)."""
    return make_ppo(
        venv,
        seed,
        params,
        policy=multipolar_policy_class(),
        sources=list(sources),
        residual=residual,
        learn_scales=ScaleMode(scales) is ScaleMode.learned,
        scale_init=scale_init,
    )


def scales_of(policy) -> np.ndarray:
    """``w[K, A]`` of a :class:`MultipolarPolicy` (or of an SB3 model holding one)."""
    pol = getattr(policy, "policy", policy)
    return pol.scales.detach().cpu().numpy().copy()


# --- the learner -----------------------------------------------------------------------
@dataclass(frozen=True)
class MultipolarConfig:
    """Settings of MULTIPOLAR on the gridworld (PPO's from the expert's presets)."""

    sources: tuple[str, ...] = setting(
        (), "saved source policies (folders; anything lfd.policies.load reads); none: PPO from scratch"
    )
    preset: Preset = setting(Preset.fast, "the expert's PPO settings: seed (the study's) or fast (tuned)")
    total_timesteps: int | None = setting(None, "override the preset's step budget")
    residual: bool = setting(True, "learn the residual network f_b (off: the aggregated sources alone)")
    scales: ScaleMode = setting(ScaleMode.learned, "learned (trained with PPO) or fixed at scale_init")
    scale_init: float = setting(1.0, "initial (or fixed) value of every scale w_i[a] (the paper's: 1)")
    curve_every: int | None = setting(None, "steps between learning-curve points (default: every rollout)")

    def __post_init__(self) -> None:
        srcs = (self.sources,) if isinstance(self.sources, (str, Path)) else self.sources
        object.__setattr__(self, "sources", tuple(str(s) for s in srcs))
        object.__setattr__(self, "preset", Preset(self.preset))
        object.__setattr__(self, "scales", ScaleMode(self.scales))

    def ppo(self) -> PPOConfig:
        """The preset's PPO settings with the budget override applied."""
        cfg = PRESETS[self.preset]
        return (
            cfg if self.total_timesteps is None else replace(cfg, total_timesteps=int(self.total_timesteps))
        )


def _file_sha(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _source_id(path: str) -> str:
    """What a source is (its manifest and payload), not where it lies."""
    if path.startswith("oracle:"):
        return path
    m, payload = read_manifest(path)
    body = json.dumps(m.to_dict(), sort_keys=True)
    return hashlib.sha256((body + (_file_sha(payload) if payload.is_file() else "")).encode()).hexdigest()


def _copy_source(path: str, folder: Path) -> str:
    """Copy a source's manifest and payload into ``folder``; returns what to load it from."""
    if path.startswith("oracle:"):
        return path
    _, payload = read_manifest(path)
    folder.mkdir(parents=True, exist_ok=True)
    side = payload.parent / MANIFEST_FILE
    shutil.copyfile(payload, folder / payload.name)
    if side.is_file() and side != payload:  # a policy folder (a payload beside its manifest)
        shutil.copyfile(side, folder / MANIFEST_FILE)
        return str(folder)
    return str(folder / payload.name)  # a single file carrying its manifest


class Multipolar(Learner):
    """MULTIPOLAR (Barekatain et al., IJCAI 2020) trained with PPO on the target layout."""

    Config = MultipolarConfig
    summary = "PPO on the reward with black-box source policies aggregated into the logits (MULTIPOLAR)"
    uses_demos = False

    def describe(self, config: MultipolarConfig) -> dict:
        d = asdict(config)
        d["sources"] = [_source_id(s) for s in config.sources]
        return {**d, "ppo": asdict(config.ppo())}

    def budget(self, config: MultipolarConfig) -> int:
        return config.ppo().total_timesteps

    def fit(
        self, demos, env: EnvSpec, config: MultipolarConfig, seed: int, out: Path, progress=None, resume=True
    ):

        import envs

        set_torch_threads(1)
        cfg = config.ppo()
        mdp = env.mdp()
        for s in config.sources:  # one clear line before any training
            load_source(s, env)
        src_dir = out / SOURCES_DIR
        if src_dir.exists():
            shutil.rmtree(src_dir)
        refs = [_copy_source(s, src_dir / str(i)) for i, s in enumerate(config.sources)]
        sources = [load_source(r, env) for r in refs]
        venv = envs.SB3TabularVecEnv(
            mdp, num_envs=cfg.n_envs, obs="compact", random_start=cfg.random_start, seed=seed
        )
        model = make_multipolar_ppo(
            venv, seed, cfg, sources, config.residual, config.scales, config.scale_init
        )
        curve: list[dict] = []
        every = config.curve_every
        t0 = time.perf_counter()

        last = -1

        def record(final: bool = False) -> None:
            """A curve point after each PPO update."""
            nonlocal last
            n = model.num_timesteps
            if n > last and (final or every is None or n - last >= every):
                last = n
                value = SB3Policy(model).exact_value(mdp)
                curve.append(
                    {
                        "timesteps": int(n),
                        "exact_value": float(value),
                        "wall_time": time.perf_counter() - t0,
                    }
                )

        model.learn(cfg.total_timesteps, callback=rollout_callback(record, progress, cfg.total_timesteps))
        record(final=True)
        manifest = PolicyManifest.make(
            self.name,
            KIND,
            POLICY_FILE,
            env,
            "compact",
            sources=[str(Path(r).relative_to(out)) if not r.startswith("oracle:") else r for r in refs],
            residual=config.residual,
            scales=config.scales.value,
        )
        save_policy(out, manifest, lambda tmp: save_sb3_policy(model.policy, tmp))
        pol = SB3Policy(model, name=self.name)
        exact = pol.exact_value(mdp)
        info = {
            "timesteps": int(model.num_timesteps),
            "n_sources": len(sources),
            "scales": scales_of(model).tolist(),
            "exact_value": exact,
            "optimal_value": mdp.optimal_value,
            "fraction_of_optimal": exact / mdp.optimal_value if mdp.optimal_value > 0 else None,
        }
        return Fitted(pol, env_interactions=int(model.num_timesteps), curve=tuple(curve), info=info)


def train_multipolar(
    env: str | EnvSpec,
    out: str | Path,
    sources: Sequence[str | Path] = (),
    seed: int = 0,
    eval_episodes: int = 0,
    **settings: Any,
):
    """Train the ``multipolar`` learner on ``env`` into ``out`` (``settings``: :class:`MultipolarConfig`)."""
    cfg = MultipolarConfig(sources=tuple(str(s) for s in sources), **settings)
    return Multipolar("multipolar").train(None, env, cfg, seed=seed, out=out, eval_episodes=eval_episodes)


# --- the payload kind ------------------------------------------------------------------
def _load_multipolar(path: Path, m: PolicyManifest):
    import torch as th

    from lfd.policies import ActorCriticModel

    folder = path.parent
    refs = [r if r.startswith("oracle:") else str(folder / r) for r in m.extra.get("sources", [])]
    try:
        saved = th.load(path, map_location="cpu", weights_only=False)
        sources = [load_source(r, m.env_spec) for r in refs]
        pol = multipolar_policy_class()(**saved["data"], sources=sources)
        pol.load_state_dict(saved["state_dict"])
    except PolicyError:
        raise
    except (OSError, KeyError, TypeError, RuntimeError, ValueError, EOFError) as e:
        raise PolicyError(f"{path}: cannot load the MULTIPOLAR policy ({type(e).__name__}: {e})") from None
    pol.set_training_mode(False)
    return SB3Policy(ActorCriticModel(pol), name=m.method)


register_kind(KIND, _load_multipolar)


__all__ = [
    "CallSource",
    "Multipolar",
    "MultipolarConfig",
    "PredictSource",
    "ScaleMode",
    "StateSource",
    "as_source",
    "load_source",
    "make_multipolar_ppo",
    "multipolar_policy_class",
    "scales_of",
    "train_multipolar",
]
