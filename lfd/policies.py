"""Policies: one small interface for every kind the workbench runs, and one manifest
for every saved policy.

**The interface.** A policy has a ``name``, ``reset(seed)`` and
``act(obs, info, t) -> int``, where ``obs`` is the observation it expects (see
``observation``), ``info`` the env's info dict (``info["state"]``,
``info["label"]``) and ``t`` the number of steps taken so far. A policy may also
offer ``exact_value(mdp)``, its exact expected return on a
:class:`~envs.TabularMDP` (None where it has none).

**The manifest.** Every saved policy comes with a :class:`PolicyManifest`: the
format name and version, the method that made it, the env it was trained on
(:meth:`envs.EnvSpec.to_dict`, which holds the map itself), the observation it
expects (:class:`ObsSpec`), how it carries to another layout (:class:`Transfer`)
and which loader reads its payload (``kind``). A policy saved as a folder has a
``manifest.json`` beside its payload (``model.zip``, ``policy.zip``,
``policy.npz``); a single-file policy (a product policy's ``policy.json``)
carries its manifest under the key ``"manifest"``. :func:`load_policy`
dispatches on the manifest and never guesses from a file suffix, and
:func:`policy_for_env` refuses, with one line that says why, a policy that
cannot run on a given env.
"""

from __future__ import annotations

import dataclasses
import hashlib
import zipfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from automata.atomic import atomic_path, write_json_atomic
from automata.jsonfile import DuplicateKeyError, loads
from envs import EnvSpec, TabularMDP

MANIFEST_FILE = "manifest.json"
MANIFEST_FORMAT = "lfd-policy"
MANIFEST_VERSION = 1


class PolicyError(ValueError):
    """A missing or corrupt policy, or one that cannot run on the env it is given."""


@runtime_checkable
class Policy(Protocol):
    name: str

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, obs: np.ndarray, info: dict[str, Any], t: int) -> int: ...


class ObsKind(str, Enum):
    """What a policy reads.

    * ``compact``: the one-hot ``x``, ``y`` and ``dir`` of a ``W x H`` grid, ``[W + H + 4]``.
    * ``state``: the state index ``info["state"]`` of one tabular model.
    * ``labels``: the state index and the label sequence of the run, on the model it was
      synthesised or planned for (product policies, replanned rewards).
    * ``egocentric``: MiniGrid's ``V x V x 3`` egocentric view (:class:`envs.ObsType`), the same
      shape on a layout of any size: such a policy runs on every layout.
    * ``full``: the whole grid's symbolic view ``[W, H, 3]`` of a ``W x H`` grid.
    * ``egocentric+compact``, ``full+compact``: a view with the one-hot ``x``, ``y``, ``dir``
      beside it (so bound to a ``W x H`` grid, as ``full`` is).

    The view kinds keep their :class:`envs.ObsConfig` in :attr:`ObsSpec.view`; the policy reads
    the observation flat (``ObsConfig.flat``), computed from the state on any layout
    (:func:`envs.observation_table`) or, in the MiniGrid env, from MiniGrid's own observation
    (:class:`envs.ObsTypeWrapper`).
    """

    compact = "compact"
    state = "state"
    labels = "labels"
    egocentric = "egocentric"
    full = "full"
    egocentric_compact = "egocentric+compact"
    full_compact = "full+compact"

    @property
    def parts(self) -> tuple[str, ...]:
        """The observation parts (``egocentric``, ``full``, ``compact``) of a view kind."""
        return tuple(self.value.split("+"))

    @property
    def is_view(self) -> bool:
        """Whether it is one of MiniGrid's grid views (alone or with the compact one)."""
        return self.value not in ("compact", "state", "labels")


class Transfer(str, Enum):
    """How a policy carries to a layout other than its own.

    * ``frozen``: it runs unchanged wherever its observation fits.
    * ``replan``: it is computed again on the new layout's model (synthesis, label rewards).
    """

    frozen = "frozen"
    replan = "replan"


