"""The union of several layouts as one model (envs.multilayout), flat observations, and
generated-layout names with ranges."""

import numpy as np
import pytest

import envs
from envs import ModelError, ObsConfig, compile_mdp, observation_table, union_mdp, union_parts
from envs.generate import layout_family
from envs.multilayout import layout_values, union_offsets
from envs.observations import ObservationError
from envs.spec import EnvSpec


def _models(n=3, split="train"):
    return [compile_mdp(lay) for lay in layout_family("train", n, split=split)]


def test_union_optimum_is_the_weighted_mean_of_the_layouts():
    ms = _models(3)
    u = union_mdp(ms)
    assert u.n_states == sum(m.n_states for m in ms)
    assert u.optimal_value == pytest.approx(np.mean([m.optimal_value for m in ms]), abs=1e-12)
    w = [0.5, 0.3, 0.2]
    uw = union_mdp(ms, weights=w)
    assert uw.optimal_value == pytest.approx(sum(wi * m.optimal_value for wi, m in zip(w, ms)), abs=1e-12)
    assert union_parts(u) == tuple(ms) and union_parts(ms[0]) is None


def test_union_blocks_never_cross_and_policies_evaluate_per_layout():
    ms = _models(2)
    u = union_mdp(ms)
    off = union_offsets(u)
    T = u.T.tocoo()
    src_layout = np.searchsorted(off, T.row // u.n_actions, side="right") - 1
    dst_layout = np.searchsorted(off, T.col, side="right") - 1
    assert (src_layout == dst_layout).all()
    rng = np.random.default_rng(0)
    pi = rng.integers(0, u.n_actions, size=u.n_states)
    per = [m.policy_value(pi[off[i] : off[i + 1]]) for i, m in enumerate(ms)]
    assert u.policy_value(pi) == pytest.approx(np.mean(per), abs=1e-12)
    occ = layout_values(u, u.init)
    assert occ == pytest.approx([0.5, 0.5])


def test_union_observation_tables_are_the_layouts_stacked():
    ms = _models(2)
    u = union_mdp(ms)
    off = union_offsets(u)
    for t in ("egocentric", "full", "compact"):
        tab = np.asarray(observation_table(u, t))
        for i, m in enumerate(ms):
            np.testing.assert_array_equal(tab[off[i] : off[i + 1]], np.asarray(observation_table(m, t)))
    flat = np.asarray(observation_table(u, ObsConfig(type="egocentric", flat=True)))
    assert flat.shape == (u.n_states, 7 * 7 * 3) and flat.dtype == np.float32
    np.testing.assert_array_equal(flat.reshape(-1, 7, 7, 3), np.asarray(observation_table(u, "egocentric")))


def test_union_refuses_mismatched_layouts_and_sizes():
    small = compile_mdp(layout_family("train", 1, width=7, height=5)[0])
    big = _models(1)[0]
    with pytest.raises(ObservationError, match="several"):
        observation_table(union_mdp([small, big]), "full")
    assert np.asarray(observation_table(union_mdp([small, big]), "egocentric")).shape[1:] == (7, 7, 3)
    with pytest.raises(ModelError, match="at least one"):
        union_mdp([])
    with pytest.raises(ModelError, match="probabilities"):
        union_mdp([big, big], weights=[0.9, 0.3])
    with pytest.raises(ObservationError, match="not both"):
        ObsConfig(type="egocentric", flat=True, as_dict=True)


def test_generated_names_and_ranges():
    assert envs.expand_env_names("generated:train:0-2,SlipperyDistShift1-v0") == [
        "generated:train:0",
        "generated:train:1",
        "generated:train:2",
        "SlipperyDistShift1-v0",
    ]
    assert envs.expand_env_names(["generated:train:heldout:3-4"]) == [
        "generated:train:heldout:3",
        "generated:train:heldout:4",
    ]
    with pytest.raises(envs.LayoutError, match="A <= B"):
        envs.expand_env_names("generated:train:5-2")
    train = layout_family("train", 3, split="train")[2]
    held = layout_family("train", 2, split="heldout")[1]
    assert EnvSpec.resolve("generated:train:2").layout.to_ascii() == train.to_ascii()
    assert EnvSpec.resolve("generated:train:heldout:1").layout.to_ascii() == held.to_ascii()
