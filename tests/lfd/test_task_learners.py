"""Learners on tasks: the oracle learner, demonstrations from random starts, the history
features for BC and GAIL, and the PPO expert on the task automaton's state."""

import numpy as np
import pytest

import envs
from lfd import learners
from lfd.demos import Starts, load_demos, record_demos, save_demos
from lfd.evaluation import evaluate
from lfd.exact import exact
from lfd.policies import load
from lfd.tasks import TaskOracle, get_task, task_demos, task_stats


@pytest.fixture(scope="module")
def waypoint_demos():
    return task_demos("waypoints", n=20, seed=0)


def test_the_oracle_learner_uses_the_true_task_and_replans(tmp_path):
    task = get_task("drying")
    entry = learners.get("oracle")
    lr = entry.learner()
    assert not lr.uses_demos
    res = lr.train(None, task.env, entry.config(task="drying"), seed=0, out=tmp_path / "o", eval_episodes=20)
    assert res.env_interactions == 0 and res.demonstrations == 0
    assert res.info["p_task"] == pytest.approx(1.0) and res.evaluation.success_rate == 1.0
    loaded = load(tmp_path / "o")
    assert loaded.manifest.kind == "task-oracle"
    mdp = task.env.mdp()
    assert task_stats(loaded.policy, mdp, task.dfa).expected_return == pytest.approx(
        task_stats(res.policy, mdp, task.dfa).expected_return
    )
    for env in task.transfer:
        placed = lr.policy_for(tmp_path / "o", env)
        assert placed.replanned
        assert task_stats(placed.policy, env.mdp(), task.dfa).p_task == pytest.approx(1.0)


def test_demonstrations_from_random_starts_get_wet_and_dry_off(tmp_path):
    task = get_task("drying")
    demos = task_demos(task, n=40, seed=0)
    mdp = task.env.mdp()
    starts = [int(s[0]) for s in demos.states]
    assert starts[0] == mdp.start_state  # random_fraction 0.5: demonstration 0 at the layout's start
    rand = [task.demo_starts.is_random(i) for i in range(40)]
    assert sum(rand) == 20 and all(s == mdp.start_state for s, r in zip(starts, rand) if not r)
    assert sum(s != mdp.start_state for s, r in zip(starts, rand) if r) >= 15
    assert all(task.dfa.accepts(t) for t in demos.traces)  # the oracle satisfies the task from anywhere
    wet = [t for t in demos.traces if "water" in t]
    assert wet and all("carpet" in t[t.index("water") :] for t in wet)
    # Same seed, same demonstrations; the starts survive a save and a load.
    again = task_demos(task, n=40, seed=0)
    assert [list(t) for t in again.traces] == [list(t) for t in demos.traces]
    save_demos(demos, tmp_path / "d")
    back = load_demos(tmp_path / "d")
    assert back.meta["starts"] == {"random_fraction": 0.5} and [int(s[0]) for s in back.states] == starts
    assert Starts(0.0).start_state(mdp, 0, 3) is None


def test_task_oracle_acts_optimally_from_every_start():
    task = get_task("drying")
    oracle = TaskOracle(task.env, task.dfa)
    mdp = oracle.mdp
    s = mdp.state_of(4, 4, 3)  # in the water, facing up
    demos = record_demos(oracle, task.env, n=1, starts=Starts(1.0), seed=0)
    assert int(demos.states[0][0]) != mdp.start_state
    init = np.zeros(mdp.n_states)
    init[s] = 1.0
    st = task_stats(oracle.controller(s), mdp, task.dfa, init=init)
    assert st.p_task == pytest.approx(1.0)


