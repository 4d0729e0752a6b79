"""Helpers shared by the ``lfd`` CLI modules: one error line and exit code 2 for bad input."""

from __future__ import annotations

import contextlib
import json
import signal
import sys
import threading
from collections.abc import Iterator

import typer

from lfd.errors import error_text

#: The most Monte Carlo episodes an ``--episodes`` option takes (about an hour of MiniGrid
#: episodes here; the exact evaluation through the model needs none).
MAX_EPISODES = 10_000_000


def unused_seed(why: str = "nothing here is random"):
    """The ``--seed`` option of a command without randomness: every command takes ``--seed``, so
    that a script can pass one to all of them."""
    return typer.Option(0, "--seed", min=0, help=f"unused: {why} (kept for a uniform CLI)")


def episodes_at_most(value: int | None) -> int | None:
    """The ``--episodes`` options' callback: one error line above :data:`MAX_EPISODES`."""
    if value is not None and value > MAX_EPISODES:
        fail(f"--episodes must be at most {MAX_EPISODES:,}, got {value}")
    return value


def fail(msg: str):
    """Print ``error: msg`` on stderr as one line and exit with code 2 (no traceback)."""
    typer.secho(f"error: {' '.join(str(msg).split())}", err=True, fg=typer.colors.RED)
    raise typer.Exit(2)


@contextlib.contextmanager
def ends_at_once() -> Iterator[None]:
    """Inside the block, Ctrl-C and SIGTERM end the process at once, as they do by default (exit
    status 130 and 143 to the shell, no message), instead of raising ``KeyboardInterrupt``: for a
    computation that writes nothing, in compiled kernels (numba) that do not return to Python
    until they finish, so that a Python handler would wait for them (about 100 s on a large
    trace file) and then break inside them. A signal ignored before (a background job) stays
    ignored; outside the main thread this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s, h in old.items():
        if h is not None and h is not signal.SIG_IGN:  # None: a handler not set from Python
            signal.signal(s, signal.SIG_DFL)
    try:
        yield
    finally:
        for s, h in old.items():
            if h is not None:
                signal.signal(s, h)


def check_address(address: str | None) -> None:
    """One error line and exit code 2 if nothing answers at the Ray cluster ``address`` (before
    anything is written; :func:`lfd.experiments.executor.unreachable`)."""
    from lfd.experiments.executor import unreachable

    if address is not None and (why := unreachable(address)) is not None:
        fail(f"--address {address}: {why}")


def warn(msg: str) -> None:
    """Print ``warning: msg`` on stderr."""
    typer.secho(f"warning: {msg}", err=True, fg=typer.colors.YELLOW)


def note(msg: str) -> None:
    """Print ``note: msg`` on stderr (facts the user should know, such as a replanning)."""
    typer.echo(f"note: {msg}", err=True)


def choice_or_fail(enum_cls, value: str, option: str):
    """``enum_cls(value)``, or one error line naming ``option`` and the allowed values, and exit code 2."""
    try:
        return enum_cls(value)
    except ValueError:
        fail(f"{option} must be one of {', '.join(x.value for x in enum_cls)}, got {value!r}")


def check_counts(timesteps: int | None, episodes: int) -> None:
    """One error line (exit code 2) unless ``--timesteps`` (where given) is at least 1 and
    ``--episodes`` at least 0."""
    if timesteps is not None and timesteps < 1:
        fail(f"--timesteps must be at least 1, got {timesteps}")
    if episodes < 0:
        fail(f"--episodes must be >= 0, got {episodes}")


def spec_or_fail(env: str):
    """The :class:`envs.EnvSpec` of an env id, a layout name or a layout file, or one error line."""
    import envs

    try:
        return envs.EnvSpec.resolve(env)
    except (KeyError, envs.LayoutError, envs.ModelError) as e:
        fail(error_text(e))


def mdp_or_fail(env: str):
    """The exact model of an env id or layout file, or one error line and exit code 2."""
    import envs

    try:
        return spec_or_fail(env).mdp()
    except (envs.LayoutError, envs.ModelError) as e:
        fail(error_text(e))


def loaded_or_fail(path: str):
    """A saved policy with its manifest (see :func:`lfd.policies.load`), or one error line."""
    import envs
    from lfd.policies import PolicyError, load

    try:
        return load(path)
    except (PolicyError, envs.LayoutError, KeyError) as e:
        fail(error_text(e))


def placed_or_fail(path: str, env: str | None):
    """The policy of ``path`` ready to run on ``env`` (default: its own env), and that env.

    A policy made for another layout is replanned where its method replans, which is said
    on stderr; where it cannot run there, one error line says why.
    """
    from lfd.policies import PolicyError, policy_for_env

    loaded = loaded_or_fail(path)
    spec = spec_or_fail(env) if env is not None else loaded.manifest.env_spec
    try:
        placed = policy_for_env(loaded, spec)
    except PolicyError as e:
        fail(str(e))
    if placed.note:
        note(placed.note)
    return placed, spec


def emit_json(obj) -> None:
    typer.echo(json.dumps(obj, indent=2))


def is_tty() -> bool:
    return sys.stdout.isatty()


def console():
    """A rich console for stdout: on a terminal its width; in a pipe wide enough for any table."""
    from rich.console import Console

    return Console() if is_tty() else Console(width=400, no_color=True)
