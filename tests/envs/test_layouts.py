import pytest

from envs import DISTSHIFT1, DISTSHIFT2, LayoutError, load_layout, parse_layout


def test_distshift_layouts_match_minigrid_spec():
    for lay, strip2 in ((DISTSHIFT1, 2), (DISTSHIFT2, 5)):
        assert (lay.width, lay.height) == (9, 7)
        assert lay.start == (1, 1) and lay.start_dir == 0
        assert lay.goals == [(7, 1)]
        assert sorted(lay.lava) == sorted([(x, y) for x in (3, 4, 5) for y in (1, strip2)])
        assert lay.labels == ("empty", "atGoal", "lava")


def test_waypoint_letters_become_labels():
    lay = parse_layout("#####\n#>aG#\n#b..#\n#####")
    assert lay.labels == ("empty", "atGoal", "lava", "a", "b")
    assert lay.label_at(2, 1) == "a" and lay.label_at(1, 2) == "b" and lay.label_at(3, 1) == "atGoal"


@pytest.mark.parametrize(
    "text, needle",
    [
        ("#####\n#>..#\n#####", "no goal"),
        ("#####\n#..G#\n#####", "no agent"),
        ("#####\n#>?G#\n#####", "bad.txt:2: row 1, column 2: unknown character '?'"),
        ("#####\n#>.G#\n####", "bad.txt:3: row 2 has 4 columns but row 0 has 5"),
        ("#####\n.>.G#\n#####", "bad.txt:2: row 1, column 0: the border must be wall"),
        ("#####\n#>>G#\n#####", "bad.txt:2: row 1, column 2: a second agent"),
        # the line in the file (from 1) after blank lines, beside the map's row (from 0)
        ("\n\n#####\n#>?G#\n#####", "bad.txt:4: row 1, column 2: unknown character '?'"),
    ],
)
def test_malformed_layouts_name_row_and_column(text, needle):
    with pytest.raises(LayoutError) as e:
        parse_layout(text, name="bad.txt")
    assert needle in str(e.value)
    assert str(e.value).startswith("bad.txt:")


def test_trailing_spaces_and_tabs_after_a_row_are_not_cells():
    """Editors leave them; the border is wall, so they cannot be floor (they were "ragged rows")."""
    assert parse_layout("#####  \n#>.G#\t\n#####\n").rows == parse_layout("#####\n#>.G#\n#####\n").rows


def test_layout_file_errors_name_the_file(tmp_path):
    p = tmp_path / "mine.txt"
    p.write_text("#####\n#>.X#\n#####\n")
    with pytest.raises(LayoutError, match=r"mine\.txt:2: row 1, column 3"):
        load_layout(p)
    with pytest.raises(LayoutError, match="cannot read"):
        load_layout(tmp_path / "missing.txt")


def test_ascii_roundtrip():
    """Drawing a layout and parsing the drawing gives the same layout back (agent included)."""
    for lay in (DISTSHIFT1, DISTSHIFT2, parse_layout("#####\n#a.v#\n#LbG#\n#####", name="x")):
        back = parse_layout(lay.to_ascii(), name=lay.name)
        assert back == lay
        assert (back.start, back.start_dir, back.rows) == (lay.start, lay.start_dir, lay.rows)
    # The drawing shows the agent where it starts, facing its way.
    assert DISTSHIFT1.to_ascii().splitlines()[1] == "#>.LLL.G#"
