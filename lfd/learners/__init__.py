"""The methods, one module each, and the registry that names them.

Every table, plot and command iterates over this registry; a method's name is
defined here and nowhere else. To add a method, write a :class:`Learner` in a
module and register it (README, "Add a method")::

    register("my-method", "my_package.my_module:MyLearner", some_setting=3)
"""

from lfd.learners.base import (
    Entry,
    Fitted,
    Learner,
    TrainResult,
    get,
    names,
    register,
)

register("expert", "lfd.learners.expert:PPOExpert")
register("rl-expert", "lfd.learners.rl:RLExpert")
# the exact optimum of the model times a task's DFA (lfd.tasks); no demonstrations
register("oracle", "lfd.learners.oracle:Oracle")
register("gail", "lfd.learners.gail:GAILLearner")
register("mce-irl", "lfd.learners.mce_irl:MCEIRL")
register("bc", "lfd.learners.bc:BC")
register("mce-irl-labels", "lfd.learners.mce_irl_labels:MCEIRLLabels", policy="soft")
register("mce-irl-labels-argmax", "lfd.learners.mce_irl_labels:MCEIRLLabels", policy="argmax")
register("synthesis-likelihood", "lfd.learners.synthesis:Synthesis", objective="likelihood")
# reach: the fastest policy within 0.01 of the best probability (a documented point of the front)
register("synthesis-reach", "lfd.learners.synthesis:Synthesis", objective="reach", time_delta=0.01)
# the same with eps chosen by held-out likelihood of the training traces
register(
    "synthesis-reach-auto", "lfd.learners.synthesis:Synthesis", objective="reach", time_delta=0.01, eps="auto"
)
register(
    "synthesis-reach-smoothed",
    "lfd.learners.synthesis:Synthesis",
    objective="reach",
    time_delta=0.01,
    smooth=0.01,
)
# accepted and rejected demonstrations (record_failures): ALERGIA that may not accept a failure, so
# labels seen only in failures (lava) stay forbidden while labels no demonstration showed are smoothed
register(
    "synthesis-reach-negatives",
    "lfd.learners.synthesis:Synthesis",
    objective="reach",
    time_delta=0.01,
    smooth=0.01,
    algo="alergia-negative",
    learn_from="both",
)
# the same from EDSM (evidence-driven state merging: the DFA consistent with both sets that the
# merges with the most evidence give, with the accepted traces' frequencies)
register(
    "synthesis-reach-edsm",
    "lfd.learners.synthesis:Synthesis",
    objective="reach",
    time_delta=0.01,
    smooth=0.01,
    algo="edsm",
    learn_from="both",
)
# synthesis on a count model learned from 100k steps of exploration on every layout (steps counted)
register("synthesis-reach-model", "lfd.learners.model_synthesis:ModelSynthesis")
# hand-written specifications, to show what learning adds
register(
    "spec-no-lava",
    "lfd.learners.synthesis:Synthesis",
    objective="reach",
    time_delta=0.01,
    spec="no-lava-until-goal",
)
register(
    "spec-universal", "lfd.learners.synthesis:Synthesis", objective="reach", time_delta=0.01, spec="universal"
)
# transfer from black-box source policies (MULTIPOLAR; uses no demonstrations)
register("multipolar", "lfd.learners.multipolar:Multipolar")

__all__ = ["Entry", "Fitted", "Learner", "TrainResult", "get", "names", "register"]
