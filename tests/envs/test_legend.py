"""Named labels: the legend after a layout's map, terminal letters, and the built-in task layouts."""

import numpy as np
import pytest

import envs
from envs import EnvSpec, LayoutError, compile_mdp, load_layout, parse_layout
from envs.layouts import (
    ALTERNATE_LAVA_COMPARISON_NARROW,
    ALTERNATE_LAVA_COMPARISON_WIDE,
    LAVA_COMPARISON,
)

PIT = """
#######
#>.x.G#
#.w.L.#
#######

w: water colour=blue
x: pit terminal
G: home
"""


def test_legend_names_letters_and_keeps_g_and_l_meanings():
    lay = parse_layout(PIT, name="pit")
    assert lay.labels == ("empty", "home", "lava", "water", "pit")
    assert lay.label_at(3, 1) == "pit" and lay.label_at(2, 2) == "water" and lay.label_at(5, 1) == "home"
    assert lay.terminal_chars == {"G", "L", "x"}
    assert lay.terminal_labels == ("home", "lava", "pit")
    m = compile_mdp(lay)
    names = np.array(m.labels)[m.label_of]
    # G is still the rewarded terminal; the pit and lava are terminal without reward; water is floor.
    assert set(names[m.terminal]) == {"home", "lava", "pit"}
    assert set(names[m.R > 0]) == {"home"}
    assert not m.terminal[names == "water"].any()
    pit = np.flatnonzero(names == "pit")
    D = m.T_dense
    assert np.allclose(D[pit, :, :][np.arange(len(pit)), :, pit], 1.0)  # absorbing


def test_the_drying_layout_is_the_issues_map_with_wombats_labels():
    lay = LAVA_COMPARISON
    assert (lay.width, lay.height, lay.start, lay.start_dir) == (10, 10, (3, 5), 0)
    assert lay.labels == ("empty", "recharge", "lava", "carpet", "water")
    assert sorted(lay.goals) == [(1, 1), (1, 8), (8, 1), (8, 8)]
    water = [(x, y) for y, r in enumerate(lay.rows) for x, c in enumerate(r) if c == "w"]
    carpet = [(x, y) for y, r in enumerate(lay.rows) for x, c in enumerate(r) if c == "c"]
    # wombats' LavaComparison(drying_off_task=True): water at x in {4, 5}, y in 3..6; carpet at
    # x in 3..6 on rows 1 and 8; lava blocks of 4 cells top left/right and 3 bottom left/right.
    assert sorted(water) == sorted((x, y) for x in (4, 5) for y in range(3, 7))
    assert sorted(carpet) == sorted((x, y) for x in range(3, 7) for y in (1, 8))
    assert len(lay.lava) == 14
    for alt, size in (
        (ALTERNATE_LAVA_COMPARISON_WIDE, (20, 13)),
        (ALTERNATE_LAVA_COMPARISON_NARROW, (21, 9)),
    ):
        assert (alt.width, alt.height) == size and alt.labels == lay.labels
        assert alt.start == (2, alt.height - 2) and alt.start_dir == 0


@pytest.mark.parametrize("lay", [parse_layout(PIT, name="pit"), LAVA_COMPARISON])
def test_text_round_trip_and_env_spec(lay):
    assert parse_layout(lay.to_text(), name=lay.name) == lay
    spec = EnvSpec.resolve(lay)
    d = spec.to_dict()
    assert "\n\n" in d["map"] and d["map"].endswith(lay.legend[-1].to_line())
    back = EnvSpec.from_dict(d)
    assert back == spec and back.sha256 == spec.sha256
    assert back.mdp().labels == spec.mdp().labels
    # The legend is part of the map's identity: the same map without it is another env.
    bare = EnvSpec.resolve(parse_layout(lay.to_ascii(), name=lay.name))
    assert bare.layout_sha256 != spec.layout_sha256


def test_layouts_without_legend_keep_their_text_and_hash():
    for name in ("DistShift1", "DistShift2", "DistShift3", "DistShift3a", "Waypoints"):
        lay = envs.get_layout(name)
        assert lay.legend == () and lay.to_text() == lay.to_ascii()


