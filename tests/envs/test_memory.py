"""Label memories: the history features against their definitions, tracked the same way in the
vector envs, the MiniGrid wrapper and the exact table."""

import numpy as np
import pytest

import envs
from envs import (
    CompactObsWrapper,
    HistoryConfig,
    LabelMemory,
    LabelMemoryError,
    MemoryObsWrapper,
    TabularVectorEnv,
    last_labels,
    seen_labels,
)

LABELS = ("empty", "recharge", "lava", "carpet", "water")


def test_seen_and_last_k_features_are_their_definitions():
    rng = np.random.default_rng(0)
    seen, last2, last3 = seen_labels(LABELS), last_labels(LABELS, 2), last_labels(LABELS, 3)
    pool = [*LABELS, "elsewhere"]
    for _ in range(200):
        trace = list(rng.choice(pool, size=rng.integers(1, 8)))
        for mem in (seen, last2, last3):
            m = mem.start(trace[0])
            for x in trace[1:]:
                m = mem.step(m, x)
            f = mem.features[m]
            if mem is seen:
                want = [float(lab in trace) for lab in LABELS] + [float(any(x not in LABELS for x in trace))]
            else:
                k, B = (2, 7) if mem is last2 else (3, 7)
                want = np.zeros(k * B)
                recent = trace[::-1][:k]
                for j in range(k):
                    slot = (
                        0
                        if j >= len(recent)
                        else (LABELS.index(recent[j]) + 1 if recent[j] in LABELS else B - 1)
                    )
                    want[j * B + slot] = 1.0
            assert np.array_equal(f, np.asarray(want, dtype=np.float32)), (mem.name, trace)


def test_history_config_parses_the_settings():
    assert str(HistoryConfig.parse("none")) == "none" and HistoryConfig.parse("none").memory(LABELS) is None
    assert HistoryConfig.parse("seen").memory(LABELS).n_memory == 64
    h = HistoryConfig.parse("last-3")
    assert (h.k, str(h)) == (3, "last-3") and h.memory(LABELS).n_features == 21
    for bad in ("last-0", "last", "seen-2", "all"):
        with pytest.raises(LabelMemoryError, match="none, seen or last-k"):
            HistoryConfig.parse(bad)


def test_table_is_the_step_function_on_labels():
    mdp = envs.make_mdp("LavaComparison")
    mem = last_labels(mdp.labels, 2)
    tab = mem.table(mdp)
    names = mdp.label_names(np.arange(mdp.n_states))
    for m in range(mem.n_memory):
        for s in range(0, mdp.n_states, 7):
            assert tab[m, s] == mem.step(m, names[s])
    d = mem.to_dict()
    back = LabelMemory.from_dict(d)
    assert np.array_equal(back.delta, mem.delta) and np.array_equal(back.features, mem.features)


@pytest.mark.parametrize("history", ["seen", "last-2"])
def test_vector_envs_and_the_minigrid_wrapper_serve_the_same_observations(history):
    """Slip-free, the same actions give the same trajectory in all three; the observations
    (compact + memory features) and the memories agree at every step."""
    from envs import SB3TabularVecEnv

    mdp = envs.make_mdp("LavaComparison", slip=0.0)
    mem = HistoryConfig.parse(history).memory(mdp.labels)
    # Into the water at (4, 5), down through it to the carpet at (4, 8), west along it into lava.
    actions = [2, 1, 2, 2, 2, 1, 2, 2, 2]
    genv = MemoryObsWrapper(CompactObsWrapper(envs.make_env("LavaComparison", slip=0.0)), mem)
    o_g, info = genv.reset(seed=0)
    sb3 = SB3TabularVecEnv(mdp, num_envs=1, obs="compact", memory=mem, seed=0)
    gym_v = TabularVectorEnv(mdp, num_envs=1, obs="compact", memory=mem, seed=0)
    o_s = sb3.reset()
    o_v, _ = gym_v.reset()
    labels = [info["label"]]
    assert (
        genv.observation_space.shape
        == sb3.observation_space.shape
        == (mdp.features.shape[1] + mem.n_features,)
    )
    assert np.array_equal(o_g, o_s[0]) and np.array_equal(o_g, o_v[0])
    for a in actions:
        o_g, _, _, _, info = genv.step(a)
        o_s, _, done, infos = sb3.step(np.array([a]))
        o_v, _, _, _, vinfo = gym_v.step(np.array([a]))
        labels.append(info["label"])
        assert info["memory"] == infos[0]["memory"] == vinfo["memory"][0]
        if done[0]:
            assert np.array_equal(o_g, infos[0]["terminal_observation"])
            break
        assert np.array_equal(o_g, o_s[0]) and np.array_equal(o_g, o_v[0])
    assert labels == ["empty", "water", "water", "water", "empty", "carpet", "carpet", "carpet", "lava"]


