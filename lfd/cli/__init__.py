"""The ``lfd`` command line: a thin typer layer over the library, one module per command group.

Every command that reports numbers takes ``--json``; every command that draws random
numbers takes ``--seed``. Bad input gives one line on stderr and exit code 2.
"""

from __future__ import annotations

import importlib
import logging
from pathlib import Path

import typer
import typer.main
from typer.core import TyperGroup

from lfd.errors import error_text, is_bad_input

# Sub-commands by name: "module:attribute", a ``typer.Typer`` (a group) or a command function.
# They are imported when used, so that ``lfd spec learn`` does not pay for
# building (or importing) every other command.
LAZY_COMMANDS = {
    "env": "lfd.cli.env:env_app",
    "spec": "lfd.cli.spec:spec_app",
    "expert": "lfd.cli.expert:expert_app",
    "demos": "lfd.cli.demos:demos_app",
    "imitate": "lfd.cli.imitate:imitate_app",
    "synth": "lfd.cli.synth:synth",
    "evaluate": "lfd.cli.synth:evaluate_cmd",
    "render": "lfd.cli.render:render",
    "compare": "lfd.cli.compare:compare",
    "demo": "lfd.cli.compare:demo",
    "sweep": "lfd.cli.sweep:sweep_app",
    "model": "lfd.cli.model:model_app",
    "transfer": "lfd.cli.transfer:transfer_app",
    "task": "lfd.cli.task:task_app",
}


EXIT_BAD_INPUT, EXIT_INTERRUPTED = 2, 130

#: What the running command continues from when it is run again (:func:`continues_from`).
_CONTINUES: list[str] = []


def continues_from(out: Path, start_over: str | None = "--no-resume starts over") -> None:
    """Called by a command whose rerun continues an interrupted run in ``out`` (its checkpoints
    or finished units): the ``interrupted`` line then says so, and how to start over
    (:func:`interrupted_line`)."""
    _CONTINUES[:] = [f"{out}" + (f" ({start_over})" if start_over else "")]


def interrupted_line() -> str:
    """The one line an interrupted command prints: ``interrupted``, and, for a command that
    resumes (:func:`continues_from`), that running it again continues from its folder."""
    if not _CONTINUES:
        return "interrupted"
    return f"interrupted: the same command again continues from {_CONTINUES[0]}"


def interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` came from an interrupt: a ``KeyboardInterrupt`` raised inside a compiled
    kernel surfaces as the ``SystemError`` of the call that it broke, with the interrupt in its
    context chain. Only a ``SystemError`` counts: another error raised while an interrupt was
    handled (a cleanup that failed) is reported as itself."""
    if not isinstance(exc, SystemError):
        return False
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


class LazyGroup(TyperGroup):
    """The root group: eager commands first, then :data:`LAZY_COMMANDS`, loaded on first use.

    Every command runs inside :meth:`invoke`, which turns the project's own exceptions into
    one ``error:`` line and exit code 2, and an interrupt into exit code 130."""

    def invoke(self, ctx):
        _CONTINUES.clear()  # a command of its own (tests run several in one process)
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            typer.echo(interrupted_line(), err=True)
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except MemoryError as e:  # a setting too large for the machine (--horizon, --steps, ...)
            from lfd.cli._util import fail

            fail(
                f"out of memory: {e or 'an allocation failed'} (a setting asks for more than this machine has)"
            )
        except Exception as e:
            if interrupted(e):
                typer.echo(interrupted_line(), err=True)
                raise typer.Exit(EXIT_INTERRUPTED) from None
            if not is_bad_input(e):
                raise
            from lfd.cli._util import fail

            fail(error_text(e))

    def list_commands(self, ctx) -> list[str]:
        return [*super().list_commands(ctx), *LAZY_COMMANDS]

    def get_command(self, ctx, name: str):
        if name not in LAZY_COMMANDS or name in self.commands:
            return super().get_command(ctx, name)
        module, attr = LAZY_COMMANDS[name].split(":")
        obj = getattr(importlib.import_module(module), attr)
        holder = typer.Typer(add_completion=False)
        if isinstance(obj, typer.Typer):
            holder.add_typer(obj, name=name)
        else:
            holder.command(name)(obj)
        cmd = typer.main.get_group(holder).commands[name]
        self.commands[name] = cmd
        return cmd


app = typer.Typer(cls=LazyGroup, add_completion=False, no_args_is_help=True)


@app.callback()
def root() -> None:
    """LfD and formal-synthesis workbench."""


class _CliFormatter(logging.Formatter):
    """The library's warnings as the CLI's own: ``warning: message`` (``lfd.cli._util.warn``)."""

    def format(self, record: logging.LogRecord) -> str:
        return f"{record.levelname.lower()}: {record.getMessage()}"


def main() -> None:
    """The ``lfd`` executable: exit codes 0 (ok), 2 (bad input or usage: one ``error:`` line),
    130 (interrupted: Ctrl-C, or SIGTERM, which is handled the same way so that nothing is
    left half-written). While ``spec learn`` and ``spec select`` learn (which writes nothing),
    the signals end the process at once by their default action (:func:`lfd.cli._util.ends_at_once`)."""
    import signal
    import sys

    handler = logging.StreamHandler()
    handler.setFormatter(_CliFormatter())
    logging.basicConfig(level=logging.WARNING, handlers=[handler])

    def terminate(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    try:
        code = app(standalone_mode=False)
    except KeyboardInterrupt:
        typer.echo(interrupted_line(), err=True)
        sys.exit(EXIT_INTERRUPTED)
    except Exception as e:
        # click's usage errors (an unknown option, a bad choice, a missing argument): one line
        if not (hasattr(e, "format_message") and hasattr(e, "exit_code")):
            raise
        if not e.format_message().strip():  # `lfd` or a group alone: the help was shown
            sys.exit(0)
        ctx = getattr(e, "ctx", None)
        hint = f" (see `{ctx.command_path} --help`)" if ctx is not None else ""
        typer.secho(f"error: {' '.join(e.format_message().split())}{hint}", err=True, fg=typer.colors.RED)
        sys.exit(EXIT_BAD_INPUT if e.exit_code in (1, 2) else e.exit_code)
    if type(code) is int:
        sys.exit(code)


if __name__ == "__main__":
    main()