def test_legend_may_follow_the_map_directly(tmp_path):
    p = tmp_path / "tight.txt"
    p.write_text("#####\n#>wG#\n#####\nw: water\n")
    assert load_layout(p).labels == ("empty", "atGoal", "lava", "water")


@pytest.mark.parametrize(
    "legend, needle",
    [
        ("w water", "line 5: expected 'X: name [terminal] [colour=C]' in the legend, got 'w water'"),
        (". : floor", "line 5: '.' cannot be named; the legend names a-z, G or L"),
        ("q: queue", "line 5: 'q' is not on the map"),
        ("w:", "line 5: 'w' has no label name"),
        ("w: wet water", "line 5: unknown option 'water'"),
        ("w: 9lives", "line 5: bad label name '9lives'"),
        ("w: water colour=pink", "line 5: unknown colour 'pink'"),
        ("G: home terminal", "line 5: G is always terminal"),
        ("L: fire colour=red", "line 5: L is drawn as MiniGrid's lava; it has no colour"),
        ("w: water\nw: wet", "line 6: 'w' is named twice (first on line 5)"),
        ("w: lava", "line 5: the label 'lava' of 'w' is already the label of 'L'"),
        ("w: empty", "line 5: the label 'empty' of 'w' is already the label of the floor ('.')"),
        ("w: x", "line 5: the label 'x' of 'w' is already the label of 'x'"),
        ("G: home\nw: home", "line 6: the label 'home' of 'w' is already the label of 'G'"),
    ],
)
def test_bad_legends_fail_with_file_line_and_reason(tmp_path, legend, needle):
    p = tmp_path / "bad.txt"
    p.write_text("#######\n#>wx.G#\n#######\n\n" + legend + "\n")
    with pytest.raises(LayoutError) as e:
        load_layout(p)
    msg = str(e.value)
    no, reason = needle.removeprefix("line ").split(": ", 1)  # FILE:LINE: reason, as trace files
    assert msg.startswith(f"{p}:{no}: ") and reason in msg, msg


def test_minigrid_ends_the_episode_on_a_terminal_letter():
    env = envs.make_env(parse_layout(PIT, name="pit"), slip=0.0)
    _, info = env.reset(seed=0)
    assert info["label"] == "empty"
    _, r, term, _, info = env.step(2)  # (1,1) -> (2,1)
    assert not term and info["label"] == "empty"
    _, r, term, trunc, info = env.step(2)  # -> the pit at (3,1)
    assert term and not trunc and r == 0.0 and info["label"] == "pit"
    assert env.mdp.terminal[info["state"]]


def test_minigrid_and_the_model_agree_on_every_step_of_a_legend_layout():
    """Every (state, action) of the slip-free model does what the MiniGrid env does, terminal
    letters and renamed labels included."""
    lay = parse_layout(PIT, name="pit")
    m = compile_mdp(lay, slip=0.0)
    env = envs.make_env(lay, slip=0.0)
    env.reset(seed=0)
    D = m.T_dense
    for s in np.flatnonzero(~m.terminal):
        for a in range(3):
            env.reset(seed=0, options={"start_state": int(s)})
            _, r, term, _, info = env.step(a)
            s2 = info["state"]
            assert D[s, a, s2] == 1.0, (m.states[s], a)
            assert term == bool(m.terminal[s2]) and info["label"] == m.labels[m.label_of[s2]]
            assert np.isclose(r, m.R[s2] * m.step_reward(1))


def test_reset_start_state_option():
    env = envs.make_env("LavaComparison")
    m = env.mdp
    s = m.state_of(4, 4, 1)  # in the water, facing down
    _, info = env.reset(seed=3, options={"start_state": s})
    assert info["state"] == s and info["label"] == "water"
    _, info = env.reset(seed=3)
    assert info["state"] == m.start_state
    with pytest.raises(ValueError, match="terminal"):
        env.reset(options={"start_state": int(np.flatnonzero(m.terminal)[0])})
    with pytest.raises(ValueError, match="not a state"):
        env.reset(options={"start_state": m.n_states})
