"""Specification learning plus synthesis, as a learner.

Training learns a PDFA from the demonstrations' label traces (:func:`automata.learn_pdfa`,
ALERGIA by default; with ``learn_from="both"``, ``alergia-negative`` learns from the
demonstrations that reached the goal and is forbidden to accept the ones that did not, such as
the failures of :func:`lfd.demos.record_failures`) and synthesises a controller on the training
layout's model
(:func:`synthesis.synthesize`). On another layout the learner *replans*: it composes the
same PDFA with that layout's model and synthesises again (the policy's manifest says
``transfer: replan``). The saved folder holds ``spec.json`` (the PDFA) and
``policy.json`` (the product policy, with its manifest inside).

Demonstrations on several layouts (:func:`lfd.demos.record_layout_demos`) give one PDFA learned
from the traces of all of them; the controller is synthesised on the training env (one of those
layouts) and replanned on every other layout, as for demonstrations of one layout.

With ``stutter > 0`` the PDFA is learned from the traces with repeated labels collapsed and then
made to repeat its last label with that probability (:meth:`automata.PDFA.with_stutter`): a
specification of the order of the labels, not of how long each lasts, which carries to layouts
whose routes are longer or shorter (measured in :mod:`lfd.experiments.tasks`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from automata import PDFA, Algo, learn_pdfa
from automata.atomic import write_json_atomic
from automata.learn import NEGATIVE, NEGATIVE_NAMES, PARAMETERLESS
from envs import EnvSpec
from lfd.demos import DemosError
from lfd.learners.base import Fitted, Learner, setting, validate_fields
from lfd.policies import MANIFEST_FILE, PolicyManifest, Transfer

log = logging.getLogger(__name__)
SPEC_FILE, POLICY_FILE = "spec.json", "policy.json"
SPECS = ("learned", "no-lava-until-goal", "universal")


def planning_spec(base: PDFA, spec: str, smooth: float, labels) -> PDFA:
    """The PDFA synthesis plans with on a layout with ``labels``: the hand-written
    ``no-lava-until-goal`` is built over those labels; any other spec is ``base``, with unseen
    labels smoothed in when ``smooth > 0`` (:meth:`automata.PDFA.with_unseen`)."""
    from automata.dfa import no_lava_until_goal

    pdfa = no_lava_until_goal(labels).to_pdfa() if spec == "no-lava-until-goal" else base
    return pdfa.with_unseen(labels, smooth) if smooth > 0 else pdfa


def learn_stuttered(
    traces,
    mdp,
    rho: float,
    algo: Algo = Algo.alergia,
    eps: float | str | None = None,
    rejected=None,
    search=None,
) -> PDFA:
    """A PDFA of the order of the labels: learned from ``traces`` (and ``rejected``, for the
    learners of rejected traces) with repeated labels collapsed (:func:`automata.collapse_repeats`),
    then every non-terminal label of ``mdp`` may repeat with probability ``rho``
    (:meth:`automata.PDFA.with_stutter`; a terminal label ends the episode). A trace whose collapsed
    form has probability 0 has probability 0 too, so every rejected trace gets 0; a rejected
    trace that collapses to an accepted one's collapsed form raises ``ValueError``, as the two
    cannot be told apart then. ``eps`` as :func:`automata.learn_pdfa`'s (None: the learner's
    default), ignored for ``edsm`` and ``dfasat``, which have none; ``search``: ``edsm-search``'s
    (:class:`automata.SearchConfig`; with ``lr=True`` ``eps`` must be None)."""
    from automata import collapse_repeats

    terminal = {mdp.labels[i] for i in np.unique(mdp.label_of[mdp.terminal])}
    collapsed = [collapse_repeats(t) for t in traces]
    collapsed_rejected = [collapse_repeats(t) for t in rejected] if rejected else None
    if collapsed_rejected:
        accepted = {tuple(c): t for c, t in zip(collapsed, traces, strict=True)}
        for c, t in zip(collapsed_rejected, rejected, strict=True):
            if tuple(c) in accepted:
                raise ValueError(
                    f"with stutter, the rejected trace {list(t)} and the accepted trace "
                    f"{list(accepted[tuple(c)])} both collapse to {c}, so no spec of the labels' order "
                    "can accept one and reject the other; learn without stutter"
                )
    pdfa = learn_pdfa(
        collapsed,
        algo=algo,
        eps=None if algo in PARAMETERLESS else eps,
        rejected=collapsed_rejected,
        search=search,
    )
    return pdfa.with_stutter(rho, [x for x in pdfa.alphabet if x not in terminal])


def parse_horizon(value) -> int | str:
    """``episode`` (the model's horizon), ``unbounded``, or a number of steps ``>= 1``."""
    if isinstance(value, str) and value.strip().isdigit():
        value = int(value)
    if isinstance(value, bool) or not (
        value in ("episode", "unbounded") or (isinstance(value, int) and value >= 1)
    ):
        raise ValueError(f"horizon must be 'episode', 'unbounded' or a number of steps >= 1, got {value!r}")
    return value


def time_objective(time_delta: float | None, time_weight: float | None):
    """The :mod:`synthesis.tradeoff` objective of the two settings (at most one may be set)."""
    from synthesis import Lexicographic, Weighted

    if time_delta is not None and time_weight is not None:
        raise ValueError("give time_delta (lexicographic) or time_weight (weighted), not both")
    if time_delta is not None:
        return Lexicographic(float(time_delta))
    if time_weight is not None:
        return Weighted(float(time_weight))
    return None


#: SynthesisConfig.eps's default (ALERGIA's usual confidence).
EPS_DEFAULT = 0.05

#: Settings added after comparisons had cached runs, with their defaults (:meth:`Synthesis.describe`).
LATE_SETTINGS = {"search_sinks": False, "search_lr": False}


@dataclass(frozen=True)
class SynthesisConfig:
    """Settings of specification learning and synthesis."""

    objective: str = setting("likelihood", "likelihood or reach (see synthesis.product)")
    algo: Algo = setting(Algo.alergia, "the PDFA learner")
    eps: float | str = setting(
        EPS_DEFAULT,
        "ALERGIA's Hoeffding-test confidence (smaller merges more), or auto: chosen by 5-fold held-out "
        "likelihood of the training traces (automata.select_eps; never by transfer). The default is "
        "fixed: on near-identical demonstrations auto keeps the prefix tree, a chain of one length "
        "that other layouts cannot satisfy (the synthesis-reach-auto row shows it). edsm and dfasat "
        "have none, nor has edsm-search with search_lr: a value other than the default is an error "
        "(the default itself is not used)",
        above=0,
        max=2,
    )
    horizon: int | str = setting(
        "episode", "step bound: episode (the env's max_steps), unbounded, or a number of steps"
    )
    time_delta: float | None = setting(
        None,
        "value time: the fastest policy within this of the best probability (lexicographic)",
        min=0,
        max=1,
    )
    time_weight: float | None = setting(
        None, "value time: maximise P + weight * return of accepted runs", min=0
    )
    spec: str = setting(
        "learned",
        "learned (from the traces), or a hand-written baseline: no-lava-until-goal (over the layout's "
        "labels) or universal (any trace over the demonstrations' labels)",
    )
    smooth: float = setting(
        0.0,
        "probability mass given to labels the spec has never seen (skipped, not forbidden); 0: off",
        min=0,
        below=1,
    )
    learn_from: str = setting(
        "accepted",
        "accepted: the demonstrations that reached the goal (a run that slid into lava is a rejected "
        "trace, not a specification); all: every demonstration; both: the ones that reached the goal "
        "as accepted traces and the others as rejected ones (algo alergia-negative, edsm, edsm-hoeffding, "
        "edsm-search or dfasat)",
    )
    stutter: float = setting(
        0.0,
        "learn from traces with repeated labels collapsed, then let every state repeat its last label "
        "with this probability: the spec keeps the order of the labels, not their durations; 0: off",
    )
    search_sinks: bool = setting(
        False,
        "algo edsm-search only: every run of its search keeps the states no accepted trace reaches "
        "(rejecting sinks) out of its merges (automata.SearchConfig.sinks; lfd spec learn --sinks)",
    )
    search_lr: bool = setting(
        False,
        "algo edsm-search only: every run of its search is edsm-lr's, a likelihood-ratio test "
        "instead of the Hoeffding test (automata.SearchConfig.lr; lfd spec learn --lr); eps then "
        "has no use and must stay the default. With search_sinks (--search-sinks), the learner that "
        "meets the check on the most generated targets (README)",
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if isinstance(self.eps, str) and self.eps != "auto":
            raise ValueError(f"eps must be a number in (0, 2] or auto, got {self.eps!r}")
        if not 0.0 <= self.stutter < 1.0:
            raise ValueError(f"stutter must be in [0, 1), got {self.stutter}")
        if self.spec not in SPECS:
            raise ValueError(f"spec must be one of {', '.join(SPECS)}, got {self.spec!r}")
        if not 0.0 <= self.smooth < 1.0:
            raise ValueError(f"smooth must be in [0, 1), got {self.smooth}")
        if self.learn_from not in ("accepted", "all", "both"):
            raise ValueError(f"learn_from must be accepted, all or both, got {self.learn_from!r}")
        if (self.learn_from == "both") != (Algo(self.algo) in NEGATIVE) and self.spec == "learned":
            raise ValueError(
                f"learn_from=both needs algo={NEGATIVE_NAMES}, the learners of rejected traces, and "
                f"they need learn_from=both (got learn_from={self.learn_from}, algo={Algo(self.algo).value})"
            )
        if Algo(self.algo) in PARAMETERLESS and self.eps != EPS_DEFAULT:
            raise ValueError(
                f"eps={self.eps!r}: algo {Algo(self.algo).value} has no parameter (eps is ALERGIA's and MDI's)"
            )
        for name in ("search_sinks", "search_lr"):
            if getattr(self, name) and Algo(self.algo) is not Algo.edsm_search:
                raise ValueError(f"{name} is an option of algo edsm-search, not {Algo(self.algo).value}")
        if self.search_lr and self.eps != EPS_DEFAULT:
            raise ValueError(
                f"eps={self.eps!r} is the level of edsm-search's Hoeffding test, which search_lr replaces; "
                "give one of them"
            )
        from synthesis import Objective

        object.__setattr__(self, "objective", Objective(self.objective).value)
        object.__setattr__(self, "algo", Algo(self.algo))
        object.__setattr__(self, "horizon", parse_horizon(self.horizon))
        time_objective(self.time_delta, self.time_weight)  # validates

    @property
    def time(self):
        return time_objective(self.time_delta, self.time_weight)

    @property
    def search(self):
        """``edsm-search``'s :class:`automata.SearchConfig` (None for the other learners)."""
        from automata import SearchConfig

        if self.algo is not Algo.edsm_search:
            return None
        return SearchConfig(sinks=self.search_sinks, lr=self.search_lr)

    @property
    def learn_eps(self):
        """The ``eps`` given to the learner: None where it has none (``edsm``, ``dfasat``, and
        ``edsm-search`` with ``search_lr``)."""
        return None if self.algo in PARAMETERLESS or self.search_lr else self.eps


def product_manifest(
    method: str, env: EnvSpec, objective: str, horizon, time=None, spec: str = "learned", smooth: float = 0.0
) -> PolicyManifest:
    """A product policy's manifest; the objective, ``horizon``, ``time``, ``spec`` and ``smooth``
    are kept so a replanning on another layout solves the same problem there."""
    t = None if time is None else {"kind": type(time).__name__, **dataclasses.asdict(time)}
    return PolicyManifest.make(
        method,
        "product",
        "",
        env,
        "labels",
        transfer=Transfer.replan,
        objective=objective,
        horizon=horizon,
        time=t,
        spec=spec,
        smooth=smooth,
    )


class Synthesis(Learner):
    """A PDFA learned from the label traces, composed with the model, solved by value iteration."""

    Config = SynthesisConfig
    summary = "a PDFA learned from the label traces, then synthesis on the product with the model"
    multi_layout = True  # one PDFA from the traces of every layout; it replans on each

    def describe(self, config: SynthesisConfig) -> dict:
        """:meth:`Learner.describe` without the settings added after runs were cached
        (:data:`LATE_SETTINGS`) where they have their defaults, which change nothing: the cache
        folders and run stamps of earlier runs stay theirs."""
        d = super().describe(config)
        for name, default in LATE_SETTINGS.items():
            if d.get(name) == default:
                del d[name]
        return d

    def learns_from_failures(self, config: SynthesisConfig) -> bool:
        """Recorded failures are rejected traces for ``learn_from="both"``; otherwise they are set
        aside (``learn_from="all"`` means every demonstration, not every recorded failure)."""
        return config.learn_from == "both"

    def fit(
        self, demos, env: EnvSpec, config: SynthesisConfig, seed: int, out: Path, progress=None, resume=True
    ):
        from automata.dfa import universal
        from synthesis import synthesize

        t0 = time.perf_counter()
        traces = demos.traces if config.learn_from == "all" else demos.accepted_traces
        rejected = []
        if config.learn_from == "both":
            rejected = [t for t, ok in zip(demos.labels, demos.accepted) if not ok]
            if not rejected and config.spec == "learned":
                log.warning(
                    "none of the %d demonstrations failed: %s",
                    len(demos),
                    f"{config.algo.value} learns one state"
                    if config.algo in PARAMETERLESS
                    else f"{config.algo.value} learns from the accepted ones alone",
                )
        if not traces:
            raise DemosError(
                f"none of the {len(demos)} demonstrations reached the goal; nothing to learn a spec from"
            )
        if config.spec == "universal":
            base = universal(sorted({x for t in traces for x in t})).to_pdfa()
        elif config.spec == "learned" and config.stutter > 0:
            base = learn_stuttered(
                traces,
                env.mdp(),
                config.stutter,
                algo=config.algo,
                eps=config.learn_eps,
                rejected=rejected,
                search=config.search,
            )
        elif config.spec == "learned":
            base = learn_pdfa(
                traces,
                algo=config.algo,
                eps=config.learn_eps,
                rejected=rejected or None,
                search=config.search,
            )
        else:
            base = None
        learn_s = time.perf_counter() - t0
        mdp = env.mdp()
        pdfa = planning_spec(base, config.spec, config.smooth, mdp.labels)
        (base or pdfa).save(out / SPEC_FILE)
        syn = synthesize(mdp, pdfa, config.objective, horizon=config.horizon, env=env.name, time=config.time)
        pol = syn.policy
        pol.name = self.name
        if base is not None and base is not pdfa:
            pol.meta["source_pdfa"] = base.to_dict()  # replanning smooths the spec itself, not this
        manifest = product_manifest(
            self.name, env, config.objective, config.horizon, config.time, config.spec, config.smooth
        )
        pol.manifest = manifest.to_dict()
        pol.save(out / POLICY_FILE)
        # The folder is a policy folder too, so `lfd evaluate OUT` works like for every learner.
        write_json_atomic(out / MANIFEST_FILE, dataclasses.replace(manifest, file=POLICY_FILE).to_dict())
        info = {
            "learn_seconds": learn_s,
            "pdfa_states": pdfa.n_states,
            "traces_learned_from": len(traces),
            "rejected_traces_learned_from": len(rejected),
            "traces_set_aside": len(demos) - len(traces) - len(rejected),
            **syn.report(mdp),
        }
        return Fitted(pol, info=info)

    def spec(self, out: str | Path) -> PDFA:
        return PDFA.load(Path(out) / SPEC_FILE)
