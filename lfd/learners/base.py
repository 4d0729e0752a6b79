"""The learner interface, its result type, and the registry of methods.

A **learner** turns demonstrations (and, for some, environment interaction or the
exact model) into a policy. Each one is a subclass of :class:`Learner` with a
frozen ``Config`` dataclass whose every field is a documented setting
(``field(metadata={"help": ...})``). :meth:`Learner.train` is the one entry
point: it checks the demonstrations, calls the learner's :meth:`Learner.fit`,
evaluates the policy in the MiniGrid env, writes ``metrics.json`` beside the
saved policy (a policy folder with its manifest, :mod:`lfd.policies`) and
returns a :class:`TrainResult`. :meth:`Learner.policy_for` gives the policy to
run on another layout: the saved one where it can run there, replanned for
learners that replan, or a :class:`~lfd.policies.PolicyError` that says why not.

**The registry** maps a method name, as it appears in every table, to a learner
and the config settings of that entry::

    register("synthesis-reach", "lfd.learners.synthesis:Synthesis", objective="reach")

Targets given as ``"module:Class"`` are imported on first use, so listing the
methods (``lfd imitate --help``) imports no learner. Modules named in the
environment variable ``LFD_PLUGINS`` (comma-separated) are imported before the
registry is first read, so that a user's own learners register themselves in
every process, the comparison's workers included.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import logging
import os
import shutil
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from automata.atomic import write_json_atomic
from envs import EnvSpec
from lfd.demos import Demos, DemosError
from lfd.evaluation import EvalResult, evaluate
from lfd.policies import LoadedPolicy, Placed, load, policy_for_env

log = logging.getLogger(__name__)
METRICS_FILE = "metrics.json"
RUN_FILE = "run.json"  # what produced a learner's folder, and which entries it wrote
#: The key of ``run.json`` that lists the folder's entries when the run started, until the run lists
#: what it wrote (a journal: a run stopped before it could, killed at once as a pool's worker is,
#: still tells its outputs apart from what was there before it; :meth:`Learner.train`).
PRESENT = "present_before"
CURVE_FILE = "learning_curve.json"  # the learning curve of every learner, one JSON object per point
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class Fitted:
    """What :meth:`Learner.fit` returns: the policy it saved into ``out`` and the facts of its run.

    Attributes:
        policy: the trained policy, on the training layout.
        env_interactions: environment steps taken while training (0 where none).
        curve: the learning curve, one mapping per point.
        info: learner-specific facts for ``metrics.json``.
    """

    policy: Any
    env_interactions: int = 0
    curve: tuple[Mapping[str, Any], ...] = ()
    info: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TrainResult:
    """One trained method.

    Attributes:
        method: the registry name.
        env: the training env.
        seed: the seed it was trained with.
        policy: the trained policy (not serialised; load it with :meth:`Learner.load`).
        evaluation: Monte Carlo evaluation in the MiniGrid env of the training layout.
        curve: the learning curve.
        env_interactions: environment steps taken while training.
        demonstrations: demonstrations used.
        wall_time_s: training time (evaluation excluded).
        info: learner-specific facts.
    """

    method: str
    env: EnvSpec
    seed: int
    policy: Any
    evaluation: EvalResult | None
    curve: tuple[Mapping[str, Any], ...]
    env_interactions: int
    demonstrations: int
    wall_time_s: float
    info: Mapping[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        ev = self.evaluation
        shown = f", success {ev.success_rate:.1%}, return {ev.mean_return:.4f}" if ev is not None else ""
        return (
            f"TrainResult({self.method!r} on {self.env.name}, seed {self.seed}{shown}, "
            f"{self.env_interactions:,} env steps, {self.demonstrations} demos, {self.wall_time_s:.1f} s)"
        )

    def to_dict(self) -> dict:
        """The flat form of ``metrics.json``: the evaluation's fields, then the run's."""
        ev = self.evaluation.to_dict() if self.evaluation is not None else {}
        return {
            **ev,
            "method": self.method,
            "env_id": self.env.name,
            "env": self.env.to_dict(),
            "seed": self.seed,
            "demonstrations": self.demonstrations,
            "env_interactions": self.env_interactions,
            "wall_time_s": self.wall_time_s,
            **dict(self.info),
        }

    @classmethod
    def read(cls, out: str | Path, policy: Any = None) -> TrainResult:
        """The result saved in ``out/metrics.json`` (the curve is not kept there)."""
        from automata.atomic import OutputError

        p = Path(out) / METRICS_FILE
        core = {"method", "env_id", "env", "seed", "demonstrations", "env_interactions", "wall_time_s"}
        why = None
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
            if not isinstance(d, dict) or not core - {"env_id"} <= set(d):
                why = "a field is missing"
        except (OSError, ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError too
            why = f"{type(e).__name__}: {e}"
        if why is not None:
            raise OutputError(f"{p}: not a training result ({why}); remove {Path(out)} to train it again")
        ev_fields = {f.name for f in dataclasses.fields(EvalResult)}
        ev = EvalResult(**{k: d[k] for k in ev_fields}) if ev_fields <= set(d) else None
        info = {k: v for k, v in d.items() if k not in core | ev_fields}
        return cls(
            d["method"],
            EnvSpec.from_dict(d["env"], source=str(Path(out) / METRICS_FILE)),
            d["seed"],
            policy,
            ev,
            (),
            d["env_interactions"],
            d["demonstrations"],
            d["wall_time_s"],
            info,
        )


def _read_run_file(p: Path) -> dict | None:
    """A folder's ``run.json``, None if there is none; :class:`OutputError` naming it when it is
    not a run record (junk, another JSON value, a folder)."""
    from automata.atomic import OutputError

    if not p.exists():
        return None
    d, why = None, "is not a file"
    if p.is_file():
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
            ok = (
                isinstance(d, dict)
                and isinstance(d.get("outputs", []), list)
                and all(isinstance(n, str) for n in d.get("outputs", []))
                and isinstance(d.get(PRESENT, []), list)
            )
            why = None if ok else "not a run record"
            bad = [n for n in d.get(PRESENT, []) if not _entry_name(n)] if ok else []
            if bad:  # names outside the folder: every entry of it would count as the run's
                why = f"lists {bad[0]!r} among the entries there before the run, which is not a name in {p.parent}"
        except (OSError, ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError too
            why = f"not a run record ({type(e).__name__}: {' '.join(str(e).split())})"
    if why is not None:
        raise OutputError(f"{p}: {why}; not writing into {p.parent} (remove it, or choose another --out)")
    return d


def _entry_name(name: Any) -> bool:
    """Whether ``name`` is a plain name of an entry of a run's folder (not ``run.json``)."""
    return isinstance(name, str) and name not in ("", ".", "..", RUN_FILE) and Path(name).name == name