@pytest.mark.parametrize("history", ["seen", "last-3"])
def test_bc_with_a_history_feature_follows_the_waypoints(tmp_path, waypoint_demos, history):
    """Without memory BC cannot follow the route (at the centre facing west it must go on towards a
    the first time and turn to the goal the second); with the labels seen so far it can."""
    task = get_task("waypoints")
    mdp = task.env.mdp()
    entry = learners.get("bc")
    res0 = entry.learner().train(
        waypoint_demos, task.env, entry.config(), 0, tmp_path / "bc0", eval_episodes=0
    )
    res = entry.learner().train(
        waypoint_demos, task.env, entry.config(history=history), 0, tmp_path / "bc", eval_episodes=0
    )
    p0 = task_stats(res0.policy, mdp, task.dfa).p_task
    p = task_stats(res.policy, mdp, task.dfa).p_task
    assert p0 < 0.1 and p > 0.8, (p0, p)
    loaded = load(tmp_path / "bc")
    assert loaded.manifest.kind == "sb3-actor-critic-memory" and loaded.manifest.extra["history"] == history
    assert task_stats(loaded.policy, mdp, task.dfa).p_task == pytest.approx(p)
    # The exact value of the memory policy agrees with Monte Carlo in the MiniGrid env.
    ev = evaluate(loaded.policy, task.env, episodes=300, seed=5)
    assert abs(ev.mean_return - ev.exact_value) <= 3 * max(ev.return_se, 1e-9)
    assert ev.exact_value == pytest.approx(exact(loaded.policy, mdp).expected_return)


def test_gail_with_a_history_feature_trains_saves_and_loads(tmp_path, waypoint_demos):
    task = get_task("waypoints")
    entry = learners.get("gail")
    cfg = entry.config(total_timesteps=2048 * 2, history="seen")
    res = entry.learner().train(waypoint_demos, task.env, cfg, 0, tmp_path / "g", eval_episodes=0)
    assert res.env_interactions == 4096
    loaded = load(tmp_path / "g")
    assert loaded.manifest.kind == "sb3-ppo-memory"
    mdp = task.env.mdp()
    a = task_stats(loaded.policy, mdp, task.dfa)
    assert a.p_task == pytest.approx(task_stats(res.policy, mdp, task.dfa).p_task)
    assert res.curve[-1]["true_return"] == pytest.approx(a.expected_return)
    with pytest.raises(ValueError, match="none, seen or last-k"):
        entry.config(history="last")


def test_the_task_expert_observes_the_dfa_state_and_is_paid_only_on_acceptance(tmp_path):
    task = get_task("drying")
    mdp = task.env.mdp()
    mem = task.memory(mdp)
    venv = envs.SB3TabularVecEnv(mdp, num_envs=4, memory=mem, accept_reward=True, seed=0)
    obs = venv.reset()
    assert obs.shape == (4, mdp.features.shape[1] + mem.n_features)
    assert (obs[:, -mem.n_features :] == mem.features[mem.start("empty")]).all()
    entry = learners.get("expert")
    cfg = entry.config(task="drying", total_timesteps=4096)
    res = entry.learner().train(None, task.env, cfg, 0, tmp_path / "e", eval_episodes=0)
    loaded = load(tmp_path / "e")
    assert loaded.manifest.kind == "sb3-ppo-memory" and loaded.manifest.extra["task"] == "drying"
    assert res.info["p_task"] == pytest.approx(task_stats(loaded.policy, mdp, task.dfa).p_task)
    assert res.curve[-1]["p_task"] == pytest.approx(res.info["p_task"])


@pytest.mark.slow
def test_the_task_expert_learns_the_waypoints(tmp_path):
    """PPO on the compact observation plus the automaton state, paid only on acceptance, learns the
    ordered waypoints that PPO on the goal reward alone cannot express, on at least two of seeds
    0-2 within 100k steps (P(task) >= 0.99, return within 2% of the oracle's). Which seeds learn
    it depends on the machine's floating point: seed 0 did at about 72k steps on an earlier
    machine, and does not within 100k on an AMD EPYC, where seeds 1, 2 and 3 do."""
    task = get_task("waypoints")
    entry = learners.get("expert")
    oracle = learners.get("oracle")
    best = task_stats(
        oracle.learner()
        .train(None, task.env, oracle.config(task="waypoints"), 0, tmp_path / "o", eval_episodes=0)
        .policy,
        task.env.mdp(),
        task.dfa,
    ).expected_return
    learned = []
    for seed in (0, 1, 2):
        res = entry.learner().train(
            None,
            task.env,
            entry.config(task="waypoints", total_timesteps=100_000),
            seed,
            tmp_path / f"e{seed}",
            eval_episodes=0,
        )
        learned.append(res.info["p_task"] >= 0.99 and res.info["exact_value"] >= 0.98 * best)
        if sum(learned) >= 2:
            break
    assert sum(learned) >= 2, learned
