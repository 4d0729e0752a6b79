import json
import shutil

import numpy as np
import pytest

from lfd.evaluation import evaluate
from lfd.learners.expert import train_expert
from lfd.policies import load_policy, oracle_policy

ENV = "SlipperyDistShift1-v0"


def test_oracle_expert_is_optimal(mdp1):
    ev = evaluate(oracle_policy(mdp1), ENV, episodes=200)
    assert ev.exact_value == pytest.approx(mdp1.optimal_value)
    assert abs(ev.mean_return - ev.exact_value) <= 3 * ev.return_se + 1e-9
    assert ev.success_rate == 1.0 and ev.lava_rate == 0.0


def test_resume_from_checkpoint(tmp_path, mdp1):
    """A run stopped at 4k steps resumes from its checkpoint, keeps its learning curve, and
    finishes at 8k; the checkpoint it resumes from is the model the first run ended with."""
    out = tmp_path / "e"
    m1 = train_expert(ENV, out, timesteps=4096, checkpoint_every=2048, eval_episodes=5)
    assert m1.env_interactions == 4096
    first_curve = json.loads((out / "curve.json").read_text())
    first_table = load_policy(out).table(mdp1)
    from stable_baselines3 import PPO

    from lfd.policies import SB3Policy

    ckpt = SB3Policy(PPO.load(out / "checkpoints" / "ppo_4096_steps.zip", device="cpu"))
    np.testing.assert_array_equal(ckpt.table(mdp1), first_table)
    m2 = train_expert(ENV, out, timesteps=8192, checkpoint_every=2048, eval_episodes=5)
    assert m2.info["resumed_from"] == 4096 and m2.env_interactions == 8192
    curve = json.loads((out / "curve.json").read_text())
    assert curve[: len(first_curve)] == first_curve
    assert curve[-1]["timesteps"] == 8192 and len(curve) > len(first_curve)


@pytest.mark.parametrize(
    "env, task, curve_every, stop, steps",
    [
        (ENV, None, None, 4096, 8192),
        ("Waypoints", "waypoints", None, 4096, 8192),
        (ENV, None, 3000, 6144, 10240),
    ],
)
def test_a_resumed_run_is_the_run_that_was_stopped(tmp_path, env, task, curve_every, stop, steps):
    """Stopped at 4,096 steps and resumed to 8,192, the expert is the one an uninterrupted run of
    8,192 steps gives, weight for weight, with the same learning curve. Before, `PPO.load` seeded
    the generators again and restarted every episode: the seed-0 run of 20,480 steps resumed at
    4,096 ended at exact value 0.046 instead of 0.837. On a task the DFA states travel too. With
    `curve_every=3000` the points fall at 4,096 and 8,192; the run stopped at 6,144 ended with a
    point there, which moved every later one (4,096, 6,144, 10,240): it is left out."""
    import torch
    from stable_baselines3 import PPO

    from lfd.learners.expert import ExpertConfig, PPOExpert

    def run(out, steps):
        cfg = ExpertConfig(total_timesteps=steps, checkpoint_every=2048, task=task, curve_every=curve_every)
        return PPOExpert("expert").train(None, env, cfg, seed=3, out=out, eval_episodes=0)

    run(tmp_path / "a", steps)
    run(tmp_path / "b", stop)
    assert (tmp_path / "b" / "checkpoints" / f"ppo_{stop}_steps.state.json").is_file()
    assert run(tmp_path / "b", steps).info["resumed_from"] == stop
    pa = PPO.load(tmp_path / "a" / "model.zip", device="cpu").policy.state_dict()
    pb = PPO.load(tmp_path / "b" / "model.zip", device="cpu").policy.state_dict()
    assert pa.keys() == pb.keys() and all(torch.equal(pa[k], pb[k]) for k in pa)
    ca, cb = (json.loads((tmp_path / x / "curve.json").read_text()) for x in "ab")
    assert [{**c, "wall_time": 0} for c in ca] == [{**c, "wall_time": 0} for c in cb]