def read_to_resume(
    path: Path,
    read: Callable[[Path], Any],
    what: str = "cannot resume from it",
    way_out: str = "pass --no-resume to start over",
) -> Any:
    """``read(path)`` for a file that a resumed run continues from (a checkpoint, a curve); an
    :class:`~automata.atomic.OutputError` ``"PATH: what (the error); way_out"`` when it is missing
    or was written by something else (truncated, junk)."""
    from automata.atomic import OutputError

    try:
        return read(path)
    except Exception as e:  # zipfile's, torch's, SB3's, json's, csv's: a file this run did not write
        raise OutputError(
            f"{path}: {what} ({type(e).__name__}: {' '.join(str(e).split())[:200]}); {way_out}"
        ) from None


def _record_outputs(out: Path, before: set[str]) -> None:
    """Add the entries of ``out`` that the run created (not in ``before``) to its ``run.json``,
    and drop the journal of what was there before it (:data:`PRESENT`): the list is whole."""
    try:
        stamp = json.loads((out / RUN_FILE).read_text())
        new = set(os.listdir(out)) - before - {RUN_FILE}
    except (OSError, ValueError):
        return
    if new - set(stamp.get("outputs", [])) or PRESENT in stamp:
        stamp["outputs"] = sorted(set(stamp.get("outputs", [])) | new)
        stamp.pop(PRESENT, None)
        write_json_atomic(out / RUN_FILE, stamp)


