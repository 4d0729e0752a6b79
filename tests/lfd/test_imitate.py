"""GAIL, MCE-IRL and BC from 100 demonstrations of the optimal policy on SlipperyDistShift1-v0."""

import dataclasses
import json

import numpy as np
import pytest

import lfd
from lfd.demos import DemosError, load_demos, save_demos

ENV = "SlipperyDistShift1-v0"


@pytest.fixture(scope="module")
def demos_dir(tmp_path_factory, oracle_demos):
    return save_demos(oracle_demos, tmp_path_factory.mktemp("demos") / "d")


def test_bad_demonstrations_rejected_before_training(tmp_path, oracle_demos):
    with pytest.raises(DemosError, match="no such demonstrations directory"):
        load_demos(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DemosError, match="not a demonstrations directory"):
        load_demos(tmp_path / "empty")
    with pytest.raises(DemosError, match="not SlipperyDistShift2-v0"):
        lfd.train("mce-irl", oracle_demos, "SlipperyDistShift2-v0", out=tmp_path / "o")
    with pytest.raises(DemosError, match="learns from demonstrations"):
        lfd.train("bc", None, ENV, out=tmp_path / "o")
    assert not (tmp_path / "o" / "metrics.json").exists()


def test_bc_reaches_the_optimum_and_reports(tmp_path, demos_dir, mdp1):
    """BC on 100 demonstrations of the optimal policy imitates it: its greedy policy's exact
    value is within 1% of the optimum, and the saved policy is the trained one."""
    res = lfd.train("bc", load_demos(demos_dir), out=tmp_path / "bc", eval_episodes=100)
    m = json.loads((tmp_path / "bc" / "metrics.json").read_text())
    assert m["method"] == "bc" and m["env_interactions"] == 0 and m["demonstrations"] == 100
    assert m["exact_value"] >= 0.99 * mdp1.optimal_value
    assert m["success_rate"] == 1.0
    assert lfd.load_policy(tmp_path / "bc").exact_value(mdp1) == pytest.approx(res.policy.exact_value(mdp1))
    assert (tmp_path / "bc" / "manifest.json").exists()


def test_the_same_seed_writes_the_same_policy_file(tmp_path, oracle_demos):
    """BC's policy.zip, byte for byte: torch.save to a path named the archive inside it after the
    atomic write's random temporary name, so two runs of one seed wrote different bytes."""
    for out in ("a", "b"):
        lfd.train("bc", oracle_demos, out=tmp_path / out, seed=4, eval_episodes=0, n_epochs=2)
    assert (tmp_path / "a" / "policy.zip").read_bytes() == (tmp_path / "b" / "policy.zip").read_bytes()


def test_mce_irl_reaches_95_percent_of_expert(tmp_path, demos_dir, mdp1):
    res = lfd.train("mce-irl", load_demos(demos_dir), out=tmp_path / "mce", eval_episodes=200)
    assert res.evaluation.exact_value >= 0.95 * mdp1.optimal_value
    assert (tmp_path / "mce" / "reward.png").read_bytes()[:4] == b"\x89PNG"
    r = np.load(tmp_path / "mce" / "reward.npy")
    goal = mdp1.labels.index("atGoal")
    assert r[mdp1.label_of == goal].mean() > r[mdp1.label_of != goal].mean()
    assert res.curve and "linf_occupancy" in res.curve[0]
    assert res.info["linf_occupancy"] == pytest.approx(res.curve[-1]["linf_occupancy"])


def test_gail_smoke_and_resume(tmp_path, oracle_demos):
    """A short GAIL run writes its curve and checkpoint; with a constant learning rate
    a larger budget resumes from it (the old rows are kept, wall times included)."""
    from lfd.learners.gail import GAILConfig, read_curve, train_gail

    cfg = GAILConfig(total_timesteps=4096, n_steps=128, n_envs=4, lr_schedule="constant")
    _, curve = train_gail(oracle_demos, ENV, tmp_path / "g", cfg, seed=0)
    assert curve[-1]["timesteps"] == 4096
    rows = read_curve(tmp_path / "g" / "curve.csv")
    assert [r["timesteps"] for r in rows] == [512 * k for k in range(1, 9)]
    assert {"disc_loss", "disc_acc", "true_return", "success"} <= set(rows[0])
    assert list((tmp_path / "g" / "tb").iterdir())
    # A larger budget resumes from the checkpoint at round 8 and adds 4 rounds.
    _, curve2 = train_gail(
        oracle_demos, ENV, tmp_path / "g", dataclasses.replace(cfg, total_timesteps=6144), seed=0
    )
    assert curve2[-1]["timesteps"] == 6144
    rows2 = read_curve(tmp_path / "g" / "curve.csv")
    assert [r["round"] for r in rows2] == list(range(1, 13))
    assert rows2[:8] == rows
    # Another seed does not resume from this state: it starts over.
    train_gail(oracle_demos, ENV, tmp_path / "g", cfg, seed=1)
    rows3 = read_curve(tmp_path / "g" / "curve.csv")
    assert [r["round"] for r in rows3] == list(range(1, 9)) and rows3[0] != rows[0]