def _states_sha(mdp: TabularMDP) -> str:
    return hashlib.sha256(np.ascontiguousarray(mdp.states).tobytes()).hexdigest()


@dataclass(frozen=True)
class ObsSpec:
    """The observation a policy expects, with what is needed to check that an env provides it.

    Attributes:
        kind: :class:`ObsKind`.
        width, height: the grid the observation is of.
        n_states: ``S`` of the model (``state`` and ``labels`` kinds).
        states_sha256: hash of the model's ``states[S, 3]`` (``state`` and ``labels`` kinds).
        view: the view kinds' :meth:`envs.ObsConfig.to_dict` (type, view size,
            ``see_through_walls``, ``flat``); None for the others.
    """

    kind: ObsKind
    width: int
    height: int
    n_states: int | None = None
    states_sha256: str | None = None
    view: dict | None = None

    @classmethod
    def of(cls, kind, mdp: TabularMDP) -> ObsSpec:
        """The spec of an :class:`ObsKind` (or its name) on ``mdp``, or of a view given as an
        :class:`envs.ObsConfig` (it is kept flat, as a network reads it)."""
        from envs import ObsConfig, ObsType

        if isinstance(kind, ObsConfig):
            if kind.type is ObsType.INDEX:
                kind = ObsKind.state
            elif kind.type is ObsType.COMPACT:
                kind = ObsKind.compact
            else:
                cfg = dataclasses.replace(kind, flat=True, as_dict=False)
                return cls(ObsKind(cfg.type.value), mdp.width, mdp.height, view=cfg.to_dict())
        kind = ObsKind(kind)
        if kind.is_view:
            return cls.of(ObsConfig(type=ObsType(kind.value), flat=True), mdp)
        if kind is ObsKind.compact:
            return cls(kind, mdp.width, mdp.height)
        return cls(kind, mdp.width, mdp.height, mdp.n_states, _states_sha(mdp))

    @property
    def config(self):
        """The :class:`envs.ObsConfig` of a view kind (None for the other kinds)."""
        from envs import ObsConfig

        return None if self.view is None else ObsConfig.from_dict(self.view)

    @property
    def dim(self) -> int | None:
        return self.width + self.height + 4 if self.kind is ObsKind.compact else None

    def describe(self) -> str:
        """What the policy observes, in words."""
        if self.kind is ObsKind.compact:
            return f"the one-hot x, y, dir of a {self.width}x{self.height} grid ({self.dim} features)"
        if self.kind.is_view:
            v = self.config.view_size
            words = {
                "egocentric": f"MiniGrid's {v}x{v} egocentric view",
                "full": f"the full {self.width}x{self.height} grid",
                "compact": f"the one-hot x, y, dir of a {self.width}x{self.height} grid",
            }
            return " and ".join(words[p] for p in self.kind.parts)
        return f"the {self.n_states} state indices of a {self.width}x{self.height} layout"

    def mismatch(self, mdp: TabularMDP) -> str | None:
        """Why a policy with this observation cannot run on ``mdp``, or None if it can."""
        if self.kind.is_view:
            if mdp.layout is None:
                return f"it observes {self.describe()}, and {mdp.name} has no layout to compute it from"
            sized = [p for p in self.kind.parts if p in ("full", "compact")]
            if sized and (mdp.width, mdp.height) != (self.width, self.height):
                return (
                    f"it observes {self.describe()}, and {mdp.name} is {mdp.width}x{mdp.height} "
                    "(only the egocentric view has one shape on every layout)"
                )
            return None
        if self.kind is ObsKind.compact:
            if (mdp.width, mdp.height) != (self.width, self.height):
                return (
                    f"it observes the one-hot x, y, dir of a {self.width}x{self.height} grid ({self.dim} features), "
                    f"and {mdp.name} is {mdp.width}x{mdp.height} ({mdp.width + mdp.height + 4} features)"
                )
            return None
        if mdp.n_states != self.n_states or _states_sha(mdp) != self.states_sha256:
            return (
                f"it acts on the {self.n_states} state indices of a {self.width}x{self.height} layout, "
                f"and {mdp.name} has other states ({mdp.n_states}, {mdp.width}x{mdp.height})"
            )
        return None

    def to_dict(self) -> dict:
        d = {**asdict(self), "kind": self.kind.value}
        if d["view"] is None:
            del d["view"]  # the manifests of the other kinds are as they were
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ObsSpec:
        spec = cls(
            ObsKind(d["kind"]),
            int(d["width"]),
            int(d["height"]),
            d.get("n_states"),
            d.get("states_sha256"),
            dict(d["view"]) if d.get("view") is not None else None,
        )
        if spec.kind.is_view:
            if spec.view is None:
                raise ValueError(f"a {spec.kind.value} observation needs its view settings")
            if spec.config.type.value != spec.kind.value:  # also validates (ObservationError is a ValueError)
                raise ValueError(f"a {spec.kind.value} observation with a {spec.config.type.value} view")
        return spec


