"""Where a comparison keeps its files: the one description of the run directory.

``OUT/`` holds what a reader wants: ``results.md``, ``results.csv``, ``results.json``,
``transfer.csv``, ``alergia.csv``, ``demo_sizes.csv``, ``config.json`` and ``plots/``.
``OUT/cache/`` holds every artifact, one folder per cell, named by a hash of what
produced it, so a second run redoes only what changed::

    cache/<train env>/seed<k>/expert-<h>/        the expert (a policy folder, metrics.json)
    cache/<train env>/seed<k>/demos-<h>/         its demonstrations
    cache/<train env>/seed<k>/<method>-<h>/      each method trained on them
        eval/<eval env>-<h>.json                 its evaluation on each layout
    cache/<train env>/seed<k>/studies/           the demo-size and ALERGIA studies

``<h>`` hashes the learner's settings (:meth:`Learner.describe`), the seed, the
training env and, for methods that learn from demonstrations, the demonstrations'
own key. :class:`RunLayout` computes all of these; the comparison, the plots and
the notebooks use it and nothing else to find a file.
"""

from __future__ import annotations

import hashlib
import json
import logging
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from envs import EnvSpec

log = logging.getLogger(__name__)


def read_cache(
    path: Path,
    valid: Callable[[Any], bool] = lambda d: True,
    redo: str | None = "not a result this comparison wrote; doing it again",
) -> Any:
    """A cached result (JSON), or None when there is none or it is not one that this code wrote
    (junk, or ``valid(d)`` false): the step is then done again, with the warning ``redo`` (None:
    no warning)."""
    if not path.exists():
        return None
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        if valid(d):
            return d
    except (OSError, ValueError, RecursionError):  # JSONDecodeError and UnicodeDecodeError too
        pass
    if redo is not None:
        log.warning("%s: %s", path, redo)
    return None


def short_hash(obj: Any) -> str:
    """A 10-hex-digit hash of a JSON-able object (sorted keys; other values by ``str``)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:10]


def env_dirname(env: str | EnvSpec) -> str:
    """A folder name for an env: ``SlipperyDistShift1-v0``, or a layout file's stem and its hash."""
    spec = EnvSpec.resolve(env)
    if spec.env_id and spec.name == spec.env_id:
        return spec.env_id
    stem = re.sub(r"[^A-Za-z0-9_.=-]+", "_", spec.short_name) or "layout"
    return f"{stem}-{spec.sha256[:8]}"


class _File:
    """A file (or folder) directly in the run's output folder."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, layout, owner=None) -> Path:
        return layout.out / self.name


@dataclass(frozen=True)
class RunLayout:
    """The folders and files of a comparison run in ``out`` for the settings ``cfg``
    (a :class:`lfd.experiments.compare.CompareConfig`)."""

    out: Path
    cfg: Any

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))

    # --- what a reader opens ------------------------------------------------------------
    results_md = _File("results.md")
    results_csv = _File("results.csv")
    results_json = _File("results.json")
    transfer_csv = _File("transfer.csv")
    alergia_csv = _File("alergia.csv")
    demo_sizes_csv = _File("demo_sizes.csv")
    config_json = _File("config.json")
    plots = _File("plots")

    def gif(self, method: str, eval_env: str) -> Path:
        return self.plots / "gifs" / f"{method}_{env_dirname(eval_env)}.gif"

    # --- the cache -----------------------------------------------------------------------
    @property
    def cache(self) -> Path:
        return self.out / "cache"

    def pipeline(self, train_env: str, seed: int) -> Path:
        return self.cache / env_dirname(train_env) / f"seed{seed}"

    def _cell(self, method: str, train_env: str, seed: int) -> str:
        """The key of a trained method: its settings, the env, the seed and its inputs."""
        from lfd import learners

        entry = learners.get(method)
        learner = entry.learner()
        config = entry.config(**self.cfg.settings.get(method, {}))
        parts: dict[str, Any] = {
            "method": method,
            "learner": f"{type(learner).__module__}:{type(learner).__name__}",
            "config": learner.describe(config),
            "env": EnvSpec.resolve(train_env).sha256,
            "seed": seed,
            "train_eval_episodes": self.cfg.train_eval_episodes,
        }
        if learner.uses_demos:
            parts["demos"] = self.demos_key(train_env, seed)
        return short_hash(parts)

    def demos_key(self, train_env: str, seed: int) -> str:
        parts = {"expert": self._cell(self.cfg.expert, train_env, seed), "n": self.cfg.n_demos}
        if self.cfg.n_failures:  # (absent without failures: the folders of earlier runs stay valid)
            parts["failures"] = [self.cfg.n_failures, self.cfg.failure_epsilon]
        return short_hash(parts)

    def expert(self, train_env: str, seed: int) -> Path:
        return self.method(train_env, seed, self.cfg.expert)

    def demos(self, train_env: str, seed: int) -> Path:
        return self.pipeline(train_env, seed) / f"demos-{self.demos_key(train_env, seed)}"

    def method(self, train_env: str, seed: int, method: str) -> Path:
        return self.pipeline(train_env, seed) / f"{method}-{self._cell(method, train_env, seed)}"

    def evaluation(self, train_env: str, seed: int, method: str, eval_env: str) -> Path:
        key = short_hash({"env": EnvSpec.resolve(eval_env).sha256, "episodes": self.cfg.eval_episodes})
        return self.method(train_env, seed, method) / "eval" / f"{env_dirname(eval_env)}-{key}.json"

    def studies(self, train_env: str, seed: int) -> Path:
        return self.pipeline(train_env, seed) / "studies"
