"""``lfd task show``, ``lfd task check`` and ``lfd task compare``: tasks that need memory
(:mod:`lfd.tasks`; TASK is a built-in name, ``avoid``, ``drying`` or ``waypoints``, or a task file)."""

from __future__ import annotations

from pathlib import Path

import typer

from lfd.cli._util import emit_json, fail, note, unused_seed

task_app = typer.Typer(
    no_args_is_help=True, help="Tasks that need memory: a layout plus a ground-truth task DFA."
)

TASK_HELP = "a built-in task (avoid, drying, waypoints) or a task file (JSON)"


def _task(task: str):
    """The task, or one error line naming the file and the reason (:class:`lfd.tasks.TaskError`
    is the project's: the root group turns it into exit code 2)."""
    from lfd.tasks import get_task

    return get_task(task)


@task_app.command("show")
def show(
    task: str = typer.Argument(..., help=TASK_HELP),
    seed: int = unused_seed(),
    json_: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """The task's DFA, its layouts, where demonstrations start, and its oracle's exact P(task)
    and return on every layout (and whether the oracle needs memory there)."""
    from lfd.tasks import show_task

    info = show_task(_task(task))
    if json_:
        emit_json(info)
        return
    d = info["dfa"]
    typer.echo(f"task {info['name']}: {info['description']}")
    typer.echo(
        f"DFA: {len(d['states'])} states {d['states']}, initial {d['initial']}, accepting {d['accepting']}, "
        f"alphabet {d['alphabet']}" + ("" if d["other_labels"] is None else " and '*' for any other label")
    )
    typer.echo(f"demonstrations start at random with probability {info['demo_starts']['random_fraction']:g}")
    typer.echo(
        f"{'env':<44} {'role':<8} {'size':<6} {'oracle P(task)':>14} {'return':>8} {'optimum':>8}  memory"
    )
    for e in info["envs"]:
        typer.echo(
            f"{e['env']:<44} {e['role']:<8} {e['size']:<6} {e['oracle_p_task']:>14.6f} "
            f"{e['oracle_return']:>8.4f} {e['optimal_return']:>8.4f}  "
            f"{'needed' if e['oracle_needs_memory'] else 'not needed'}"
        )
    typer.echo("(optimum: the return of the plain MDP's optimal policy, which ignores the task)")


@task_app.command("oracle")
def oracle(
    task: str = typer.Argument(..., help=TASK_HELP),
    out: Path = typer.Option(..., "--out", help="the policy folder"),
    seed: int = unused_seed(),
    json_: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """Save the task's oracle: the exact optimum of the model times the task's DFA (the highest
    P(task), then the highest return). It replans with the DFA on another layout."""
    from lfd import learners

    t = _task(task)
    entry = learners.get("oracle")
    res = entry.learner().train(None, t.env, entry.config(task=task), 0, out, eval_episodes=0)
    info = {"out": str(out), "task": t.name, "env": t.env.name, **(res.info or {})}
    if json_:
        emit_json(info)
        return
    typer.echo(f"the oracle of {t.name} on {t.env.name} -> {out}")


@task_app.command("demos")
def demos(
    task: str = typer.Argument(..., help=TASK_HELP),
    out: Path = typer.Option(..., "--out", help="demonstrations folder"),
    n: int = typer.Option(100, "--n", "-n", min=1, help="number of demonstrations"),
    seed: int = typer.Option(0, "--seed", min=0),
    json_: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """Record N demonstrations of the task's oracle on its training layout (starting where the task
    says: some at random for drying), in the formats of `lfd demos record`; `lfd imitate` learns
    from them."""
    from lfd.demos import check_demos_out, save_demos
    from lfd.tasks import task_demos

    t = _task(task)
    check_demos_out(out)
    d = task_demos(t, n=n, seed=seed)
    save_demos(d, out)
    ok = sum(t.dfa.accepts(lab) for lab in d.labels)
    info = {"out": str(out), "task": t.name, "env": t.env.name, "n": n, "seed": seed, "accepted": ok}
    if json_:
        emit_json(info)
        return
    typer.echo(
        f"recorded {n} demonstrations of the {t.name} oracle on {t.env.name} -> {out} ({ok} satisfy the task)"
    )


@task_app.command("check")
def check(
    policy: Path = typer.Argument(..., help="a saved policy (a folder with manifest.json, or a policy file)"),
    task: str = typer.Option(..., "--task", help=TASK_HELP),
    env: str | None = typer.Option(
        None, "--env", help="evaluate on this env (an env id, a layout name or file; default: the task's)"
    ),
    seed: int = unused_seed(),
    json_: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """The exact probability that POLICY satisfies TASK and its expected return, on the product of
    the model with the task's DFA (no sampling). A policy made for another layout is replanned
    where its method replans (said on stderr); where it cannot run there, one error line says why."""
    from lfd.cli._util import loaded_or_fail, spec_or_fail
    from lfd.policies import PolicyError
    from lfd.tasks import ExactError, check_policy

    t = _task(task)
    spec = spec_or_fail(env) if env is not None else None
    loaded_or_fail(str(policy))  # a missing or corrupt policy: one line naming it
    try:
        info = check_policy(policy, t, spec)
    except (PolicyError, ExactError) as e:
        fail(f"{policy}: {e}")
    if info["note"]:
        note(info["note"])
    if json_:
        emit_json(info)
        return
    typer.echo(
        f"{policy} on {info['env']}, task {info['task']}: P(task) {info['p_task']:.6f}, "
        f"expected return {info['expected_return']:.4f} (P(goal) {info['p_goal']:.6f}, "
        f"P(truncated) {info['p_truncated']:.6f}, {info['expected_steps']:.2f} steps on average; exact)"
    )


@task_app.command("compare")
def compare(
    tasks: list[str] = typer.Argument(None, help=f"{TASK_HELP}; default: the three built-ins"),
    out: Path = typer.Option(..., "--out", help="the results folder (resumed if it holds this study)"),
    preset: str = typer.Option("study", "--preset", help="tiny (a smoke run), study or full"),
    seeds: int = typer.Option(1, "--seeds", min=1, help="the number of seeds (demonstrations and learners)"),
    seed: int = typer.Option(0, "--seed", min=0, help="the first seed"),
    n_demos: str | None = typer.Option(
        None, "--n-demos", help="numbers of demonstrations, e.g. 1,2,5,10,100"
    ),
    method: list[str] = typer.Option(None, "--method", help="a method of the study (repeatable)"),
    slow_n_demos: str | None = typer.Option(
        None, "--slow-n-demos", help="numbers of demonstrations for GAIL and MCE-IRL, e.g. 1,10,100"
    ),
    resume: bool = typer.Option(True, "--resume/--no-resume", help="read back finished units"),
    json_: bool = typer.Option(False, "--json", help="print the results as JSON"),
) -> None:
    """Every method against the tasks: the oracle's demonstrations, each method trained on 1..N of
    them, exact P(task) and return on the training and transfer layouts, and the learned PDFA
    against the task's DFA for several ALERGIA eps (lfd.experiments.tasks). Writes results.md,
    results.json, results.csv and specs.csv into --out; an interrupted run continues."""
    from automata.atomic import check_output_dir
    from lfd.cli import continues_from
    from lfd.cli.progress import progress_bar
    from lfd.experiments.tasks import METHODS, PRESETS, markdown, run_task_study, study_config

    if preset not in PRESETS:
        fail(f"--preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    over: dict = {"seed": seed, "n_seeds": seeds}
    if tasks:
        for t in tasks:
            _task(t)
        over["tasks"] = tuple(tasks)
    for opt, key, value in (
        ("--n-demos", "n_demos", n_demos),
        ("--slow-n-demos", "slow_n_demos", slow_n_demos),
    ):
        if value is not None:
            try:
                over[key] = tuple(int(x) for x in value.split(",") if x.strip())
            except ValueError:
                fail(f"{opt} must be numbers separated by commas, got {value!r}")
    if method:
        bad = [m for m in method if m not in METHODS]
        if bad:
            fail(f"--method {bad[0]!r} is not a method of the study ({', '.join(METHODS)})")
        over["methods"] = tuple(method)
    cfg = study_config(preset, **over)
    check_output_dir(out, "task study results", ("study.json", "results.json"))
    with progress_bar("task study", None) as bar:
        done = [0]

        def step(label: str) -> None:
            done[0] += 1
            bar(done[0])

        if resume:
            continues_from(out)
        res = run_task_study(cfg, out, resume=resume, progress=step)
    if json_:
        emit_json(res)
        return
    typer.echo(markdown(res))
    typer.echo(f"-> {out}/results.md")