@dataclass(frozen=True)
class PolicyManifest:
    """What a saved policy is (see the module docstring).

    Attributes:
        method: the method that made it (a registry name, ``oracle``, ...).
        kind: the loader of its payload, a key of :data:`KINDS`.
        file: the payload's file name beside the manifest ("" when embedded in it).
        env: the training env, :meth:`envs.EnvSpec.to_dict`.
        observation: what it reads.
        transfer: how it carries to other layouts.
        extra: method-specific facts (its config, the objective, ...).
    """

    method: str
    kind: str
    file: str
    env: dict
    observation: ObsSpec
    transfer: Transfer = Transfer.frozen
    extra: dict = field(default_factory=dict)
    format: str = MANIFEST_FORMAT
    version: int = MANIFEST_VERSION

    @classmethod
    def make(
        cls,
        method: str,
        kind: str,
        file: str,
        env: EnvSpec,
        observation,
        transfer: Transfer = Transfer.frozen,
        **extra: Any,
    ) -> PolicyManifest:
        """The manifest of a policy trained on ``env`` that reads ``observation`` (an
        :class:`ObsKind` or its name, or an :class:`envs.ObsConfig` for a view)."""
        return cls(method, kind, file, env.to_dict(), ObsSpec.of(observation, env.mdp()), transfer, extra)

    @property
    def env_spec(self) -> EnvSpec:
        return EnvSpec.from_dict(self.env, source="the policy's manifest")

    def to_dict(self) -> dict:
        return {
            "format": self.format,
            "version": self.version,
            "method": self.method,
            "kind": self.kind,
            "file": self.file,
            "env": self.env,
            "observation": self.observation.to_dict(),
            "transfer": self.transfer.value,
            "extra": self.extra,
        }

    @classmethod
    def from_dict(cls, d: Any, source: str) -> PolicyManifest:
        if not isinstance(d, dict) or d.get("format") != MANIFEST_FORMAT:
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            raise PolicyError(
                f"{source}: not a policy manifest (format {got!r}, expected {MANIFEST_FORMAT!r})"
            )
        if d.get("version") != MANIFEST_VERSION:
            raise PolicyError(
                f"{source}: unsupported policy manifest version {d.get('version')!r} (this reads {MANIFEST_VERSION})"
            )
        try:
            m = cls(
                method=str(d["method"]),
                kind=str(d["kind"]),
                file=str(d["file"]),
                env=dict(d["env"]),
                observation=ObsSpec.from_dict(d["observation"]),
                transfer=Transfer(d["transfer"]),
                extra=dict(d.get("extra") or {}),
            )
        except (KeyError, TypeError, ValueError) as e:
            raise PolicyError(f"{source}: corrupt policy manifest ({type(e).__name__}: {e})") from None
        if m.kind not in KINDS:
            _import_learners()  # a learner's module registers its kind when imported
        if m.kind not in KINDS:
            raise PolicyError(f"{source}: unknown policy kind {m.kind!r} (known: {', '.join(KINDS)})")
        return m


