"""Helpers shared by the ``lfd`` CLI modules."""

from __future__ import annotations

import json

import typer


def fail(msg: str):
    """Print ``error: msg`` on stderr as one line and exit with code 2 (no traceback)."""
    typer.secho(f"error: {msg}", err=True, fg=typer.colors.RED)
    raise typer.Exit(2)


def choice_or_fail(enum_cls, value: str, option: str):
    """``enum_cls(value)``, or one error line naming ``option`` and the allowed values, and exit code 2."""
    try:
        return enum_cls(value)
    except ValueError:
        fail(f"{option} must be one of {', '.join(x.value for x in enum_cls)}, got {value!r}")


def mdp_or_fail(env_id: str):
    """The exact model of an env id or layout file, or one error line and exit code 2."""
    import envs

    try:
        return envs.make_mdp(env_id)
    except (KeyError, envs.LayoutError, envs.ModelError) as e:
        fail(str(e).strip("'\""))


def policy_or_fail(spec: str):
    """The policy that ``spec`` names (see :func:`lfd.policies.load_policy`), or one error line and exit code 2."""
    from automata import PDFAError
    from lfd.policies import load_policy

    try:
        return load_policy(spec)
    except (FileNotFoundError, ValueError, PDFAError, KeyError) as e:
        fail(str(e).strip("'\""))


def emit_json(obj) -> None:
    typer.echo(json.dumps(obj, indent=2))