def _outputs_of(out: Path, old: dict) -> list:
    """The entries a run's ``run.json`` (``old``) says it wrote: those it lists and, when it
    never got to list them (killed: a pool's worker, SIGKILL), every entry that was not in the
    folder when it started (:data:`PRESENT`)."""
    listed = list(old.get("outputs", []))
    if PRESENT not in old:
        return listed
    there = set(old[PRESENT]) | {RUN_FILE}
    return listed + sorted(n for n in os.listdir(out) if n not in there and n not in listed)


def setting(default: Any, help: str, **metadata: Any) -> Any:
    """A documented config field: ``default``, its ``help`` text, bounds checked by
    :func:`validate_fields` (``min``, ``max``: inclusive; ``above``, ``below``: exclusive), a
    ``parse`` function the value is passed through after its type check (it returns the value
    to keep, or raises ``ValueError``), and CLI hints (``aliases``: extra option names; ``flag``:
    a boolean's two forms, ``--on/--off``)."""
    if isinstance(default, (list, dict, set)):
        raise TypeError("config defaults must be immutable (use a tuple)")
    return field(default=default, metadata={"help": help, **metadata})


def _coerce(name: str, typ: Any, value: Any) -> Any:
    """``value`` as the field's type (ints for floats, strings of numbers, lists for tuples), or a
    ``ValueError`` that names the field."""
    import enum
    import math
    import numbers
    import types
    import typing

    import numpy as np

    origin = typing.get_origin(typ)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(typ) if a is not type(None)]
        if value is None and len(args) < len(typing.get_args(typ)):
            return None
        errors = []
        for a in args:
            try:
                return _coerce(name, a, value)
            except ValueError as e:
                errors.append(str(e))
        # every type refused it: say what each would take ("must be X, got v" from each)
        wants = [
            e.split(" must be ", 1)[1].rsplit(", got ", 1)[0]
            for e in errors
            if " must be " in e and ", got " in e
        ]
        if len(wants) == len(errors) > 1:
            raise ValueError(f"{name} must be {' or '.join(dict.fromkeys(wants))}, got {value!r}")
        raise ValueError(errors[-1])
    if origin is typing.Literal:
        if value not in typing.get_args(typ):
            raise ValueError(
                f"{name} must be one of {', '.join(map(str, typing.get_args(typ)))}, got {value!r}"
            )
        return value
    if origin is tuple:
        if isinstance(value, str):
            value = [v for v in value.replace(" ", "").split(",") if v]
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{name} must be a list of integers, got {value!r}")
        return tuple(_coerce(name, int, v) for v in value)
    if typ is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {value!r}")
        return value
    if typ is int:
        if isinstance(value, str) and value.strip().lstrip("-").isdigit() and len(value) < 20:
            value = int(value)
        if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        return int(value)  # numpy's integers too
    if typ is float:
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise ValueError(f"{name} must be a number, got {value!r}") from None
        if (
            isinstance(value, bool | np.bool_)
            or not isinstance(value, numbers.Real)
            or not math.isfinite(value)
        ):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
        return float(value)  # numpy's floats too
    if isinstance(typ, type) and issubclass(typ, enum.Enum):
        try:
            return typ(value)
        except ValueError:
            raise ValueError(
                f"{name} must be one of {', '.join(e.value for e in typ)}, got {value!r}"
            ) from None
    if typ is str and not isinstance(value, str):
        raise ValueError(f"{name} must be a string, got {value!r}")
    return value


