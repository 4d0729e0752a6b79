"""A task: a layout plus a ground-truth task automaton (a DFA over label names), with the
layouts it should transfer to and where its demonstrations start.

**Satisfaction.** An episode satisfies the task when the DFA accepts its trace, the labels
``L(s_0) .. L(s_T)`` of the cells visited (:mod:`automata.traces`), which ends where the episode
ends: at a terminal cell (goal, lava, a legend's terminal letter) or at the time limit ``H``.
``P(task)`` is the probability of that (:func:`lfd.tasks.task_stats` computes it exactly).

**The file format** (JSON, ``"format": "lfd-task"``, version 1)::

    {"format": "lfd-task", "version": 1,
     "name": "drying",
     "description": "reach recharge, never lava; dry off on carpet after water",
     "env": "LavaComparison",
     "dfa": {"format": "lfd-dfa", "version": 1, ...},
     "transfer": ["AlternateLavaComparisonWide", {"map": "#####\\n#>.G#\\n#####"}],
     "demo_starts": {"random_fraction": 0.5}}

* ``env`` and each ``transfer`` entry: an env id, a built-in layout's name or a layout file
  (relative to the task file's folder), with an optional ``?slip=..&slip_forward=..&max_steps=..``;
  or an object ``{"map": TEXT, "name": NAME, "slip": .., "slip_forward": .., "max_steps": ..}`` whose
  map is the layout's text, legend included (:meth:`envs.Layout.to_text`; every key but ``map``
  optional), or an :meth:`envs.EnvSpec.to_dict` (what :meth:`Task.to_dict` writes, so a saved
  task holds its maps and does not depend on other files).
* ``dfa``: a DFA (:mod:`automata.dfa`, with ``"*"`` for labels outside its alphabet), inline or
  the path of a DFA file.
* ``transfer`` (optional): the layouts to evaluate on without retraining.
* ``demo_starts`` (optional, :class:`lfd.demos.Starts`): the fraction of demonstrations that start
  in a uniformly random non-terminal state (default 0: all at the layout's start). Evaluation
  always starts at the layout's start.

Bad files fail with one :class:`TaskError` naming the file, the field (or the JSON line) and the
reason; a DFA label that no layout of the task has (a typo, most likely; the format's own
``empty``, ``atGoal`` and ``lava`` excepted) is one of them.

**Built-in tasks** (:data:`BUILTIN_TASKS`, :func:`get_task`):

* ``avoid``: today's task on ``DistShift1``: reach ``atGoal``, never ``lava``
  (:func:`automata.dfa.avoid_until_goal`); transfer to ``DistShift2`` and ``DistShift3``.
* ``drying``: the drying-off task of Vazquez-Chanlatte et al. (NeurIPS 2018) on wombats'
  ``LavaComparison`` (:data:`envs.layouts.LAVA_COMPARISON`): reach ``recharge``, never ``lava``, and
  after ``water`` dry off on ``carpet`` before recharging (:func:`automata.dfa.drying_off`);
  transfer to ``AlternateLavaComparisonWide`` and ``AlternateLavaComparisonNarrow``; half of the
  demonstrations start at random, so that some get wet and dry off (from the layout's start the
  optimal route never touches water).
* ``waypoints``: visit ``a``, then ``b``, then ``atGoal``, never ``lava``
  (:func:`automata.dfa.ordered_visits`) on ``Waypoints``; transfer to ``WaypointsLava``.

**What was checked in wombats** (``watakandai/wombats``, ``wombats/systems/minigrid.py``, the
version with ``AlternateLavaComparison``): ``LavaComparison(drying_off_task=True)`` is 10x10, the
agent at (3, 5) facing east (``agent_start_dir=0``); green floor ("recharge") at (1, 1), (1, 8),
(8, 8) and, with the drying-off task, (8, 1); lava at (1..2, 3..4), (7..8, 3..4), (1, 7), (2, 7),
(2, 8), (7, 7), (8, 7), (7, 8); water at (4..5, 3..6); carpet at (3..6, 1) and (3..6, 8). That is the
issue's map cell for cell (a test checks the cells). The two bottom recharge cells are walled in
by lava there too, so only the top two can be reached. wombats' manual specification
``config/PDFA_seshia_paper_reproduction.yaml`` has three states: ``q0`` (dry) stays on empty, goes
to ``q2`` on water and to the final ``q1`` on green floor; ``q2`` (wet) returns to ``q0`` on carpet,
stays on empty and water, and has no green-floor transition (recharging wet is rejected); lava has
no transition anywhere. Its DFA ``config/DFA_seshia_paper_reproduction_with_safety.yaml`` keeps the
dry state on every symbol but water (carpet included) and is a bounded variant: after water the
agent must reach carpet within ten steps. The DFA here is the unbounded reading, carpet keeping
the dry state dry. The other differences: recharge and lava are terminal (in wombats green floor is
not, and an episode has ``4 * width * height`` steps; here ``max_steps = 100``). ``AlternateLavaComparison``
is translated from ``_gen_grid`` (``narrow=False``: 20x13; ``narrow=True``: 20x9 with its carpet and
recharge cells on the outer wall column, kept here as alcoves of a 21x9 map; see
:data:`envs.layouts.ALTERNATE_LAVA_COMPARISON_NARROW`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from automata import PDFAError
from automata.atomic import write_json_atomic
from automata.dfa import DFA, avoid_until_goal, drying_off, ordered_visits
from automata.jsonfile import loads
from envs import EnvSpec, LabelMemory, LayoutError, TabularMDP, parse_layout
from envs.layouts import LABEL_EMPTY, LABEL_GOAL, LABEL_LAVA
from envs.spec import DEFAULTS, parse_dynamics
from lfd.demos import DemosError, Starts

FORMAT_NAME, FORMAT_VERSION = "lfd-task", 1


class TaskError(ValueError):
    """A missing or malformed task; the message names the file, the field and the reason."""


@dataclass(frozen=True)
class Task:
    """A layout and its ground-truth task automaton (see the module docstring).

    Attributes:
        name: the task's name.
        env: the training env (layout and dynamics).
        dfa: the task automaton over label names.
        transfer: envs to evaluate on without retraining.
        demo_starts: where demonstrations start (evaluation starts at the layout's start).
        description: one line for people.
    """

    name: str
    env: EnvSpec
    dfa: DFA
    transfer: tuple[EnvSpec, ...] = ()
    demo_starts: Starts = field(default_factory=Starts)
    description: str = ""

    def __repr__(self) -> str:
        tr = ", ".join(e.short_name for e in self.transfer)
        return f"Task({self.name!r} on {self.env.short_name}, DFA of {self.dfa.n_states} states, transfer [{tr}])"

    @property
    def envs(self) -> tuple[EnvSpec, ...]:
        """The training env, then the transfer envs."""
        return (self.env, *self.transfer)

    def dfa_for(self, mdp: TabularMDP) -> DFA:
        """The DFA over ``mdp``'s labels too (labels it does not name go where its ``"*"`` sends
        them), as synthesis on that layout needs it (:meth:`automata.dfa.DFA.over`)."""
        return self.dfa.over(mdp.labels)

    def memory(self, mdp: TabularMDP | None = None) -> LabelMemory:
        """The DFA as a :class:`envs.LabelMemory` (one-hot state features, its accepting states)."""
        return task_memory(self.dfa if mdp is None else self.dfa_for(mdp))

    # --- files ---------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "name": self.name,
            "description": self.description,
            "env": self.env.to_dict(),
            "dfa": self.dfa.to_dict(),
            "transfer": [e.to_dict() for e in self.transfer],
        }
        if self.demo_starts.random_fraction > 0:
            d["demo_starts"] = self.demo_starts.to_dict()
        return d

    def save(self, path: str | Path) -> None:
        write_json_atomic(path, self.to_dict())

    @classmethod
    def from_dict(cls, d: Any, source: str = "<dict>", base: Path | None = None) -> Task:
        """Read :meth:`to_dict` (or a hand-written task, see the module docstring); files named
        in it are relative to ``base``."""
        if not isinstance(d, dict) or d.get("format") != FORMAT_NAME:
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            raise TaskError(f"{source}: not a task file (format {got!r}, expected {FORMAT_NAME!r})")
        if d.get("version") != FORMAT_VERSION:
            raise TaskError(
                f"{source}: unsupported task format version {d.get('version')!r} (this reads {FORMAT_VERSION})"
            )
        unknown = set(d) - {
            "format",
            "version",
            "name",
            "description",
            "env",
            "dfa",
            "transfer",
            "demo_starts",
        }
        if unknown:
            raise TaskError(f"{source}: unknown field {sorted(unknown)[0]!r}")
        for key in ("name", "env", "dfa"):
            if key not in d:
                raise TaskError(f"{source}: missing field {key!r}")
        if not isinstance(d["name"], str) or not d["name"]:
            raise TaskError(f"{source}: name: expected a non-empty string, got {d['name']!r}")
        env = _env(d["env"], f"{source}: env", base)
        dfa = _dfa(d["dfa"], f"{source}: dfa", base)
        transfer = d.get("transfer", [])
        if not isinstance(transfer, list):
            raise TaskError(f"{source}: transfer: expected a list of envs, got {type(transfer).__name__}")
        tr = tuple(_env(e, f"{source}: transfer[{i}]", base) for i, e in enumerate(transfer))
        starts = d.get("demo_starts") or {}
        if not isinstance(starts, dict) or set(starts) - {"random_fraction"}:
            raise TaskError(f"{source}: demo_starts: expected {{'random_fraction': f}}, got {starts!r}")
        try:
            frac = float(starts.get("random_fraction", 0.0))
            demo_starts = Starts(frac)
        except (TypeError, ValueError, DemosError) as e:
            raise TaskError(f"{source}: demo_starts: {e}") from None
        task = cls(d["name"], env, dfa, tr, demo_starts, str(d.get("description", "")))
        seen: set[str] = set()
        for i, e in enumerate(task.envs):
            where = "env" if i == 0 else f"transfer[{i - 1}]"
            labels = set(e.mdp().labels)
            seen |= labels
            if not labels & set(dfa.alphabet):
                raise TaskError(
                    f"{source}: {where}: the layout's labels {sorted(labels)} share none with the DFA's "
                    f"alphabet {list(dfa.alphabet)}"
                )
        # A label that no layout of the task has and that is not one of the layout format's own
        # (empty, atGoal, lava: a generic "never lava" on a layout without lava is fine) is a typo.
        known = seen | {LABEL_EMPTY, LABEL_GOAL, LABEL_LAVA}
        unknown = [x for x in dfa.alphabet if x not in known]
        if unknown:
            raise TaskError(
                f"{source}: dfa: unknown label {unknown[0]!r}: no layout of the task has it "
                f"(their labels: {', '.join(sorted(seen))})"
            )
        return task

    @classmethod
    def load(cls, path: str | Path) -> Task:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as e:
            raise TaskError(f"{p}: cannot read the task: {e.strerror or e}") from None
        except UnicodeDecodeError as e:
            raise TaskError(f"{p}: not a UTF-8 text file (byte {e.start})") from None
        try:
            d = loads(text)
        except json.JSONDecodeError as e:
            raise TaskError(f"{p}: line {e.lineno}, column {e.colno}: not JSON ({e.msg})") from None
        except (ValueError, RecursionError) as e:  # a key given twice, a huge integer, deep nesting
            raise TaskError(f"{p}: {e or type(e).__name__}") from None
        return cls.from_dict(d, source=str(p), base=p.parent)


def _env(e: Any, where: str, base: Path | None) -> EnvSpec:
    try:
        if isinstance(e, str):
            name, _, query = e.partition("?")
            path = (base / name) if base is not None and not Path(name).is_absolute() else Path(name)
            target: Any = str(path) if base is not None and path.exists() else name
            return EnvSpec.resolve(target, **(parse_dynamics(query, e) if query else {}))
        if isinstance(e, dict) and "layout_sha256" in e:
            return EnvSpec.from_dict(e, source=where)
        if isinstance(e, dict):
            extra = set(e) - {"map", "name", "slip", "slip_forward", "max_steps"}
            if extra or "map" not in e:
                raise TaskError(
                    f"{where}: expected {{'map': TEXT, 'name', 'slip', 'slip_forward', 'max_steps'}}, "
                    f"got the keys {sorted(e)}"
                )
            lay = parse_layout(str(e["map"]), name=str(e.get("name") or "<task layout>"))
            dyn = {k: e[k] for k in ("slip", "slip_forward", "max_steps") if k in e}
            query = "&".join(f"{k}={v}" for k, v in dyn.items())
            return EnvSpec.resolve(lay, **{**DEFAULTS, **parse_dynamics(query, where)})
    except LayoutError as err:
        raise TaskError(f"{where}: {err}") from None
    raise TaskError(f"{where}: expected an env name, a layout file or {{'map': ...}}, got {type(e).__name__}")


def _dfa(d: Any, where: str, base: Path | None) -> DFA:
    try:
        if isinstance(d, str):
            p = Path(d) if base is None or Path(d).is_absolute() else base / d
            return DFA.load(p)
        return DFA.from_dict(d, source=where)
    except PDFAError as e:
        raise TaskError(f"{where}: {e}" if isinstance(d, str) else str(e)) from None


def task_memory(dfa: DFA) -> LabelMemory:
    """A DFA as a :class:`envs.LabelMemory`: one memory state per DFA state plus a rejecting sink
    for labels outside its alphabet when it has no ``"*"``; features one-hot over the DFA's own
    states (the sink reads as the all-zero vector); ``accepting`` its accepting states."""
    Q, K = dfa.n_states, len(dfa.alphabet)
    other = dfa.other
    if other is None:
        delta = np.concatenate([dfa.delta, np.full((Q, 1), Q, dtype=np.int64)], axis=1)
        delta = np.concatenate([delta, np.full((1, K + 1), Q, dtype=np.int64)])
        acc = np.concatenate([dfa.accepting, [False]])
        feats = np.concatenate([np.eye(Q, dtype=np.float32), np.zeros((1, Q), dtype=np.float32)])
    else:
        delta = np.concatenate([dfa.delta, other[:, None]], axis=1)
        acc = dfa.accepting.copy()
        feats = np.eye(Q, dtype=np.float32)
    return LabelMemory(tuple(dfa.alphabet), delta.astype(np.int64), dfa.q0, feats, "task", acc)


def _avoid() -> Task:
    return Task(
        "avoid",
        EnvSpec.resolve("SlipperyDistShift1-v0"),
        avoid_until_goal("atGoal", ("lava",)),
        (EnvSpec.resolve("SlipperyDistShift2-v0"), EnvSpec.resolve("SlipperyDistShift3-v0")),
        description="reach atGoal, never lava (the workbench's first task)",
    )


def _drying() -> Task:
    return Task(
        "drying",
        EnvSpec.resolve("LavaComparison"),
        drying_off("recharge", "water", "carpet", ("lava",)),
        (EnvSpec.resolve("AlternateLavaComparisonWide"), EnvSpec.resolve("AlternateLavaComparisonNarrow")),
        Starts(0.5),
        "reach recharge, never lava; after stepping in water, dry off on carpet before recharging",
    )


def _waypoints() -> Task:
    return Task(
        "waypoints",
        EnvSpec.resolve("Waypoints"),
        ordered_visits(("a", "b"), "atGoal", ("lava",)),
        (EnvSpec.resolve("WaypointsLava"),),
        description="visit a, then b, then atGoal; never lava",
    )


BUILTIN_TASKS = {"avoid": _avoid, "drying": _drying, "waypoints": _waypoints}


def get_task(name_or_path: str | Task) -> Task:
    """A built-in task by name (:data:`BUILTIN_TASKS`) or a task file."""
    if isinstance(name_or_path, Task):
        return name_or_path
    if name_or_path in BUILTIN_TASKS:
        return BUILTIN_TASKS[name_or_path]()
    p = Path(name_or_path)
    if p.exists():
        return Task.load(p)
    raise TaskError(f"{name_or_path}: not a built-in task ({', '.join(BUILTIN_TASKS)}) nor a task file")