def test_accept_reward_pays_the_goal_only_where_the_memory_accepts():
    from envs import SB3TabularVecEnv

    mdp = envs.make_mdp("DistShift1")
    # The "seen" memory with two sets of accepting states: where "empty" was seen (every run: the
    # start cell is empty) and nowhere.
    seen = seen_labels(mdp.labels)
    bits = seen.features
    acc_all = LabelMemory(seen.labels, seen.delta, seen.initial, seen.features, "t", bits[:, 0] > 0)
    acc_none = LabelMemory(
        seen.labels, seen.delta, seen.initial, seen.features, "t", np.zeros(len(bits), bool)
    )
    _, pi = mdp.optimal
    for mem, paid in ((acc_all, True), (acc_none, False)):
        venv = SB3TabularVecEnv(mdp, num_envs=16, obs="compact", memory=mem, accept_reward=True, seed=1)
        venv.reset()
        got = 0.0
        for t in range(40):
            a = pi[min(t, len(pi) - 1)][venv.sim.s]
            _, r, _, _ = venv.step(a)
            got += float(r.sum())
        assert (got > 0) == paid
    with pytest.raises(LabelMemoryError, match="accepting"):
        SB3TabularVecEnv(mdp, num_envs=2, memory=seen, accept_reward=True)
    with pytest.raises(LabelMemoryError, match="flat Box"):
        SB3TabularVecEnv(mdp, num_envs=2, obs="egocentric", memory=seen)


def test_memory_starts_draw_the_first_memory_among_them():
    from envs import SB3TabularVecEnv

    mdp = envs.make_mdp("Waypoints")
    mem = seen_labels(mdp.labels)
    starts = np.array([mem.start("a"), mem.start("b")])  # "a was seen" or "b was seen"
    venv = SB3TabularVecEnv(mdp, num_envs=64, memory=mem, memory_starts=starts, seed=0)
    venv.reset()
    tracker = venv.mem.tracker
    first = mem.table(mdp)[:, venv.sim.s]  # [M, n]: each start memory, then the start cell read
    got = tracker.m
    assert all(m in (first[starts[0], i], first[starts[1], i]) for i, m in enumerate(got))
    assert len(set(got.tolist())) > 1
    with pytest.raises(LabelMemoryError, match="states of the memory"):
        SB3TabularVecEnv(mdp, num_envs=2, memory=mem, memory_starts=[mem.n_memory])


@pytest.mark.parametrize("with_memory", [False, True])
def test_an_env_set_to_another_s_state_goes_on_as_it_would(with_memory):
    """`get_state` then `set_state` on a fresh env of the same model: the next 60 steps (random
    starts, slips, memories drawn among starts) are the ones the first env takes; a state that
    does not fit is a `ValueError`, and leaves the env as it was."""
    import json

    from envs import SB3TabularVecEnv

    mdp = envs.make_mdp("Waypoints")
    mem = seen_labels(mdp.labels) if with_memory else None
    starts = np.array([mem.start("a"), mem.start("b")]) if with_memory else None

    def make():
        return SB3TabularVecEnv(mdp, num_envs=8, memory=mem, memory_starts=starts, random_start=True, seed=4)

    rng = np.random.default_rng(0)
    acts = rng.integers(mdp.n_actions, size=(80, 8))
    a = make()
    a.reset()
    for t in range(20):
        a.step(acts[t])
    state = json.loads(json.dumps(a.get_state()))  # what a checkpoint file holds
    b = make()
    b.set_state(state)
    np.testing.assert_array_equal(b.observe(), a.observe())
    for t in range(20, 80):
        oa, ra, da, ia = a.step(acts[t])
        ob, rb, db, ib = b.step(acts[t])
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(da, db)
        assert [i.get("memory") for i in ia] == [i.get("memory") for i in ib]
    c = make()
    c.reset()
    before = c.get_state()
    sim = state["sim"]
    bad = [
        {**state, "sim": {**sim, "s": sim["s"][:3]}},
        {**state, "sim": {**sim, "s": [mdp.n_states] * 8}},
        {**state, "sim": {**sim, "t": [True] * 8}},
        {**state, "sim": {**sim, "rng": {"bit_generator": "MT19937"}}},
        {**state, "sim": {**sim, "rng": {**sim["rng"], "state": {**sim["rng"]["state"], "state": -1}}}},
        {**state, "seed": "4"},
        {k: v for k, v in state.items() if k != "sim"},
        {**state, "memory": None if with_memory else {"m": [0] * 8, "rng": sim["rng"]}},
    ]
    if with_memory:
        bad.append({**state, "memory": {**state["memory"], "m": [mem.n_memory] * 8}})
    for s in bad:
        with pytest.raises(ValueError):
            c.set_state(s)
        assert c.get_state() == before
