"""The transfer study over observations (issue 17, item 7): imitation trained on 1, 10 and 100
generated layouts, evaluated exactly on held-out generated layouts and on DistShift1-3.

For every seed ``s`` the study records ``demos_per_layout`` demonstrations of the exact optimum of
each of the first ``max(n_layouts)`` layouts of the generated family's training split
(:func:`lfd.demos.record_layout_demos`, a ``random_starts`` fraction of them from random states,
episode seeds from ``1_000_000 s``), and, for each ``k`` of ``n_layouts``, trains every method of
``methods`` (BC; GAIL on the observations of ``gail_obs``) over every observation of ``obs``
(:mod:`lfd.learners._obs`) on the demonstrations of the first ``k`` layouts (nested: the 1 within
the 10 within the 100), through the learner registry, with learner seed ``s``.

Each policy is loaded back from its folder and placed on every evaluation env by its manifest
(:func:`lfd.policies.policy_for_env`: an egocentric policy runs anywhere, a compact one only on
grids of its size), then evaluated **exactly** on that env's model (:func:`lfd.exact.exact`: the
greedy policy, as it runs): P(success), P(lava), and the expected return against the optimum. The
evaluation sets are ``train`` (the ``k`` training layouts, their mean), ``held-out`` (the first
``heldout`` layouts of the family's held-out split, their mean; their maps are never training maps)
and each env of ``eval_envs`` (DistShift1-3). Across seeds the table gives the mean and the half
width of the 95% confidence interval (Student's t, :func:`lfd.experiments.report.ci95`).

The ambitious target of the issue (:func:`target`): BC or GAIL on the egocentric view, trained on
100 layouts, reaches P(success) >= 0.9 on the held-out layouts and on DistShift3.

Every trained run keeps its folder (``OUT/METHOD/OBS/kK/sS``: the policy with its manifest, and
``eval.json``, the rows of its evaluation stamped with what produced them), so a second run with
the same settings evaluates nothing again. ``bench/study_transfer_obs.py`` is the command.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from automata.atomic import write_json_atomic

log = logging.getLogger(__name__)

METHODS = ("bc", "gail", "synthesis-reach")
#: The methods over observations; the others (synthesis) read the labels and replan on each layout.
NEURAL = ("bc", "gail")
OBS = ("compact", "egocentric", "full", "egocentric+compact", "full+compact")
DISTSHIFT = ("SlipperyDistShift1-v0", "SlipperyDistShift2-v0", "SlipperyDistShift3-v0")
EVAL_FILE = "eval.json"
EVAL_VERSION = 2  # what evaluate_policy computes; stored rows of another version are evaluated again
TARGET = 0.9


class TransferStudyError(ValueError):
    """A study configuration that cannot run (one line saying why)."""


@dataclass(frozen=True)
class TransferObsConfig:
    """Settings of the study (see the module docstring).

    Attributes:
        family: the generated family (``generated:FAMILY:I``; 9x7, lava density 0.2).
        n_layouts: the numbers of training layouts ``k`` (nested: the first ``k`` of the family).
        obs: the observations every method is trained over.
        methods: ``bc``, ``gail`` (over each observation) and ``synthesis-reach`` (a PDFA from the
            same demonstrations' traces, replanned on each evaluation layout's model: a reference
            that is given each layout's model, where the imitation learners are not).
        gail_obs: the observations GAIL is trained over (a subset of ``obs``; GAIL takes minutes
            a run); None: all of ``obs``.
        seed: the first seed; the study runs ``n_seeds`` seeds ``seed, seed + 1, ...``, each with its
            own demonstrations and learner seed.
        n_seeds: the number of seeds.
        demos_per_layout: oracle demonstrations per training layout.
        random_starts: the fraction of them that start in a random state (:class:`lfd.demos.Starts`).
        heldout: how many layouts of the held-out split to evaluate on.
        eval_envs: further evaluation envs (DistShift1-3).
        bc_epochs: BC's passes over the demonstrations, at least; more where that makes fewer than
            ``bc_min_updates`` gradient steps (so that 1 layout's few demonstrations are fitted as
            well as 100 layouts' many).
        bc_min_updates: the fewest gradient steps of BC (minibatches of BC's ``batch_size``).
        gail_timesteps: GAIL's environment-step budget.
        net_arch: the policy's MLP hidden sizes (BC's, and GAIL's generator's).
        settings: further config settings per method (``{"gail": {"n_envs": 4}}``).
    """

    family: str = "train"
    n_layouts: tuple[int, ...] = (1, 10, 100)
    obs: tuple[str, ...] = ("egocentric", "compact", "egocentric+compact")
    methods: tuple[str, ...] = METHODS
    gail_obs: tuple[str, ...] | None = ("egocentric",)
    seed: int = 0
    n_seeds: int = 3
    demos_per_layout: int = 10
    random_starts: float = 0.5
    heldout: int = 50
    eval_envs: tuple[str, ...] = DISTSHIFT
    bc_epochs: int = 30
    bc_min_updates: int = 2000
    gail_timesteps: int = 50_000
    net_arch: tuple[int, ...] = (256, 256)
    settings: dict[str, dict] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, values, known in (("method", self.methods, METHODS), ("observation", self.obs, OBS)):
            bad = [v for v in values if v not in known]
            if bad or not values:
                raise TransferStudyError(
                    f"unknown {name} {bad[0]!r} (known: {', '.join(known)})" if bad else f"no {name}s given"
                )
        if self.gail_obs is not None and any(o not in self.obs for o in self.gail_obs):
            raise TransferStudyError(f"gail_obs {self.gail_obs} must be among obs {self.obs}")
        if not self.n_layouts or min(self.n_layouts) < 1:
            raise TransferStudyError(f"n_layouts must be numbers >= 1, got {self.n_layouts}")
        if self.n_seeds < 1 or self.seed < 0:
            raise TransferStudyError(f"need n_seeds >= 1 and seed >= 0, got {self.n_seeds} and {self.seed}")
        if self.demos_per_layout < 1 or self.heldout < 0:
            raise TransferStudyError("need demos_per_layout >= 1 and heldout >= 0")
        if not 0.0 <= self.random_starts <= 1.0:
            raise TransferStudyError(f"random_starts must be in [0, 1], got {self.random_starts}")

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(range(self.seed, self.seed + self.n_seeds))

    def runs(self) -> list[tuple[str, str]]:
        """The (method, observation) pairs the study trains."""
        gail = self.obs if self.gail_obs is None else self.gail_obs
        obs = {"bc": self.obs, "gail": gail}
        return [(m, o) for m in self.methods for o in obs.get(m, ("labels",))]

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))


# Named sizes: ``tiny`` is a smoke run (seconds; the tests and the notebook's tiny budget),
# ``study`` the README's table.
PRESETS: dict[str, dict[str, Any]] = {
    "tiny": {
        "n_layouts": (1, 3),
        "obs": ("egocentric", "compact"),
        "methods": ("bc", "synthesis-reach"),
        "n_seeds": 2,
        "demos_per_layout": 5,
        "heldout": 3,
        "eval_envs": ("SlipperyDistShift3-v0",),
        "bc_epochs": 10,
        "bc_min_updates": 200,
        "net_arch": (64, 64),
    },
    "study": {},
}


def study_config(preset: str = "study", **overrides: Any) -> TransferObsConfig:
    """The :class:`TransferObsConfig` of a named preset (:data:`PRESETS`) with ``overrides``."""
    if preset not in PRESETS:
        raise TransferStudyError(f"unknown preset {preset!r} (known: {', '.join(PRESETS)})")
    return TransferObsConfig(**{**PRESETS[preset], **overrides})


def bc_epochs(cfg: TransferObsConfig, n_transitions: int, batch_size: int = 64) -> int:
    """BC's epochs on ``n_transitions``: ``bc_epochs``, or more to make ``bc_min_updates`` steps."""
    per_epoch = max(1, -(-n_transitions // max(1, min(batch_size, n_transitions))))
    return max(cfg.bc_epochs, -(-cfg.bc_min_updates // per_epoch))


def _settings(cfg: TransferObsConfig, method: str, obs: str, demos) -> dict:
    if method not in NEURAL:
        return dict(cfg.settings.get(method, {}))
    if method == "bc":
        batch = int(cfg.settings.get("bc", {}).get("batch_size", 64))
        base = {"n_epochs": bc_epochs(cfg, sum(len(a) for a in demos.actions), batch)}
    else:
        base = {"total_timesteps": cfg.gail_timesteps}
    return {**base, "net_arch": tuple(cfg.net_arch), **cfg.settings.get(method, {}), "obs": obs}


def _stats(policy, mdp) -> dict[str, float]:
    """Exact statistics of the greedy policy, and P(success) of the policy sampling its actions
    (``p_success_sampled``; absent for a policy without an action distribution)."""
    from lfd.exact import exact

    x = exact(policy, mdp)
    st = exact(policy, mdp, stochastic=True)
    out = {
        "p_success": x.p_success,
        "p_lava": x.p_lava,
        "return": x.expected_return,
        "optimal": mdp.optimal_value,
    }
    if st is not None:
        out["p_success_sampled"] = st.p_success
    return out


def evaluate_policy(loaded, train_envs, heldout_envs, eval_envs) -> list[dict]:
    """The exact statistics of a saved policy (:class:`lfd.policies.LoadedPolicy`), placed by its
    manifest on each env: one row per evaluation set (``train``, ``held-out``: the mean over their
    layouts, with ``solved``, the fraction of layouts where P(success) >= 0.9; then each of
    ``eval_envs``). A policy that cannot run on an env (its manifest says why) gets ``runs: False``
    and no statistics."""
    from lfd.policies import PolicyError, policy_for_env

    def on(env) -> dict | None:
        try:
            placed = policy_for_env(loaded, env)
        except PolicyError as e:
            log.info("%s", e)
            return None
        return _stats(placed.policy, env.mdp())

    rows = []
    for name, group in (("train", train_envs), ("held-out", heldout_envs)):
        if not group:
            continue
        got = [on(e) for e in group]
        if any(g is None for g in got):
            rows.append({"eval": name, "runs": False, "layouts": len(group)})
            continue
        row = {k: float(np.mean([g[k] for g in got])) for k in got[0] if all(k in g for g in got)}
        row["solved"] = float(np.mean([g["p_success"] >= TARGET for g in got]))
        rows.append({"eval": name, "runs": True, "layouts": len(group), **row})
    for env in eval_envs:
        got = on(env)
        rows.append({"eval": env.short_name, "runs": got is not None, "layouts": 1, **(got or {})})
    return rows


def run_transfer_study(
    cfg: TransferObsConfig, out: str | Path, progress: Callable[[str], None] | None = None
) -> dict:
    """Run the study (see the module docstring) with its runs under ``out``.

    Returns:
        ``{"config", "rows", "table", "target", "wall_time_s"}``: ``rows`` one per (method, obs,
        n_layouts, seed, eval set); ``table`` the mean and 95% CI over seeds (:func:`aggregate`);
        ``target`` the issue's check (:func:`target`).
    """
    import envs
    from lfd import learners
    from lfd.demos import Starts, record_layout_demos
    from lfd.learners._sb3 import set_torch_threads
    from lfd.policies import load, oracle_policy

    set_torch_threads(1)
    out = Path(out)
    t0 = time.perf_counter()
    kmax = max(cfg.n_layouts)
    heldout = [envs.EnvSpec.resolve(f"generated:{cfg.family}:heldout:{i}") for i in range(cfg.heldout)]
    extra = [envs.EnvSpec.resolve(e) for e in cfg.eval_envs]
    rows: list[dict] = []
    for s in cfg.seeds:
        demos = record_layout_demos(
            lambda sp: oracle_policy(sp.mdp()),
            [f"generated:{cfg.family}:0-{kmax - 1}"],
            n=cfg.demos_per_layout,
            seed=1_000_000 * s,
            starts=Starts(cfg.random_starts),
        )
        for k in sorted(cfg.n_layouts):
            dk = demos.on_layouts(k)
            for method, obs in cfg.runs():
                settings = _settings(cfg, method, obs, dk)
                run = out / method / obs.replace("+", "-") / f"k{k}" / f"s{s}"
                stamp = {  # as JSON keeps it (tuples as lists), to compare with the stored one
                    "method": method,
                    "settings": settings,
                    "n_layouts": k,
                    "seed": s,
                    "family": cfg.family,
                    "demos_per_layout": cfg.demos_per_layout,
                    "random_starts": cfg.random_starts,
                    "heldout": cfg.heldout,
                    "eval_envs": [e.name for e in extra],
                }
                stamp = json.loads(json.dumps(stamp))
                cached, train_s = _cached(run, stamp)
                if cached is None:
                    if train_s is None:
                        if progress is not None:
                            progress(f"{method} over {obs} on {k} layouts, seed {s}")
                        t1 = time.perf_counter()
                        entry = learners.get(method)  # the run folder is the study's: a stale run is replaced
                        entry.learner().train(
                            dk,
                            dk.env,
                            entry.config(**settings),
                            seed=s,
                            out=run,
                            eval_episodes=0,
                            overwrite=True,
                        )
                        train_s = time.perf_counter() - t1
                    got = evaluate_policy(load(run), list(dk.envs), heldout, extra)
                    cached = [{**r, "train_s": train_s} for r in got]
                    write_json_atomic(run / EVAL_FILE, {"stamp": stamp, "eval": EVAL_VERSION, "rows": cached})
                for r in cached:
                    rows.append({"method": method, "obs": obs, "n_layouts": k, "seed": s, **r})
    table = aggregate(rows)
    return {
        "config": cfg.to_dict(),
        "rows": rows,
        "table": table,
        "target": target(table),
        "wall_time_s": time.perf_counter() - t0,
    }


def _cached(run: Path, stamp: dict) -> tuple[list[dict] | None, float | None]:
    """``(rows, train_s)`` of a run trained with ``stamp``: its rows where they are of this
    evaluation (:data:`EVAL_VERSION`), else None and its training time (its policy is evaluated
    again, not trained again); ``(None, None)`` for a run to train."""
    path = run / EVAL_FILE
    if not path.is_file():
        return None, None
    try:
        got = json.loads(path.read_text())
    except ValueError:
        return None, None
    if not isinstance(got, dict) or got.get("stamp") != stamp or not got.get("rows"):
        return None, None
    if got.get("eval") != EVAL_VERSION:
        return None, float(got["rows"][0].get("train_s", float("nan")))
    return got["rows"], None


STAT_COLS = ("p_success", "p_lava", "return", "solved", "p_success_sampled")


def aggregate(rows: list[dict]) -> list[dict]:
    """Mean and 95% CI half-width over seeds per (method, obs, n_layouts, eval):
    ``{stat}`` and ``{stat}_ci`` for each of :data:`STAT_COLS` present, ``return_ratio`` (mean
    return over mean optimum) and ``seeds``."""
    from lfd.experiments.report import ci95

    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["method"], r["obs"], r["n_layouts"], r["eval"]), []).append(r)
    out = []
    for (method, obs, k, ev), rs in groups.items():
        row: dict[str, Any] = {"method": method, "obs": obs, "n_layouts": k, "eval": ev, "seeds": len(rs)}
        if not all(r["runs"] for r in rs):
            out.append({**row, "runs": False})
            continue
        row["runs"] = True
        for col in STAT_COLS:
            if all(col in r for r in rs):
                row[col], row[f"{col}_ci"] = ci95([r[col] for r in rs])
        row["return_ratio"] = float(np.mean([r["return"] for r in rs]) / np.mean([r["optimal"] for r in rs]))
        out.append(row)
    return out


def target(table: list[dict]) -> dict:
    """The issue's ambitious target per method: on the egocentric view with the most training
    layouts, mean P(success) >= 0.9 on ``held-out`` and on DistShift3 (where both were evaluated)."""
    out = {}
    for method in sorted({r["method"] for r in table}):
        ego = [r for r in table if r["method"] == method and r["obs"] == "egocentric" and r.get("runs")]
        if not ego:
            continue
        k = max(r["n_layouts"] for r in ego)
        got = {r["eval"]: r["p_success"] for r in ego if r["n_layouts"] == k}
        need = [e for e in ("held-out", "DistShift3") if e in got]
        if need:
            out[method] = {
                "n_layouts": k,
                **{e: got[e] for e in need},
                "met": all(got[e] >= TARGET for e in need),
            }
    return out


def _cell(r: dict | None, col: str = "p_success") -> str:
    if r is None:
        return ""
    if not r.get("runs"):
        return "cannot run"
    if col not in r:
        return "n/a"
    return f"{r[col]:.2f} ± {r[f'{col}_ci']:.2f}"


def _with_sampling(r: dict | None) -> str:
    """The greedy policy's P(success) cell, with the sampling policy's mean in brackets."""
    cell = _cell(r)
    if r is not None and r.get("runs") and "p_success_sampled" in r:
        cell += f" ({r['p_success_sampled']:.2f})"
    return cell


def markdown(result: dict) -> str:
    """The study as a markdown table: one row per (method, obs, n_layouts); P(success) (mean ±
    95% CI over seeds) on the training layouts, the held-out ones and each further env, and on the
    held-out ones also P(lava), the fraction of layouts solved (P(success) >= 0.9) and return over
    the optimum."""
    table = result["table"]
    evals = list(dict.fromkeys(r["eval"] for r in table))
    extra = [e for e in evals if e not in ("train", "held-out")]
    index = {(r["method"], r["obs"], r["n_layouts"], r["eval"]): r for r in table}
    keys = list(dict.fromkeys((r["method"], r["obs"], r["n_layouts"]) for r in table))
    head = ["method", "obs", "layouts", "P(success) train", "P(success) held-out", "P(lava) held-out"]
    head += ["held-out solved", "return / optimum held-out", "P(success) held-out, sampling"]
    head += [f"P(success) {e} (sampling)" for e in extra]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m, o, k in keys:
        h = index.get((m, o, k, "held-out"))
        ratio = f"{h['return_ratio']:.2f}" if h and h.get("runs") else ""
        cells = [m, o, str(k), _cell(index.get((m, o, k, "train"))), _cell(h), _cell(h, "p_lava")]
        cells += [_cell(h, "solved") if h else "", ratio, _cell(h, "p_success_sampled")]
        cells += [_with_sampling(index.get((m, o, k, e))) for e in extra]
        lines.append("| " + " | ".join(cells) + " |")
    seeds = sorted({r["seed"] for r in result["rows"]})
    lines.append("")
    lines.append(
        "Exact evaluation of the greedy policies (sampling: the same policies sampling their actions); "
        f"mean ± 95% CI half-width over seeds {seeds}."
    )
    for method, t in result["target"].items():
        shown = ", ".join(f"{e} {v:.2f}" for e, v in t.items() if e not in ("n_layouts", "met"))
        verdict = "met" if t["met"] else "not met"
        lines.append(
            f"Target ({method}, egocentric, {t['n_layouts']} layouts, P(success) >= {TARGET} on held-out "
            f"and DistShift3): {verdict} ({shown})."
        )
    return "\n".join(lines)


def plot_transfer(result: dict, evals: tuple[str, ...] = ("held-out", "DistShift3"), path=None):
    """P(success) (mean and 95% CI over seeds) against the number of training layouts, one line per
    (method, obs), one panel per evaluation set; returns the matplotlib figure (saved at ``path``)."""
    from matplotlib.figure import Figure

    table = [r for r in result["table"] if r.get("runs")]
    evals = tuple(e for e in evals if any(r["eval"] == e for r in table))
    fig = Figure(figsize=(4.6 * max(len(evals), 1), 3.6))
    axes = fig.subplots(1, max(len(evals), 1), squeeze=False)
    for ax, ev in zip(axes[0], evals):
        for m, o in dict.fromkeys((r["method"], r["obs"]) for r in table):
            rs = sorted(
                (r for r in table if (r["method"], r["obs"], r["eval"]) == (m, o, ev)),
                key=lambda r: r["n_layouts"],
            )
            if rs:
                ax.errorbar(
                    [r["n_layouts"] for r in rs],
                    [r["p_success"] for r in rs],
                    yerr=[r["p_success_ci"] for r in rs],
                    marker="o",
                    capsize=3,
                    label=f"{m} / {o}",
                )
        ax.axhline(TARGET, color="grey", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("training layouts")
        ax.set_ylabel("exact P(success)")
        ax.set_title(ev)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


__all__ = [
    "PRESETS",
    "TransferObsConfig",
    "TransferStudyError",
    "aggregate",
    "evaluate_policy",
    "markdown",
    "plot_transfer",
    "run_transfer_study",
    "study_config",
    "target",
]