def validate_fields(cfg: Any) -> None:
    """Check (and coerce, in place) every field of a frozen config dataclass against its type and
    the bounds (and ``parse``) in its :func:`setting` metadata; ``ValueError`` naming the field
    otherwise."""
    import typing

    hints = typing.get_type_hints(type(cfg))
    for f in dataclasses.fields(cfg):
        v = _coerce(f.name, hints[f.name], getattr(cfg, f.name))
        if "parse" in f.metadata:
            v = f.metadata["parse"](v)
        object.__setattr__(cfg, f.name, v)
        items = v if isinstance(v, tuple) else (v,)
        for x in items:
            if not isinstance(x, (int, float)) or isinstance(x, bool):
                continue
            m = f.metadata
            if "min" in m and x < m["min"]:
                raise ValueError(f"{f.name} must be at least {m['min']}, got {v!r}")
            if "max" in m and x > m["max"]:
                raise ValueError(f"{f.name} must be at most {m['max']}, got {v!r}")
            if "above" in m and not x > m["above"]:
                raise ValueError(f"{f.name} must be more than {m['above']}, got {v!r}")
            if "below" in m and not x < m["below"]:
                raise ValueError(f"{f.name} must be less than {m['below']}, got {v!r}")


class Learner(ABC):
    """A method that learns a policy (see the module docstring).

    Subclasses set ``Config`` (a frozen dataclass), ``summary`` (one line),
    ``uses_demos`` (False for the expert, which learns from the reward), ``multi_layout``
    (True for a learner that learns from demonstrations on several layouts) and ``resumes``
    (True for one whose :meth:`fit` continues from the checkpoints in ``out``), and
    implement :meth:`fit` (and :meth:`learns_from_failures` to be given recorded failures).
    """

    Config: ClassVar[type]
    summary: ClassVar[str] = ""
    uses_demos: ClassVar[bool] = True
    # whether it learns from demonstrations on several layouts (lfd.demos): BC and GAIL over the
    # layouts' observations, synthesis from all their traces; a learner on one layout's model
    # (MCE-IRL) refuses them
    multi_layout: ClassVar[bool] = False
    # whether an interrupted fit continues from its checkpoints in out when run again (the
    # expert, GAIL); the others start over, and a finished run of any learner is read back
    resumes: ClassVar[bool] = False

    def learns_from_failures(self, config: Any) -> bool:
        """Whether :meth:`fit` is given the episodes recorded as failures
        (:func:`lfd.demos.record_failures`); otherwise it gets :meth:`Demos.without_failures`, so
        that no learner imitates a failure by accident. Default False."""
        return False

    def __init__(self, name: str) -> None:
        self.name = name

    @abstractmethod
    def fit(
        self,
        demos: Demos | None,
        env: EnvSpec,
        config: Any,
        seed: int,
        out: Path,
        progress: Progress | None = None,
        resume: bool = True,
    ) -> Fitted:
        """Train on ``env`` from ``demos``, save the policy folder into ``out``, return the run.

        ``resume``: continue from checkpoints in ``out`` where the learner keeps them."""

    def describe(self, config: Any) -> dict:
        """Everything that determines what :meth:`fit` produces (for cache keys)."""
        return dataclasses.asdict(config)

    def stamp(self, config: Any) -> dict:
        """The settings a run in a folder may not change and still continue there (default:
        all of :meth:`describe`; a learner whose budget can grow drops its budget)."""
        return self.describe(config)

    def budget(self, config: Any) -> int | None:
        """The progress bar's total (environment steps, epochs, ...), or None for no bar."""
        return None

    # --- the shared part --------------------------------------------------------------
    def train(
        self,
        demos: Demos | None,
        env: str | EnvSpec,
        config: Any = None,
        seed: int = 0,
        out: str | Path = ".",
        eval_episodes: int = 500,
        progress: Progress | None = None,
        resume: bool = True,
        overwrite: bool = False,
    ) -> TrainResult:
        """Check the demonstrations and ``out``, fit, evaluate, write ``metrics.json``; see the
        module docstring.

        ``out`` may be new, empty, or hold an earlier run of this learner with the same env,
        seed and settings (:meth:`stamp`), which it continues (``resume``) or replaces. A
        folder with another run is refused unless ``overwrite``, which first removes what
        that run wrote (listed in ``run.json``) and nothing else; for a run that was killed before
        it could list them, every entry that was not there when it started (``run.json``'s
        :data:`PRESENT`), which includes a file put there after it was killed.

        Demonstrations on several layouts (:mod:`lfd.demos`) go to learners with
        ``multi_layout`` (BC, GAIL, synthesis); ``env`` must be one of their layouts: the one the
        policy is evaluated on and that its manifest names.

        Raises:
            DemosError: before any training, for missing demonstrations or ones recorded
                on another env, or on several layouts for a learner of one layout's model.
            OutputError: for an ``out`` that may not be written (see above).
        """
        for name, flag in (("resume", resume), ("overwrite", overwrite)):
            if not isinstance(flag, bool):  # overwrite="no" would be true
                raise TypeError(f"{name} must be True or False, got {flag!r}")
        spec = EnvSpec.resolve(env)
        config = config if config is not None else self.Config()
        if self.uses_demos:
            if demos is None or len(demos) == 0:
                raise DemosError(f"{self.name} learns from demonstrations; none were given")
            if demos.n_layouts > 1 and not self.multi_layout:
                raise DemosError(
                    f"{self.name} learns on one layout's model, and these demonstrations span "
                    f"{demos.n_layouts} layouts; give it demonstrations of one layout"
                )
            if demos.n_layouts > 1:
                demos = demos.with_env(spec)  # DemosError where spec is none of their layouts
            elif demos.env.sha256 != spec.sha256:
                raise DemosError(f"demonstrations recorded on {demos.env.name}, not {spec.name}")
            if demos.failure_episodes and not self.learns_from_failures(config):
                n_failed = len(demos.failure_episodes)
                if n_failed == len(demos):
                    raise DemosError(
                        f"{self.name} does not learn from recorded failures, and all {n_failed} "
                        "demonstrations given are recorded failures"
                    )
                log.info(
                    "%s: %d recorded failures set aside (it does not learn from them)", self.name, n_failed
                )
                demos = demos.without_failures()
        out, resume, before = self._claim(Path(out), spec, config, seed, resume, overwrite)
        t0 = time.perf_counter()
        try:
            fitted = self.fit(demos if self.uses_demos else None, spec, config, seed, out, progress, resume)
            wall = time.perf_counter() - t0
            ev = (
                evaluate(fitted.policy, spec, episodes=eval_episodes, seed=10_000 + seed)
                if eval_episodes
                else None
            )
        except BaseException:
            # An interrupted (or failed) run's checkpoints are its outputs too, in training or in
            # the evaluation after it: a later --overwrite removes them, so that no other run
            # resumes from them. (A run killed at once leaves run.json's journal, PRESENT.)
            try:
                _record_outputs(out, before)
            except Exception:  # a full disk, say: the interrupt (or the error) is what to report
                log.debug("could not record the outputs of the stopped run in %s", out, exc_info=True)
            raise
        res = TrainResult(
            method=self.name,
            env=spec,
            seed=seed,
            policy=fitted.policy,
            evaluation=ev,
            curve=tuple(fitted.curve),
            env_interactions=int(fitted.env_interactions),
            demonstrations=len(demos) if (self.uses_demos and demos is not None) else 0,
            wall_time_s=wall,
            info={"config": self.describe(config), **dict(fitted.info)},
        )
        write_json_atomic(out / CURVE_FILE, [dict(p) for p in res.curve])
        write_json_atomic(out / METRICS_FILE, res.to_dict())
        _record_outputs(out, before)
        return res

    def _claim(self, out: Path, spec: EnvSpec, config: Any, seed: int, resume: bool, overwrite: bool):
        """Check ``out`` (see :meth:`train`) and write its ``run.json``, with the journal of the
        entries that are not this run's (:data:`PRESENT`); returns ``(out, resume, known)``:
        ``known``, the entries there before this run and those an earlier run of it listed (the
        run's new entries are the others)."""
        from automata.atomic import OutputError, check_output_dir

        stamp = {
            "method": self.name,
            "learner": f"{type(self).__module__}:{type(self).__name__}",
            "env": spec.name,
            "env_sha256": spec.sha256,
            "seed": seed,
            "settings": json.loads(json.dumps(self.stamp(config), default=str)),
        }
        check_output_dir(
            out, f"outputs of {'an' if self.name[:1] in 'aeiou' else 'a'} {self.name} run", RUN_FILE
        )
        old = _read_run_file(out / RUN_FILE)
        outputs: list[str] = []
        present: list[str] | None = None  # what was there before this run (and those it resumes)
        if old is not None:
            same = {k: v for k, v in old.items() if k not in ("outputs", PRESENT)} == stamp
            if not same and not overwrite:
                raise OutputError(
                    f"{out}: holds a {old.get('method')} run on {old.get('env')} with seed {old.get('seed')} "
                    "and other settings; pass --overwrite (overwrite=True in Python) to replace it, or "
                    "choose another --out"
                )
            if not same:
                for name in _outputs_of(out, old):
                    if not _entry_name(name):
                        raise OutputError(
                            f"{out / RUN_FILE}: lists {name!r} among its outputs, which is not a file of "
                            f"{out}; not removing anything (remove the folder yourself, or choose another --out)"
                        )
                for name in _outputs_of(out, old):
                    target = out / name
                    if target.is_dir() and not target.is_symlink():
                        shutil.rmtree(target)
                    elif target.exists():
                        target.unlink()
                resume = False
            else:
                outputs = list(old.get("outputs", []))
                present = old.get(PRESENT)  # a run stopped before it listed its outputs: its journal
        out.mkdir(parents=True, exist_ok=True)
        if present is None:
            present = sorted(n for n in os.listdir(out) if n != RUN_FILE and n not in outputs)
        write_json_atomic(out / RUN_FILE, {**stamp, "outputs": outputs, PRESENT: present})
        return out, resume, set(present) | set(outputs)

    def load(self, out: str | Path) -> LoadedPolicy:
        """The policy :meth:`train` saved in ``out``, with its manifest."""
        return load(out)

    def policy_for(self, out: str | Path, env: str | EnvSpec) -> Placed:
        """The policy to run on ``env`` (see :func:`lfd.policies.policy_for_env`)."""
        return policy_for_env(self.load(out), env)