def test_gail_linear_schedule_resumes_only_the_same_budget(tmp_path, oracle_demos):
    """The linear learning-rate schedule depends on the budget: an interrupted run
    resumes from its last checkpoint, a different budget starts over."""
    from lfd.learners.gail import GAILConfig, read_curve, round_learning_rate, train_gail

    cfg = GAILConfig(total_timesteps=6144, n_steps=128, n_envs=4)
    assert cfg.lr_schedule == "linear"
    assert [round_learning_rate(cfg, r, 12) for r in (0, 6, 11)] == pytest.approx([3e-4, 1.5e-4, 2.5e-5])
    with pytest.raises(ValueError, match="lr_schedule"):
        GAILConfig(lr_schedule="Linear")
    with pytest.raises(ValueError, match="less than one round"):
        GAILConfig(total_timesteps=1000)

    def interrupt(done, total):
        if done > 10 * 512:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_gail(oracle_demos, ENV, tmp_path / "g", cfg, seed=0, progress=interrupt)
    before = read_curve(tmp_path / "g" / "curve.csv")
    assert [r["round"] for r in before] == list(range(1, 11))  # the checkpoint at round 10
    train_gail(oracle_demos, ENV, tmp_path / "g", cfg, seed=0)
    after = read_curve(tmp_path / "g" / "curve.csv")
    assert [r["round"] for r in after] == list(range(1, 13)) and after[:10] == before
    train_gail(oracle_demos, ENV, tmp_path / "g", dataclasses.replace(cfg, total_timesteps=4096), seed=0)
    again = read_curve(tmp_path / "g" / "curve.csv")
    assert [r["round"] for r in again] == list(range(1, 9)) and again[0]["wall_time"] != before[0][
        "wall_time"
    ]


@pytest.mark.slow
def test_mce_irl_mlp_reward(tmp_path, demos_dir, mdp1):
    res = lfd.train("mce-irl", load_demos(demos_dir), out=tmp_path / "mce", eval_episodes=200, reward="mlp")
    assert res.evaluation.exact_value >= 0.95 * mdp1.optimal_value


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gail_default_budget_matches_expert(tmp_path, demos_dir, seed):
    """At the end of its default budget (300k steps), GAIL reaches >= 95% success and
    >= 90% of the expert's mean return."""
    demos = load_demos(demos_dir)
    expert_return = float(np.mean([r.sum() for r in demos.rewards]))
    res = lfd.train("gail", demos, seed=seed, out=tmp_path / "gail", eval_episodes=500)
    assert res.env_interactions <= 300_000
    assert res.evaluation.success_rate >= 0.95, res
    assert res.evaluation.mean_return >= 0.9 * expert_return, res


@pytest.mark.slow
def test_gail_variable_horizon_unlearns_the_goal(tmp_path, demos_dir, mdp1):
    """The earlier study's GAIL (episodes end at the goal): imitation's reward is paid on every
    step, so the learner is taught to stay out of the goal. From the BC warm start, which
    reaches the goal, its greedy policy ends far below the warm start's success probability."""
    from lfd.learners.bc import BCConfig, train_bc
    from lfd.learners.gail import read_curve

    demos = load_demos(demos_dir)
    warm, _ = train_bc(demos, ENV, BCConfig(net_arch=(64, 64)), seed=0)
    succ = dataclasses.replace(mdp1, reward_decay=0.0)
    warm_success = warm.exact_value(succ)
    res = lfd.train("gail", demos, seed=0, out=tmp_path / "var", eval_episodes=200, fixed_horizon=False)
    assert res.policy.name == "gail-variable-horizon"
    final_success = read_curve(tmp_path / "var" / "curve.csv")[-1]["success"]
    print(f"variable-horizon GAIL, seed 0: warm start success {warm_success:.3f}, final {final_success:.3f}")
    assert warm_success >= 0.95
    assert final_success <= warm_success - 0.5


def test_train_refuses_a_folder_of_other_settings_unless_overwrite(tmp_path, oracle_demos):
    """lfd.train takes the CLI's --overwrite: a folder with a run of other settings is refused,
    then replaced when asked, and the same settings again are a resumed run, not an error."""
    from automata.atomic import OutputError

    out = tmp_path / "run"
    lfd.train("synthesis-reach", oracle_demos, out=out, eval_episodes=5)
    lfd.train("synthesis-reach", oracle_demos, out=out, eval_episodes=5)  # the same run: resumed
    with pytest.raises(OutputError, match=r"overwrite=True in Python"):
        lfd.train("synthesis-reach", oracle_demos, out=out, eval_episodes=5, eps=0.3)
    lfd.train("synthesis-reach", oracle_demos, out=out, eval_episodes=5, eps=0.3, overwrite=True)
    assert json.loads((out / "metrics.json").read_text())["config"]["eps"] == 0.3
    with pytest.raises(TypeError, match="overwrite must be True or False"):
        lfd.train("synthesis-reach", oracle_demos, out=out, eval_episodes=5, overwrite="no")