# --- policies ------------------------------------------------------------------------
class TabularPolicy:
    """A tabular policy on state indices.

    ``pi`` is deterministic (``[S]`` or ``[H, S]`` of actions) or stochastic
    (``[S, A]`` or ``[H, S, A]`` of probabilities; sampled with the seeded rng).
    """

    observation = ObsKind.state

    def __init__(self, pi: np.ndarray, name: str = "tabular") -> None:
        self.pi = np.asarray(pi)
        self.name = name
        self.deterministic = self.pi.dtype.kind in "iu"
        self.time_dependent = self.pi.ndim == (2 if self.deterministic else 3)
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs, info, t: int) -> int:
        s = info["state"]
        row = self.pi[min(t, len(self.pi) - 1)] if self.time_dependent else self.pi
        if self.deterministic:
            return int(row[s])
        p = row[s]
        return int(self.rng.choice(len(p), p=p / p.sum()))

    def exact_value(self, mdp: TabularMDP) -> float:
        """The exact expected return on ``mdp``; ``ValueError`` if it has other states."""
        from lfd.exact import exact

        return exact(self, mdp).expected_return


class SB3Policy:
    """A stable-baselines3 model (or anything with ``predict``) acting on the compact observation,
    or, with ``obs`` (an :class:`envs.ObsConfig` of a view, such as the egocentric one; kept in
    :attr:`obs_config`, None for the compact observation), on that view, flat: what the model
    reads in state ``s`` of a layout is ``envs.observation_table(mdp, obs)[s]`` ``[D]`` float32,
    and in the MiniGrid env :class:`envs.ObsTypeWrapper` builds it from MiniGrid's own
    (:func:`lfd.rollout.policy_env`)."""

    def __init__(self, model, name: str = "sb3", deterministic: bool = True, obs=None) -> None:
        from envs import ObsConfig, ObsType

        self.model, self.name, self.deterministic = model, name, deterministic
        if obs is not None:
            obs = ObsConfig.of(obs)
            if obs.type is ObsType.INDEX:
                raise PolicyError("a network reads features, not the state index")
            obs = None if obs.type is ObsType.COMPACT else dataclasses.replace(obs, flat=True, as_dict=False)
        self.obs_config = obs

    @property
    def observation(self) -> ObsKind:
        return ObsKind.compact if self.obs_config is None else ObsKind(self.obs_config.type.value)

    def inputs(self, mdp: TabularMDP) -> np.ndarray:
        """``[S, D]`` float32: what the model reads in every state of ``mdp`` (a layout, or a
        union of layouts, :func:`envs.union_mdp`, whose rows are its layouts' stacked).

        Raises:
            ValueError: ``mdp`` cannot give the observation, or gives another number of features
                than the model reads.
        """
        from envs import ModelError, ObservationError, observation_table

        try:
            if self.obs_config is None and mdp.has_grid:
                x = mdp.features
            else:
                x = observation_table(mdp, self.obs_config or "compact")
        except (ObservationError, ModelError) as e:
            raise ValueError(str(e)) from None
        want = self.model.observation_space.shape[0]
        if x.shape[1] != want:
            raise ValueError(f"the policy reads {want} features and {mdp.name} has {x.shape[1]}")
        return np.array(x, dtype=np.float32)  # a copy: the tables are read-only, torch wants to own its input

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self.model.set_random_seed(seed)

    def act(self, obs, info, t: int) -> int:
        a, _ = self.model.predict(obs, deterministic=self.deterministic)
        return int(a)

    def table(self, mdp: TabularMDP) -> np.ndarray:
        """The greedy action in every state, ``[S]``.

        Raises:
            ValueError: ``mdp``'s observation has another size than the policy reads.
        """
        x = self.inputs(mdp)
        step = 65_536  # a union of many layouts has many states: in batches
        out = [self.model.predict(x[i : i + step], deterministic=True)[0] for i in range(0, len(x), step)]
        return np.concatenate(out).astype(np.int64) if out else np.zeros(0, dtype=np.int64)

    def exact_value(self, mdp: TabularMDP) -> float:
        """The exact expected return on ``mdp`` as it acts (greedy, or sampling its action
        distribution); ``ValueError`` if it does not fit ``mdp``."""
        from lfd.exact import exact

        return exact(self, mdp, stochastic=not self.deterministic).expected_return


