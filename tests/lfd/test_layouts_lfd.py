"""Imitation over observations that can generalize: demonstrations on several layouts, BC and GAIL
over MiniGrid's views, their manifests, exact evaluation against MiniGrid's own env, and synthesis
from the traces of many layouts."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import envs
import lfd
from automata import read_traces
from lfd.cli import app
from lfd.demos import DemosError, Starts, load_demos, record_layout_demos, save_demos
from lfd.exact import exact
from lfd.policies import ObsKind, PolicyError, load, oracle_policy, policy_for_env

TRAIN3 = "generated:train:0-2"
DS = ["SlipperyDistShift1-v0", "SlipperyDistShift2-v0", "SlipperyDistShift3-v0"]


def _oracle(spec):
    return oracle_policy(spec.mdp())


@pytest.fixture(scope="module")
def demos3():
    """10 oracle demonstrations on each of 3 generated training layouts, half from random starts."""
    return record_layout_demos(_oracle, [TRAIN3], n=10, seed=0, starts=Starts(0.5))


@pytest.fixture(scope="module")
def bc_ego(demos3, tmp_path_factory):
    out = tmp_path_factory.mktemp("bc_ego")
    res = lfd.train("bc", demos3, out=out, seed=0, eval_episodes=0, obs="egocentric", n_epochs=100)
    return out, res


def test_demonstrations_on_several_layouts_round_trip(tmp_path, demos3):
    assert len(demos3) == 30 and demos3.n_layouts == 3
    assert list(demos3.layout_index) == [0] * 10 + [1] * 10 + [2] * 10
    for i, s in enumerate(demos3.states):  # each trajectory is a run of its own layout's model
        m = demos3.env_of(i).mdp()
        assert s.max() < m.n_states and m.terminal[s[-1]] and m.R[s[-1]] > 0
    d = save_demos(demos3, tmp_path / "demos")
    meta = json.loads((d / "meta.json").read_text())
    assert [e["layout_sha256"] for e in meta["layouts"]] == [e.layout_sha256 for e in demos3.envs]
    assert meta["layout_of"] == list(demos3.layout_of)
    back = load_demos(d)
    assert [e.sha256 for e in back.envs] == [e.sha256 for e in demos3.envs]
    assert back.layout_of == demos3.layout_of and back.labels == demos3.labels
    assert read_traces(d / "traces.jsonl") == demos3.labels  # every layout's traces, in order
    assert load_demos(d, env="generated:train:2").env.name == "generated:train:2"
    with pytest.raises(DemosError, match="not SlipperyDistShift1-v0"):
        load_demos(d, env="SlipperyDistShift1-v0")
    # the first k layouts' demonstrations (1 of 10 of 100), and a subset keeping its layouts
    one = back.on_layouts(1)
    assert one.n_layouts == 1 and len(one) == 10 and one.env.name == "generated:train:0"
    assert back.on_layouts(2).n_layouts == 2 and back.subset(11).layout_of == (0,) * 10 + (1,)
    meta["layout_of"][0] = 7
    (d / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(DemosError, match="layout_of"):
        load_demos(d)


def test_layout_demos_refuse_a_repeated_layout_and_observe_each_layout():
    with pytest.raises(DemosError, match="same layout"):
        record_layout_demos(_oracle, ["generated:train:0", "generated:train:0"], n=1)
    d = record_layout_demos(_oracle, ["generated:train:0", "SlipperyDistShift3-v0"], n=2, seed=1)
    trajs = d.to_imitation(obs=envs.ObsConfig(type="egocentric", flat=True))
    for t, (i, s) in zip(trajs, enumerate(d.states)):
        table = np.asarray(
            envs.observation_table(d.env_of(i).mdp(), envs.ObsConfig(type="egocentric", flat=True))
        )
        np.testing.assert_array_equal(t.obs, table[s])
        assert t.infos[0]["layout"] == d.env_of(i).name
    with pytest.raises(DemosError, match="no one model"):
        d.to_imitation(envs.make_mdp("SlipperyDistShift3-v0"))


def test_cli_records_a_range_of_generated_layouts(tmp_path):
    out = tmp_path / "demos"
    r = CliRunner().invoke(
        app,
        [
            "demos",
            "record",
            "oracle",
            "--env",
            "generated:train:0-3",
            "--n",
            "2",
            "--out",
            str(out),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["n"] == 8 and len(info["layouts"]) == 4 and info["success_rate"] > 0.5
    assert load_demos(out).n_layouts == 4
    bad = CliRunner().invoke(
        app, ["demos", "record", "oracle", "--env", "generated:train:3-1", "--out", str(tmp_path / "x")]
    )
    assert bad.exit_code == 2 and "A <= B" in bad.output and "Traceback" not in bad.output


def test_an_egocentric_policy_runs_on_any_layout_and_a_compact_one_is_bound_to_its_size(
    bc_ego, demos3, tmp_path
):
    out, res = bc_ego
    loaded = load(out)
    m = loaded.manifest
    assert m.observation.kind is ObsKind.egocentric and m.observation.config.view_size == 7
    assert m.extra["layouts"] == [e.name for e in demos3.envs]
    small = envs.EnvSpec.resolve(envs.layout_family("small", 1, width=7, height=5)[0])
    for env in [*DS, "generated:train:heldout:0", small]:
        placed = policy_for_env(loaded, env)
        assert not placed.replanned
        assert exact(placed.policy, envs.EnvSpec.resolve(env).mdp()) is not None
    # the same policy after loading: the same action in every state of an unseen layout
    mdp3 = envs.make_mdp("SlipperyDistShift3-v0")
    np.testing.assert_array_equal(loaded.policy.table(mdp3), res.policy.table(mdp3))
    compact = lfd.train(
        "bc", demos3, out=tmp_path / "c", seed=0, eval_episodes=0, n_epochs=2, obs="egocentric+compact"
    )
    assert compact.policy.observation is ObsKind.egocentric_compact
    with pytest.raises(PolicyError, match="is 7x5"):
        policy_for_env(load(tmp_path / "c"), small)
    assert not policy_for_env(load(tmp_path / "c"), "SlipperyDistShift3-v0").replanned  # 9x7, as trained


def test_bc_over_views_is_deterministic_and_learns_the_training_layouts(demos3, bc_ego, tmp_path):
    from lfd.learners.bc import BCConfig, train_bc

    _, res = bc_ego
    union = envs.union_mdp([e.mdp() for e in demos3.envs])
    # the curve is the exact return on the union of the training layouts: the mean of theirs
    per = [exact(res.policy, e.mdp()).expected_return for e in demos3.envs]
    assert res.curve[-1]["true_return"] == pytest.approx(np.mean(per), abs=1e-9)
    assert np.mean(per) > 0.5 * union.optimal_value
    cfg = BCConfig(obs="full", n_epochs=2)
    a, _ = train_bc(demos3, demos3.env, cfg, seed=3)
    b, _ = train_bc(demos3, demos3.env, cfg, seed=3)
    np.testing.assert_array_equal(a.table(union), b.table(union))
    with pytest.raises(ValueError, match="obs must be one of"):
        BCConfig(obs="pixels")
    with pytest.raises(ValueError, match="appended to the compact"):
        BCConfig(obs="egocentric", history="seen")


@pytest.mark.parametrize("env", ["SlipperyDistShift1-v0", "generated:train:heldout:1"])
def test_exact_evaluation_of_an_egocentric_policy_equals_monte_carlo_in_minigrid(bc_ego, env):
    """The policy reads MiniGrid's own gen_obs in the env (ObsTypeWrapper) and the precomputed
    table in the exact evaluation; greedy and sampling, within 3 standard errors."""
    from lfd.evaluation import evaluate
    from lfd.policies import SB3Policy
    from lfd.rollout import policy_env

    out, _ = bc_ego
    pol = load(out).policy
    mdp = envs.make_mdp(env)
    table = pol.table(mdp)
    genv = policy_env(pol, envs.make_env(env))
    obs, info = genv.reset(seed=0)
    for t in range(30):  # the action from MiniGrid's observation is the table's at that state
        a = pol.act(obs, info, t)
        assert a == table[info["state"]]
        obs, _, term, trunc, info = genv.step(a)
        if term or trunc:
            break
    stoch = SB3Policy(pol.model, name="bc-sampling", deterministic=False, obs=pol.obs_config)
    for p, kind in ((pol, "greedy"), (stoch, "sampling")):
        ev = evaluate(p, env, episodes=400, seed=1)
        ex = exact(p, mdp, stochastic=kind == "sampling")
        se_ret = max(ev.return_se, 1e-3)
        assert abs(ev.mean_return - ex.expected_return) <= 3 * se_ret + 1e-9, (kind, ev, ex)
        se_succ = max(np.sqrt(ex.p_success * (1 - ex.p_success) / 400), 1e-3)
        assert abs(ev.success_rate - ex.p_success) <= 3 * se_succ + 1e-9, (kind, ev, ex)
    assert 0 < exact(stoch, mdp, stochastic=True).p_success < 1  # a sampled policy: not a trivial check


@pytest.mark.parametrize("obs", ["egocentric", "compact"])
def test_gail_over_several_layouts(demos3, tmp_path, obs):
    res = lfd.train(
        "gail",
        demos3,
        out=tmp_path / "gail",
        seed=0,
        eval_episodes=0,
        obs=obs,
        total_timesteps=256,
        n_envs=2,
        n_steps=128,
        batch_size=64,
        n_epochs=1,
    )
    assert len(res.curve) == 1 and res.env_interactions == 256
    loaded = load(tmp_path / "gail")
    assert loaded.manifest.observation.kind is ObsKind(obs)
    mdp3 = envs.make_mdp("SlipperyDistShift3-v0")
    np.testing.assert_array_equal(loaded.policy.table(mdp3), res.policy.table(mdp3))
    union = envs.union_mdp([e.mdp() for e in demos3.envs])
    assert res.curve[-1]["true_return"] == pytest.approx(exact(res.policy, union).expected_return, abs=1e-9)


def test_synthesis_learns_one_spec_from_every_layout_and_replans_on_each(demos3, tmp_path):
    res = lfd.train("synthesis-reach", demos3, env="generated:train:1", out=tmp_path / "syn", eval_episodes=0)
    assert res.env.name == "generated:train:1" and res.info["traces_learned_from"] == len(demos3)
    loaded = load(tmp_path / "syn")
    for env in ("generated:train:heldout:0", "SlipperyDistShift3-v0"):
        placed = policy_for_env(loaded, env)
        mdp = envs.make_mdp(env)
        assert placed.replanned
        # its own value as it plans is what its closed loop achieves; no lava (never demonstrated)
        cl = placed.policy.closed_loop(mdp)
        assert cl.p_goal > 0.5 and cl.p_lava < 0.05


def test_a_learner_of_one_model_refuses_demonstrations_of_several_layouts(demos3, tmp_path):
    with pytest.raises(DemosError, match="span 3 layouts"):
        lfd.train("mce-irl", demos3, out=tmp_path / "mce", eval_episodes=0)
    with pytest.raises(DemosError, match="not SlipperyDistShift1-v0"):
        lfd.train("bc", demos3, env="SlipperyDistShift1-v0", out=tmp_path / "bc", eval_episodes=0)
    with pytest.raises(DemosError, match="history feature"):
        lfd.train("bc", demos3, out=tmp_path / "bc-seen", eval_episodes=0, history="seen")