def test_gail_refuses_to_resume_from_files_it_did_not_write(tmp_path, oracle_demos, caplog):
    """A truncated model.zip, a junk reward_net.pt, a cut curve.csv: tracebacks (and, for the
    cut curve, a run that reported 256 steps for 1,280), now one error naming the file."""
    import pickle
    import shutil

    from automata.atomic import OutputError
    from lfd.learners.gail import GAILConfig, train_gail

    cfg = GAILConfig(total_timesteps=2048, n_steps=128, n_envs=4, lr_schedule="constant")
    g = tmp_path / "g"
    train_gail(oracle_demos, ENV, g, cfg, seed=0)
    more = dataclasses.replace(cfg, total_timesteps=4096)
    for name, damage, needle in (
        ("model.zip", lambda b: b[:100], "model.zip: cannot resume from it"),
        ("reward_net.pt", lambda b: b"junk", "reward_net.pt: cannot resume from it"),
        ("curve.csv", lambda b: b"\n".join(b.split(b"\n")[:3]) + b"\n", "curve.csv: holds 2 complete rounds"),
        (
            "trainer_state.pkl",
            lambda b: b[:50],
            "trainer_state.pkl: not the trainer state of this checkpoint",
        ),
        # A whole pickle, but not the one state.json records (checked before it is unpickled), as a
        # run stopped between the trainer state and state.json leaves it.
        (
            "trainer_state.pkl",
            lambda b: pickle.dumps({"round": 4}),
            "it is not the file that state.json records",
        ),
        # The recorded pickle, but state.json says another round.
        (
            "state.json",
            lambda b: b.replace(b'"round": 4', b'"round": 2'),
            "state after round 4, but state.json records round 2",
        ),
    ):
        shutil.copytree(g, tmp_path / "h", dirs_exist_ok=False)
        p = tmp_path / "h" / name
        p.write_bytes(damage(p.read_bytes()))
        with pytest.raises(OutputError, match=needle):
            train_gail(oracle_demos, ENV, tmp_path / "h", more, seed=0)
        shutil.rmtree(tmp_path / "h")
    # A checkpoint of an older version, without the trainer state: resumed, with a warning.
    (g / "trainer_state.pkl").unlink()
    with caplog.at_level("WARNING"):
        _, curve = train_gail(oracle_demos, ENV, g, more, seed=0)
    assert curve[-1]["round"] == 8 and "has no trainer_state.pkl" in caplog.text


@pytest.mark.parametrize("history, obs", [("none", "compact"), ("seen", "compact"), ("none", "egocentric")])
def test_a_resumed_gail_run_is_the_run_that_was_stopped(tmp_path, oracle_demos, history, obs):
    """Stopped after its checkpoint at round 10 of 12 and resumed, GAIL ends with the generator,
    the reward net and the curve of an uninterrupted run, to the bit. Before, the resumed run
    seeded the generators again, restarted every episode and started the discriminator's
    optimizer, its replay buffer and the demonstrations' pass afresh: another run."""
    import torch
    from stable_baselines3 import PPO

    from lfd.learners.gail import GAILConfig, read_curve, train_gail

    cfg = GAILConfig(total_timesteps=6144, n_steps=128, n_envs=4, history=history, obs=obs)

    def interrupt(done, total):
        if done > 10 * 512:
            raise KeyboardInterrupt

    train_gail(oracle_demos, ENV, tmp_path / "a", cfg, seed=2)
    with pytest.raises(KeyboardInterrupt):
        train_gail(oracle_demos, ENV, tmp_path / "b", cfg, seed=2, progress=interrupt)
    assert (tmp_path / "b" / "trainer_state.pkl").is_file()
    train_gail(oracle_demos, ENV, tmp_path / "b", cfg, seed=2)
    ca, cb = (read_curve(tmp_path / x / "curve.csv") for x in "ab")
    assert [{**r, "wall_time": 0} for r in ca] == [{**r, "wall_time": 0} for r in cb]
    for name, read in (
        ("model.zip", lambda p: PPO.load(p, device="cpu").policy.state_dict()),
        ("reward_net.pt", lambda p: torch.load(p, weights_only=True)),
    ):
        pa, pb = read(tmp_path / "a" / name), read(tmp_path / "b" / name)
        assert pa.keys() == pb.keys() and all(torch.equal(pa[k], pb[k]) for k in pa), name
    assert (tmp_path / "a" / "reward_net.pt").read_bytes() == (tmp_path / "b" / "reward_net.pt").read_bytes()