class ActorCriticModel:
    """Adapts a bare SB3 ``ActorCriticPolicy`` (what BC trains) to the model interface of
    :class:`SB3Policy`."""

    def __init__(self, policy) -> None:
        self.policy = policy
        self.observation_space = policy.observation_space

    def predict(self, obs, deterministic: bool = True):
        return self.policy.predict(obs, deterministic=deterministic)

    def set_random_seed(self, seed: int) -> None:
        import torch

        torch.manual_seed(seed)

    def save(self, path) -> None:
        save_sb3_policy(self.policy, path)


def save_sb3_policy(policy, path) -> None:
    """SB3's ``policy.save`` through an open file: ``torch.save`` to a path names the archive's
    folder inside the file after the path, so the bytes of two saves of one policy differed
    (an atomic write's temporary name is random); to a file it is always ``archive``."""
    with open(path, "wb") as fh:
        policy.save(fh)


def oracle_policy(mdp: TabularMDP) -> TabularPolicy:
    """The exact optimal (time-dependent) policy from backward induction."""
    return TabularPolicy(np.asarray(mdp.optimal[1]), name="oracle")


# --- payload kinds: how each is saved, loaded and replanned ------------------------------
@dataclass(frozen=True)
class Kind:
    """A payload format: ``load(path, manifest) -> Policy``; ``replan(policy, manifest, env)``
    for kinds whose transfer is ``replan``."""

    load: Callable[[Path, PolicyManifest], Any]
    replan: Callable[[Any, PolicyManifest, EnvSpec], Any] | None = None


def _load_ppo(path: Path, m: PolicyManifest):
    from stable_baselines3 import PPO

    try:
        model = PPO.load(path, device="cpu")
    except (OSError, ValueError, KeyError, AssertionError, RuntimeError) as e:
        raise PolicyError(f"{path}: cannot load the PPO model ({type(e).__name__}: {e})") from None
    return SB3Policy(model, name=m.method, obs=m.observation.config)


def _load_actor_critic(path: Path, m: PolicyManifest):
    from stable_baselines3.common.policies import ActorCriticPolicy

    try:
        pol = ActorCriticPolicy.load(str(path), device="cpu")
    except (OSError, ValueError, KeyError, AssertionError, RuntimeError) as e:
        raise PolicyError(f"{path}: cannot load the policy ({type(e).__name__}: {e})") from None
    return SB3Policy(ActorCriticModel(pol), name=m.method, obs=m.observation.config)