def test_a_checkpoint_without_its_training_state_resumes_with_a_warning(tmp_path, caplog):
    """A checkpoint of an older version (no state beside it) still resumes, and says that the run
    will differ; a junk state is one error naming it."""
    from automata.atomic import OutputError

    out = tmp_path / "e"
    train_expert(ENV, out, timesteps=2048, checkpoint_every=2048, eval_episodes=0)
    state = out / "checkpoints" / "ppo_2048_steps.state.json"
    good = json.loads(state.read_text())
    # numpy's own set_state takes a position out of 0..624, and training then segfaulted.
    numpy_pos = [[*good["numpy"][:2], pos, *good["numpy"][3:]] for pos in (10**6, -5, 625)]
    for junk in (
        "{junk",
        json.dumps({**good, "num_timesteps": 4096}),
        json.dumps({**good, "num_timesteps": "2048"}),
        json.dumps({**good, "torch": "AAAA"}),
        *(json.dumps({**good, "numpy": n}) for n in numpy_pos),
    ):
        state.write_text(junk)
        with pytest.raises(
            OutputError, match=r"ppo_2048_steps\.state\.json: not the training state .*remove it"
        ):
            train_expert(ENV, out, timesteps=4096, checkpoint_every=2048, eval_episodes=0)
    env_state = good["env"]
    for bad in ({**env_state["sim"], "s": [10**6] * 16}, {**env_state["sim"], "s": [0] * 3}):
        state.write_text(json.dumps({**good, "env": {**env_state, "sim": bad}}))
        with pytest.raises(OutputError, match="not the training state"):
            train_expert(ENV, out, timesteps=4096, checkpoint_every=2048, eval_episodes=0)
    state.unlink()
    with caplog.at_level("WARNING"):
        r = train_expert(ENV, out, timesteps=4096, checkpoint_every=2048, eval_episodes=0)
    assert r.info["resumed_from"] == 2048 and "no ppo_2048_steps.state.json beside it" in caplog.text


