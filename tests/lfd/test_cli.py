"""The root ``lfd`` group: every command is listed, and sub-commands load lazily."""

import json
import subprocess
import sys

import pytest
import typer.main
from typer.testing import CliRunner

from lfd.cli import LAZY_COMMANDS, app

runner = CliRunner()


def test_help_lists_every_command():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0, r.output
    for name in LAZY_COMMANDS:
        assert f" {name} " in r.stdout, name


def test_every_lazy_command_resolves_under_its_name():
    group = typer.main.get_command(app)
    ctx = group.make_context("lfd", ["spec"])
    for name in LAZY_COMMANDS:
        cmd = group.get_command(ctx, name)
        assert cmd is not None and cmd.name == name
        r = runner.invoke(app, [name, "--help"], prog_name="lfd")
        assert r.exit_code == 0 and f"lfd {name}" in r.stdout, r.output
    assert group.get_command(ctx, "no-such-command") is None


def leaf_commands():
    """``(path, command)`` of every command that runs (the groups' leaves)."""
    group = typer.main.get_command(app)
    ctx = group.make_context("lfd", ["spec"])

    def walk(cmd, path):
        if hasattr(cmd, "list_commands"):  # a group (typer's own click classes)
            for name in cmd.list_commands(ctx):
                yield from walk(cmd.get_command(ctx, name), [*path, name])
        else:
            yield " ".join(path), cmd

    return list(walk(group, []))


def test_every_command_takes_seed_and_the_pictures_and_writers_alone_lack_json():
    """Same seed, same result: a script can pass --seed to every command. --json is on every
    command that reports numbers; those without it draw or write a file and report no number."""
    cmds = leaf_commands()
    assert len(cmds) > 30
    opts = {path: {o for p in cmd.params for o in getattr(p, "opts", [])} for path, cmd in cmds}
    assert [p for p, o in opts.items() if "--seed" not in o] == []
    no_json = {p for p, o in opts.items() if "--json" not in o}
    assert no_json == {"env show", "spec draw", "spec sample", "spec write", "render"}


def test_a_spec_command_loads_only_its_own_command_module(tmp_path):
    """`lfd spec learn` builds no other command group and imports no torch, gymnasium or envs."""
    traces = tmp_path / "t.jsonl"
    traces.write_text('["a", "b"]\n["a"]\n')
    code = (
        "import sys, json; from typer.testing import CliRunner; from lfd.cli import app; "
        f"r = CliRunner().invoke(app, ['spec', 'learn', {str(traces)!r}, '--out', {str(tmp_path / 's.json')!r}]); "
        "assert r.exit_code == 0, r.output; print(json.dumps(sorted(sys.modules)))"
    )
    mods = json.loads(
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    )
    commands = {m for m in mods if m.startswith("lfd.cli.")}
    assert "lfd.cli.spec" in commands
    others = {f"lfd.cli.{v.split(':')[0].rsplit('.', 1)[1]}" for v in LAZY_COMMANDS.values()} - {
        "lfd.cli.spec"
    }
    assert not commands & others, commands & others
    heavy = [m for m in mods if m.split(".")[0] in ("torch", "gymnasium", "envs", "stable_baselines3")]
    assert not heavy, heavy[:5]


def test_imitate_has_one_command_per_method_that_learns_from_demonstrations():
    from lfd import learners

    r = runner.invoke(app, ["imitate", "--help"])
    assert r.exit_code == 0, r.output
    for name in learners.names():
        assert (f" {name} " in r.stdout) == learners.get(name).learner().uses_demos, name
    wide = {"COLUMNS": "250", "TERMINAL_WIDTH": "250"}
    r = runner.invoke(app, ["imitate", "gail", "--help"], env=wide)
    assert (
        "--total-timesteps" in r.stdout and "--lr-schedule" in r.stdout and "--variable-horizon" in r.stdout
    )
    r = runner.invoke(app, ["imitate", "bc", "--help"], env=wide)
    assert "--n-epochs" in r.stdout and "--total-timesteps" not in r.stdout


def test_imitate_reads_number_or_word_settings(tmp_path):
    """Settings typed ``int | str`` or ``float | str`` take a number or their word (``--horizon
    episode``, ``--eps auto``), and anything else is one error line."""
    runner = CliRunner()
    demos = tmp_path / "demos"
    r = runner.invoke(
        app, ["demos", "record", "oracle", "--env", "SlipperyDistShift1-v0", "--n", "5", "--out", str(demos)]
    )
    assert r.exit_code == 0, r.output
    runs = {}
    for i, args in enumerate(
        (["--horizon", "episode", "--eps", "auto"], ["--horizon", "50", "--eps", "0.5"])
    ):
        r = runner.invoke(
            app, ["imitate", "synthesis-reach", str(demos), "--out", str(tmp_path / f"s{i}"), "--json", *args]
        )
        assert r.exit_code == 0, r.output
        runs[i] = json.loads((tmp_path / f"s{i}" / "run.json").read_text())["settings"]
    assert runs[0]["horizon"] == "episode" and runs[0]["eps"] == "auto"
    assert runs[1]["horizon"] == 50 and runs[1]["eps"] == 0.5
    r = runner.invoke(
        app, ["imitate", "synthesis-reach", str(demos), "--out", str(tmp_path / "bad"), "--eps", "nope"]
    )
    assert r.exit_code == 2 and "eps must be a number" in r.output and "Traceback" not in r.output


def test_settings_take_numpy_numbers_and_say_what_a_union_takes():
    """A config field takes numpy's numbers as Python's; a value that no type of a union takes is
    refused naming every type (not only the last one's, "eps must be a string, got nan")."""
    import numpy as np

    from lfd import learners

    reach, bc = learners.get("synthesis-reach"), learners.get("bc")
    assert (
        reach.config(eps=np.float64(0.3)).eps == 0.3 and type(reach.config(eps=np.float64(0.3)).eps) is float
    )
    assert (
        bc.config(n_epochs=np.int64(3)).n_epochs == 3
        and type(bc.config(n_epochs=np.int64(3)).n_epochs) is int
    )
    for bad in (float("nan"), float("inf"), None, True):
        with pytest.raises(ValueError, match=rf"eps must be a finite number or a string, got {bad!r}"):
            reach.config(eps=bad)
    for bad in (3.0, True, np.bool_(True)):
        with pytest.raises(ValueError, match="n_epochs must be an integer"):
            bc.config(n_epochs=bad)


def test_demo_runs_the_default_comparison(tmp_path, monkeypatch):
    """`lfd demo` (what `make demo` runs) hands `lfd compare`'s defaults to the comparison: the
    same config as `CompareConfig()` (an option added to `compare` must not break it)."""
    import lfd.experiments.compare as cmp

    seen = {}

    class Stop(Exception):
        pass

    def fake_run(cfg, out, *a, **k):
        seen["cfg"], seen["out"] = cfg, out
        raise Stop

    monkeypatch.setattr(cmp, "run_compare", fake_run)
    r = runner.invoke(app, ["demo", "--out", str(tmp_path / "cmp"), "--json"])
    assert isinstance(r.exception, Stop), r.output
    assert seen["cfg"].key() == cmp.CompareConfig().key() and seen["cfg"].seeds == (0, 1, 2)
    assert seen["out"] == tmp_path / "cmp"
