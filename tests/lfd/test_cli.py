"""The root ``lfd`` group: every command is listed, and sub-commands load lazily."""

import subprocess
import sys

import typer.main
from typer.testing import CliRunner

from lfd.cli import LAZY_COMMANDS, app

runner = CliRunner()


def test_help_lists_every_command():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0, r.output
    for name in ["demo", "env", *LAZY_COMMANDS]:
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


def test_a_spec_command_imports_no_other_command_module(tmp_path):
    traces = tmp_path / "t.jsonl"
    traces.write_text('["a", "b"]\n["a"]\n')
    code = (
        "import sys; from typer.testing import CliRunner; from lfd.cli import app; "
        f"r = CliRunner().invoke(app, ['spec', 'learn', {str(traces)!r}, '--out', {str(tmp_path / 's.json')!r}]); "
        "assert r.exit_code == 0, r.output; "
        "print(sorted(m for m in sys.modules if m.startswith(('lfd.cli_', 'torch', 'gymnasium', 'envs'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['lfd.cli_spec', 'lfd.cli_util']"
