"""Learning from demonstrations: the learners and their registry, demonstrations,
evaluation, the comparison, and the ``lfd`` CLI.

The entry points are imported on first use, so ``import lfd`` stays light::

    import lfd
    res = lfd.train("bc", demos, "SlipperyDistShift1-v0", out="runs/bc")   # any registered method
    lfd.learners.names()                   # the registered methods
    lfd.evaluate(res.policy, "SlipperyDistShift3-v0", episodes=500)
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "learners": "lfd.learners",
    "Learner": "lfd.learners.base:Learner",
    "TrainResult": "lfd.learners.base:TrainResult",
    "register": "lfd.learners.base:register",
    "train_expert": "lfd.learners.expert:train_expert",
    "Demos": "lfd.demos:Demos",
    "record_demos": "lfd.demos:record_demos",
    "record_layout_demos": "lfd.demos:record_layout_demos",
    "save_demos": "lfd.demos:save_demos",
    "load_demos": "lfd.demos:load_demos",
    "evaluate": "lfd.evaluation:evaluate",
    "EvalResult": "lfd.evaluation:EvalResult",
    "load_policy": "lfd.policies:load_policy",
    "policy_for_env": "lfd.policies:policy_for_env",
    "oracle_policy": "lfd.policies:oracle_policy",
    "run_compare": "lfd.experiments.compare:run_compare",
    "CompareConfig": "lfd.experiments.compare:CompareConfig",
    "RunLayout": "lfd.experiments.layout:RunLayout",
}


def train(
    method: str,
    demos=None,
    env=None,
    seed: int = 0,
    out=".",
    eval_episodes: int = 500,
    *,
    resume: bool = True,
    overwrite: bool = False,
    **settings: Any,
):
    """Train a registered method (``settings`` override its config) and return its
    :class:`~lfd.learners.base.TrainResult`; ``env`` defaults to the demonstrations' own.
    ``resume`` and ``overwrite`` as in :meth:`lfd.learners.base.Learner.train` (as the CLI's
    ``--resume`` and ``--overwrite``): ``out`` holding a run of other settings is refused unless
    ``overwrite``."""
    from lfd import learners

    entry = learners.get(method)
    env = env if env is not None else demos.env
    return entry.learner().train(
        demos,
        env,
        entry.config(**settings),
        seed=seed,
        out=out,
        eval_episodes=eval_episodes,
        resume=resume,
        overwrite=overwrite,
    )


def __getattr__(name: str) -> Any:
    target = _EXPORTS.get(name)
    if target is None:
        raise AttributeError(f"module 'lfd' has no attribute {name!r}")
    module, _, attr = target.partition(":")
    mod = importlib.import_module(module)
    return getattr(mod, attr) if attr else mod


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


__all__ = ["train", *_EXPORTS]