def test_same_seed_same_expert(tmp_path, mdp1):
    a = train_expert(ENV, tmp_path / "a", timesteps=2048, seed=5, eval_episodes=5, resume=False)
    b = train_expert(ENV, tmp_path / "b", timesteps=2048, seed=5, eval_episodes=5, resume=False)
    ta, tb = load_policy(tmp_path / "a").table(mdp1), load_policy(tmp_path / "b").table(mdp1)
    np.testing.assert_array_equal(ta, tb)
    assert a.info["exact_value"] == b.info["exact_value"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ppo_expert_reaches_99_percent_of_optimal(tmp_path, seed):
    m = train_expert(ENV, tmp_path / "e", preset="fast", seed=seed, eval_episodes=500)
    assert m.info["exact_value"] >= 0.99 * m.info["optimal_value"]
    assert m.evaluation.success_rate >= 0.99
    assert abs(m.evaluation.mean_return - m.info["exact_value"]) <= 3 * m.evaluation.return_se + 1e-9


def test_a_corrupt_file_to_resume_from_is_one_error_naming_it(tmp_path):
    """A checkpoint or curve written by something else (truncated, junk) was a traceback from
    zipfile or json; a `checkpoints` that is a file, from mkdir."""
    from automata.atomic import OutputError

    out = tmp_path / "e"
    train_expert(ENV, out, timesteps=2048, checkpoint_every=2048, eval_episodes=0)
    ck = out / "checkpoints" / "ppo_2048_steps.zip"
    good = ck.read_bytes()
    ck.write_bytes(good[:1000])
    with pytest.raises(OutputError, match=r"ppo_2048_steps\.zip: not a readable checkpoint .*remove it"):
        train_expert(ENV, out, timesteps=4096, checkpoint_every=2048, eval_episodes=0)
    ck.write_bytes(good)
    (out / "curve.json").write_text("{junk")
    with pytest.raises(OutputError, match=r"curve\.json: not this run's learning curve"):
        train_expert(ENV, out, timesteps=4096, checkpoint_every=2048, eval_episodes=0)
    (out / "curve.json").write_text("[]")
    shutil.rmtree(out / "checkpoints")
    (out / "checkpoints").write_text("x")
    with pytest.raises(OutputError, match="checkpoints: is not a folder"):
        train_expert(ENV, out, timesteps=4096, checkpoint_every=2048, eval_episodes=0)


def test_an_interrupted_run_s_checkpoints_go_with_overwrite(tmp_path, monkeypatch):
    """An interrupted run wrote checkpoints before run.json listed its outputs; `--overwrite`
    with other settings left them, and the next run of those settings resumed from the other
    seed's model."""
    import lfd.learners.expert as expert

    out = tmp_path / "e"
    real = expert.PPOExpert.fit

    def interrupted(self, demos, env, config, seed, out, *a, **k):
        (out / "checkpoints").mkdir(parents=True, exist_ok=True)
        (out / "checkpoints" / "ppo_30720_steps.zip").write_bytes(b"a checkpoint of seed 0")
        raise KeyboardInterrupt

    monkeypatch.setattr(expert.PPOExpert, "fit", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_expert(ENV, out, timesteps=40_000, seed=0, eval_episodes=0)
    assert "checkpoints" in json.loads((out / "run.json").read_text())["outputs"]
    monkeypatch.setattr(expert.PPOExpert, "fit", real)
    import lfd

    lfd.train("expert", None, ENV, seed=1, out=out, eval_episodes=0, overwrite=True, total_timesteps=2048)
    assert not (out / "checkpoints" / "ppo_30720_steps.zip").exists()


def test_a_run_stopped_in_its_evaluation_lists_its_outputs(tmp_path, monkeypatch):
    """Interrupted after training, in the evaluation, a run's run.json listed nothing: the
    interrupt was caught around the training alone."""
    import lfd.learners.base as base

    out = tmp_path / "e"

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(base, "evaluate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_expert(ENV, out, timesteps=1024, checkpoint_every=1024, eval_episodes=2)
    stamp = json.loads((out / "run.json").read_text())
    assert {"checkpoints", "curve.json", "model.zip"} <= set(stamp["outputs"])
    assert base.PRESENT not in stamp  # the list is whole


def test_a_run_killed_at_once_still_tells_its_outputs_apart(tmp_path):
    """A pool's worker is killed at once (SIGTERM, its default action): nothing in it can list
    its outputs. run.json's journal of the entries there before the run (PRESENT) tells them
    apart: `--overwrite` with other settings removes the killed run's checkpoints (it used to
    leave them, and a later run resumed from them and failed) and keeps the user's notes."""
    import multiprocessing as mp
    import os
    import signal

    import lfd
    import lfd.learners.expert as expert

    out = tmp_path / "e"
    lfd.train("expert", None, ENV, seed=2, out=out, eval_episodes=0, total_timesteps=1024)
    (out / "notes.txt").write_text("mine\n")  # beside a finished run

    def killed():
        def fit(self, demos, env, config, seed, out, *a, **k):
            (out / "checkpoints").mkdir(parents=True, exist_ok=True)
            (out / "checkpoints" / "ppo_30720_steps.zip").write_bytes(b"a checkpoint of seed 0")
            os.kill(os.getpid(), signal.SIGKILL)

        expert.PPOExpert.fit = fit
        lfd.train(
            "expert", None, ENV, seed=0, out=out, eval_episodes=0, overwrite=True, total_timesteps=40_000
        )

    p = mp.get_context("fork").Process(target=killed)
    p.start()
    p.join(60)
    assert p.exitcode == -signal.SIGKILL
    stamp = json.loads((out / "run.json").read_text())
    assert stamp["outputs"] == [] and stamp["present_before"] == ["notes.txt"]
    lfd.train("expert", None, ENV, seed=1, out=out, eval_episodes=0, overwrite=True, total_timesteps=1024)
    assert not (out / "checkpoints" / "ppo_30720_steps.zip").exists()
    assert (out / "notes.txt").read_text() == "mine\n"
    assert "notes.txt" not in json.loads((out / "run.json").read_text())["outputs"]


def test_resuming_from_a_checkpoint_beyond_the_budget_warns(tmp_path, caplog):
    """A checkpoint at 4,096 steps and a budget of 1,024: the policy is the checkpoint's, which
    the run used to report as its own without a word. A budget of 3,000 ends at 4,096 (PPO trains
    whole rollouts, of 16 x 128 steps here): that checkpoint is the budget's own, resumed without
    a warning (it used to say "beyond this run's budget")."""
    out = tmp_path / "e"
    train_expert(ENV, out, timesteps=4096, checkpoint_every=2048, eval_episodes=0)
    with caplog.at_level("WARNING", logger="lfd.learners.expert"):
        m = train_expert(ENV, out, timesteps=1024, checkpoint_every=2048, eval_episodes=0)
    assert m.env_interactions == 4096
    assert "a checkpoint at 4096 steps, beyond this run's budget of 1024" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING", logger="lfd.learners.expert"):
        m = train_expert(ENV, out, timesteps=3000, checkpoint_every=2048, eval_episodes=0)
    assert m.env_interactions == 4096 and "beyond" not in caplog.text