def _load_tabular(path: Path, m: PolicyManifest):
    try:
        with np.load(path) as z:
            pi = z["pi"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise PolicyError(f"{path}: cannot read the tabular policy ({type(e).__name__}: {e})") from None
    return TabularPolicy(pi, name=m.method)


def load_product(path: Path, m: PolicyManifest):
    """The :class:`synthesis.policy.ProductPolicy` saved at ``path`` (kinds ``product`` and
    ``task-oracle``), named after ``m.method``; a corrupt file is a :class:`PolicyError`."""
    from automata import PDFAError
    from synthesis.policy import ProductPolicy

    try:
        pol = ProductPolicy.load(path)
    except PDFAError as e:
        raise PolicyError(str(e)) from None
    pol.name = m.method
    return pol


def _replan_product(policy, m: PolicyManifest, env: EnvSpec):
    """Synthesise the same problem on ``env``: the policy's specification (rebuilt or smoothed
    for the new labels where its manifest says so), objective, horizon (``episode`` is the new
    env's) and time objective."""
    from automata import PDFA
    from lfd.learners.synthesis import planning_spec
    from synthesis import Lexicographic, Weighted, synthesize

    t = dict(m.extra.get("time") or {})
    time = None if not t else {"Lexicographic": Lexicographic, "Weighted": Weighted}[t.pop("kind")](**t)
    horizon = m.extra.get("horizon", policy.horizon)
    src = policy.meta.get("source_pdfa")
    base = PDFA.from_dict(src, source="the policy's source spec") if src else policy.pdfa
    mdp = env.mdp()
    pdfa = planning_spec(base, m.extra.get("spec", "learned"), float(m.extra.get("smooth", 0.0)), mdp.labels)
    syn = synthesize(mdp, pdfa, policy.objective, horizon=horizon, env=env.name, time=time)
    syn.policy.meta.update({k: v for k, v in policy.meta.items() if k == "source_pdfa"})
    syn.policy.name = policy.name
    return syn.policy


KINDS: dict[str, Kind] = {
    "sb3-ppo": Kind(_load_ppo),
    "sb3-actor-critic": Kind(_load_actor_critic),
    "tabular": Kind(_load_tabular),
    "product": Kind(load_product, _replan_product),
}


# Modules that register payload kinds without being a learner's module.
KIND_MODULES = ("lfd.models",)


def _import_learners() -> None:
    """Import every registered learner's module, and :data:`KIND_MODULES` (and so the payload
    kinds they register)."""
    import importlib

    from lfd import learners

    for name in learners.names():
        learners.get(name).learner()
    for mod in KIND_MODULES:
        importlib.import_module(mod)


def register_kind(name: str, load, replan=None) -> None:
    """Add a payload kind (for a learner that saves a new kind of policy)."""
    KINDS[name] = Kind(load, replan)


# --- saving and loading --------------------------------------------------------------
def save_policy(folder: str | Path, manifest: PolicyManifest, write_payload: Callable[[Path], None]) -> Path:
    """Write a policy folder: the payload ``folder / manifest.file`` through ``write_payload(tmp)``
    (atomically), then ``manifest.json`` last, so that a folder with a manifest is complete."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    suffix = Path(manifest.file).suffix or ".tmp"
    with atomic_path(folder / manifest.file, suffix=suffix) as tmp:
        write_payload(tmp)
    write_json_atomic(folder / MANIFEST_FILE, manifest.to_dict())
    return folder


def save_tabular(folder: str | Path, pi: np.ndarray, manifest: PolicyManifest) -> Path:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, pi=np.asarray(pi))

    return save_policy(folder, manifest, write)


def read_manifest(path: str | Path) -> tuple[PolicyManifest, Path]:
    """The manifest of a saved policy and the path of its payload.

    ``path`` is a policy folder (with ``manifest.json``), a payload file beside its
    manifest, or a single-file policy carrying its manifest under ``"manifest"``.
    """
    p = Path(path)
    if p.is_dir():
        mp = p / MANIFEST_FILE
        if not mp.is_file():
            raise PolicyError(f"{p}: not a saved policy (no {MANIFEST_FILE})")
        m = PolicyManifest.from_dict(_read_json(mp), str(mp))
        return m, p / m.file
    if not p.exists():
        hint = " (the exact optimum of an env is oracle:ENV)" if str(p) == "oracle" else ""
        raise PolicyError(f"{p}: no such policy file{hint}")
    side = p.parent / MANIFEST_FILE
    if side.is_file() and side != p:
        m = PolicyManifest.from_dict(_read_json(side), str(side))
        if m.file == p.name:
            return m, p
    if p.suffix == ".json":
        d = _read_json(p)
        if isinstance(d, dict) and "manifest" in d:
            return PolicyManifest.from_dict(d["manifest"], f"{p} (manifest)"), p
        if isinstance(d, dict) and d.get("format") == MANIFEST_FORMAT:
            raise PolicyError(f"{p}: this is a manifest; pass its folder {p.parent}")
    raise PolicyError(f"{p}: not a saved policy (no manifest beside it or inside it)")


def _read_json(p: Path):
    try:
        return loads(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise PolicyError(f"{p}: cannot read: {e.strerror}") from None
    except DuplicateKeyError as e:
        raise PolicyError(f"{p}: not a policy file ({e})") from None
    except (ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError, huge integers
        raise PolicyError(f"{p}: not a policy file (not JSON: {e})") from None


@dataclass(frozen=True)
class LoadedPolicy:
    """A policy with its manifest."""

    policy: Any
    manifest: PolicyManifest


def load_policy(path: str | Path) -> Any:
    """Any saved policy (see :func:`read_manifest`), or ``oracle:ENV`` for the exact optimum."""
    return load(path).policy


def load(path: str | Path) -> LoadedPolicy:
    """A saved policy and its manifest; ``oracle:ENV`` gives the exact optimal policy of ENV."""
    if isinstance(path, str) and path.startswith("oracle:"):
        spec = EnvSpec.resolve(path.split(":", 1)[1])
        mdp = spec.mdp()
        return LoadedPolicy(oracle_policy(mdp), oracle_manifest(spec))
    m, payload = read_manifest(path)
    if not payload.exists():
        raise PolicyError(f"{payload}: the policy's payload is missing (its manifest names {m.file!r})")
    pol = KINDS[m.kind].load(payload, m)
    pol.name = m.extra.get("name", m.method)
    return LoadedPolicy(pol, m)


def oracle_manifest(spec: EnvSpec) -> PolicyManifest:
    return PolicyManifest(
        method="oracle",
        kind="tabular",
        file="",
        env=spec.to_dict(),
        observation=ObsSpec.of("state", spec.mdp()),
    )


@dataclass(frozen=True)
class Placed:
    """A policy ready to run on an env: ``replanned`` says whether it was computed again there,
    and ``env_interactions`` how many environment steps that cost (a model learned there)."""

    policy: Any
    replanned: bool
    note: str
    env_interactions: int = 0


def policy_for_env(loaded: LoadedPolicy, env: str | EnvSpec) -> Placed:
    """The policy to run on ``env``: itself on its own env; on another one, itself where its
    observation fits (``frozen``), or replanned on the new model (``replan``).

    Raises:
        PolicyError: one line naming the policy's env, the new one and the reason.
    """
    m = loaded.manifest
    spec = EnvSpec.resolve(env)
    own = m.env_spec
    if own.sha256 == spec.sha256:
        return Placed(loaded.policy, False, "")
    if m.transfer is Transfer.replan:
        kind = KINDS[m.kind]
        if kind.replan is None:
            raise PolicyError(f"{m.method}: its kind {m.kind!r} says it replans but has no replanning")
        pol = kind.replan(loaded.policy, m, spec)
        steps = int(getattr(pol, "env_interactions", 0))
        cost = f" (learning a model there took {steps:,} environment steps)" if steps else ""
        return Placed(pol, True, f"{m.method} was made for {own.name}; replanned on {spec.name}{cost}", steps)
    why = m.observation.mismatch(spec.mdp())
    if why is not None:
        article = "an" if m.method[:1].lower() in "aeiou" else "a"
        raise PolicyError(
            f"{article} {m.method} policy trained on {own.name} cannot run on {spec.name}: {why}"
        )
    return Placed(
        loaded.policy, False, f"{m.method} was trained on {own.name}; runs unchanged on {spec.name}"
    )


def env_of(path: str | Path) -> EnvSpec:
    """The env a saved policy was trained on."""
    return (
        load(path).manifest.env_spec if str(path).startswith("oracle:") else read_manifest(path)[0].env_spec
    )


__all__ = [
    "MANIFEST_FILE",
    "ActorCriticModel",
    "LoadedPolicy",
    "ObsKind",
    "ObsSpec",
    "Placed",
    "Policy",
    "PolicyError",
    "PolicyManifest",
    "SB3Policy",
    "TabularPolicy",
    "Transfer",
    "env_of",
    "load",
    "load_policy",
    "oracle_policy",
    "policy_for_env",
    "read_manifest",
    "register_kind",
    "save_policy",
    "save_tabular",
]