# --- the registry --------------------------------------------------------------------
@dataclass(frozen=True)
class Entry:
    """A registered method: a learner and the config settings of this entry."""

    name: str
    target: str | type[Learner]
    settings: Mapping[str, Any] = field(default_factory=dict)

    def learner(self) -> Learner:
        cls = self.target
        if isinstance(cls, str):
            module, attr = cls.split(":")
            cls = getattr(importlib.import_module(module), attr)
        return cls(self.name)

    def config(self, **overrides: Any) -> Any:
        """The learner's config with this entry's settings, then ``overrides``."""
        learner = self.learner()
        try:
            return learner.Config(**{**self.settings, **overrides})
        except TypeError as e:
            names = ", ".join(f.name for f in dataclasses.fields(learner.Config))
            raise ValueError(f"{self.name}: {e} (settings: {names})") from None


_REGISTRY: dict[str, Entry] = {}
_plugins_loaded = False


def register(name: str, target: str | type[Learner], **settings: Any) -> Entry:
    """Register a method under ``name`` (replacing an entry of that name)."""
    entry = Entry(name, target, dict(settings))
    _REGISTRY[name] = entry
    return entry


def _load_plugins() -> None:
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for mod in filter(None, (m.strip() for m in os.environ.get("LFD_PLUGINS", "").split(","))):
        importlib.import_module(mod)


def get(name: str) -> Entry:
    """The entry of a method; ``KeyError`` naming the known methods otherwise."""
    _load_plugins()
    if name not in _REGISTRY:
        raise KeyError(f"unknown method {name!r}; known: {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def names() -> list[str]:
    """The registered methods, in registration order."""
    _load_plugins()
    return list(_REGISTRY)
