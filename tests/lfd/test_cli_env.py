import json

from typer.testing import CliRunner

from lfd.cli import app

runner = CliRunner()


def test_env_info_json():
    r = runner.invoke(app, ["env", "info", "SlipperyDistShift1-v0", "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["n_states"] == 140 and info["n_actions"] == 3
    assert info["labels"] == ["empty", "atGoal", "lava"]
    assert info["horizon"] == 100
    assert 0.85 < info["optimal_value"] < 0.9


def test_env_show_ascii_and_png(tmp_path):
    png = tmp_path / "ds1.png"
    r = runner.invoke(app, ["env", "show", "SlipperyDistShift1-v0", "--png", str(png)])
    assert r.exit_code == 0, r.output
    assert "#>.LLL.G#" in r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_option_taken_for_a_path_is_refused(tmp_path, monkeypatch):
    """`--png --help` wrote a picture named `--help` (click gives `--png` the next word); an output
    named `--...` is refused, in one line, and nothing is written. An output folder too."""
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["env", "show", "SlipperyDistShift1-v0", "--png", "--help"])
    assert r.exit_code == 2 and "--help: looks like an option, not a path for the picture" in r.output
    r = runner.invoke(app, ["demos", "record", "SlipperyDistShift1-v0", "--out", "--json", "-n", "1"])
    assert r.exit_code == 2 and "--json: looks like an option" in r.output
    assert not list(tmp_path.iterdir())


def test_env_info_on_own_layout_file(tmp_path):
    p = tmp_path / "mine.txt"
    p.write_text("#######\n#>...G#\n#..L..#\n#######\n")
    r = runner.invoke(app, ["env", "info", str(p), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["n_states"] == 4 * 10


def test_bad_layout_file_is_one_clear_line(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("#####\n#>.?#\n#####\n")
    r = runner.invoke(app, ["env", "info", str(p)])
    assert r.exit_code == 2
    assert "bad.txt:2: row 1, column 3: unknown character" in r.stderr
    assert "Traceback" not in r.output


def test_env_show_png_of_own_layout_file(tmp_path):
    """A layout file works for the picture too (it used to go through gym.make, which needs an id)."""
    p = tmp_path / "mine.txt"
    p.write_text("#######\n#>..a.#\n#.LL..#\n#....G#\n#######\n")
    png = tmp_path / "mine.png"
    r = runner.invoke(app, ["env", "show", str(p), "--png", str(png)])
    assert r.exit_code == 0, r.output
    assert "#>..a.#" in r.stdout
    import imageio.v3 as iio

    img = iio.imread(png)
    assert img.shape[:2] == (5 * 32, 7 * 32)  # MiniGrid draws 32 pixels a cell
