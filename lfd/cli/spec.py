"""``lfd spec``: learn, show, sample and score PDFAs (thin layer over :mod:`automata`)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import typer

from automata import PDFA, Algo, PDFAError, TraceFileError, TraceFormat, learn_pdfa, read_traces, write_traces
from automata.atomic import PNG, write_text_atomic
from automata.draw import collapse_runs
from automata.learn import NEGATIVE, PARAMETERLESS, check_eps, resolve_eps
from automata.traces import guess_format
from lfd.cli._util import emit_json, ends_at_once, fail, unused_seed, warn

spec_app = typer.Typer(no_args_is_help=True, help="Learn specifications (PDFAs) from label traces.")


def _load(spec: Path) -> PDFA:
    """A PDFA file, or a DFA file (a hand-written specification) as its PDFA."""
    from automata import load_spec

    try:
        return load_spec(spec)
    except PDFAError as e:
        fail(str(e))


def _eps_or_fail(eps: str | None):
    """``--eps``: None (the learner's default), ``auto``, or a number."""
    if eps is None or eps == "auto":
        return eps
    try:
        return float(eps)
    except ValueError:
        fail(f"--eps must be a number or auto, got {eps!r}")


def _read_labelled(traces: Path, fmt: TraceFormat | None):
    from automata import read_labelled_traces

    try:
        return read_labelled_traces(traces, fmt)
    except TraceFileError as e:
        fail(str(e))


def _read(traces: Path, fmt: TraceFormat | None):
    try:
        return read_traces(traces, fmt)
    except TraceFileError as e:
        fail(str(e))


def summary(A: PDFA, top: int = 5) -> dict:
    most = A.most_likely(top)
    return {
        "n_states": A.n_states,
        "alphabet": list(A.alphabet),
        "n_transitions": int((A.P > 0).sum()),
        "stopping_states": int((A.F > 0).sum()),
        "can_stop": A.can_stop(),
        "most_likely": [{"trace": w, "collapsed": collapse_runs(w), "prob": p} for w, p in most],
    }


@spec_app.command("learn")
def learn(
    traces: Path = typer.Argument(..., help="trace file"),
    fmt: TraceFormat | None = typer.Option(
        None, "--format", help="default: from the suffix (.jsonl, .abbadingo, else text)"
    ),
    algo: Algo = typer.Option(Algo.alergia, "--algo"),
    eps: str | None = typer.Option(
        None,
        "--eps",
        help="the learner's parameter: ALERGIA's Hoeffding confidence (smaller merges more; default "
        "0.05; edsm-hoeffding's and edsm-search's too, but not with --lr), MDI's alpha (default 2/n) (edsm and dfasat have "
        "none); or auto (every learner with a parameter): chosen by 5-fold held-out likelihood of the "
        "accepted traces (by ALERGIA's curve for alergia-negative, edsm-hoeffding and edsm-search)",
    ),
    out: Path = typer.Option(..., "--out", help="the learned PDFA (JSON)"),
    dot: Path | None = typer.Option(
        None, "--dot", help="also write DOT (and a PNG beside it when graphviz is installed)"
    ),
    holdout: float = typer.Option(0.0, "--holdout", help="fraction of traces held out to report perplexity"),
    seed: int = typer.Option(0, "--seed", min=0, help="seeds the held-out split"),
    conflicts: int | None = typer.Option(
        None,
        "--conflicts",
        help="dfasat only: the SAT solver's conflict budget per call (default 20000); when it runs "
        "out, dfasat returns EDSM's DFA and warns",
    ),
    runs: int | None = typer.Option(
        None,
        "--runs",
        help="edsm-search only: the most runs of EDSM its search makes (default 300; 1 is "
        "EDSM's own run alone)",
    ),
    sinks: bool = typer.Option(
        False,
        "--sinks",
        help="edsm-search only: keep the states no accepted trace reaches (rejecting sinks) out of "
        "the merges; faster, and on the known targets as good (README)",
    ),
    lr: bool = typer.Option(
        False,
        "--lr",
        help="edsm-search only: every run is edsm-lr's (a likelihood-ratio test instead of the "
        "Hoeffding test, and the transitions one side lacks count against a merge); with --sinks, "
        "the learner that meets the check on the most known targets at 1,000 traces per label (README)",
    ),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """Learn a PDFA from a trace file."""
    from automata.atomic import DOT, check_output_file, json_format_is

    check_output_file(out, "PDFA file", json_format_is("lfd-pdfa"))
    if dot is not None:
        if dot.resolve() == out.resolve():
            fail(f"--dot {dot}: is the --out file too; give the DOT file another name")
        if dot.suffix.lower() == ".png":
            fail(f"--dot {dot}: is the DOT text file (the PNG goes beside it); name it .dot")
        if dot.with_suffix(".png").resolve() == out.resolve():
            fail(f"--dot {dot}: its PNG would be the --out file {out}; give one of them another name")
        check_output_file(dot, "DOT file", DOT)
        check_output_file(dot.with_suffix(".png"), "picture", PNG)
    if not 0.0 <= holdout < 1.0:
        fail(f"--holdout must be in [0, 1), got {holdout}")
    sat = None
    if conflicts is not None and algo is not Algo.dfasat:
        fail(f"--conflicts is dfasat's solver budget; --algo {algo.value} has none")
    if algo is Algo.dfasat:
        from automata import SatConfig
        from automata.dfasat import MAX_CONFLICTS

        if conflicts is not None and not 1 <= conflicts <= MAX_CONFLICTS:
            fail(f"--conflicts must be in 1..{MAX_CONFLICTS}, got {conflicts}")
        sat = SatConfig() if conflicts is None else SatConfig(conflicts=conflicts)
    search = None
    if runs is not None and algo is not Algo.edsm_search:
        fail(f"--runs is edsm-search's budget; --algo {algo.value} has none")
    for flag, given in (("--sinks", sinks), ("--lr", lr)):
        if given and algo is not Algo.edsm_search:
            fail(f"{flag} is an option of edsm-search; --algo {algo.value} has none")
    if lr and eps is not None:
        fail("--eps is the level of edsm-search's Hoeffding test, which --lr replaces; give one of them")
    if algo is Algo.edsm_search:
        from automata import SearchConfig
        from automata.edsm_search import MAX_RUNS

        if runs is not None and not 1 <= runs <= MAX_RUNS:
            fail(f"--runs must be in 1..{MAX_RUNS}, got {runs}")
        search = (
            SearchConfig(sinks=sinks, lr=lr) if runs is None else SearchConfig(runs=runs, sinks=sinks, lr=lr)
        )
    eps_value = _eps_or_fail(eps)  # checked before the file is read, so it is the one error line
    if eps_value is not None and algo in PARAMETERLESS:
        fail(f"--eps: {algo.value} has no parameter; --eps is for the learners that have one")
    if isinstance(eps_value, float):
        try:
            check_eps(algo, eps_value)
        except ValueError as e:
            fail(f"--eps: {e}")
    every, accepted = _read_labelled(traces, fmt)
    if algo in NEGATIVE:  # the others set the rejected traces aside
        from automata.traces import check_labels_agree

        try:
            check_labels_agree(traces, every, accepted, fmt)
        except TraceFileError as e:
            fail(str(e))
    data = [t for t, a in zip(every, accepted) if a]
    negatives = [t for t, a in zip(every, accepted) if not a] if algo in NEGATIVE else None
    rejected = len(every) - len(data) - len(negatives or ())
    if not data:
        fail(f"{traces}: all {len(every)} traces are labelled rejected (0); there is nothing to learn from")
    if rejected:
        warn(f"{traces}: learning from the {len(data)} accepted traces; {rejected} rejected ones set aside")
    held: list = []
    if holdout > 0:
        perm = np.random.default_rng(seed).permutation(len(data))
        k = round(holdout * len(data))
        if k == 0:
            fail(
                f"--holdout {holdout} of the {len(data)} accepted trace{'s' if len(data) != 1 else ''} of {traces} "
                "holds out none; "
                "give a larger fraction or more traces"
            )
        held = [data[i] for i in perm[:k]]
        data = [data[i] for i in perm[k:]]
        if not data:
            fail(
                f"--holdout {holdout} holds out all {k} accepted traces of {traces}; none is left to learn from"
            )
    from automata.dfasat import recorded
    from automata.edsm_search import recorded as searched

    t0 = time.perf_counter()
    try:
        # the number learned with (what auto chose), reported; edsm and dfasat have none
        with (
            recorded() as sat_runs,
            searched() as searches,
            ends_at_once(),
        ):  # nothing is written while it learns
            # edsm-lr's runs have no eps (None); edsm and dfasat have none either (eps_value None)
            chosen = eps_value if algo in PARAMETERLESS or lr else resolve_eps(data, algo, eps_value)
            A = learn_pdfa(data, algo=algo, eps=chosen, rejected=negatives, sat=sat, search=search)
    except ValueError as e:
        fail(f"{traces}: {e}")
    secs = time.perf_counter() - t0
    A.save(out)
    png = A.write_dot(dot, png=True) if dot else None
    info = {
        "out": str(out),
        "algo": algo.value,
        "eps": chosen,
        "eps_requested": eps_value,
        "n_traces": len(data),
        "rejected_set_aside": rejected,
        "rejected_learned_from": len(negatives or ()),
        "conflicts": sat.conflicts if sat else None,
        # dfasat: True when its DFA is proved the smallest consistent one, False when the budget
        # ran out and it is EDSM's; None for the other learners
        "dfasat_exact": sat_runs[-1].exact if sat_runs else None,
        "dfasat_lower_bound": sat_runs[-1].lower_bound if sat_runs else None,
        # edsm-search: its budget, the runs it made, the states of EDSM's own PDFA and whether the
        # budget ran out (False: no neighbour was smaller); None for the other learners
        "search_budget": search.runs if search else None,
        "search_runs": searches[-1].runs if searches else None,
        "search_greedy_states": searches[-1].greedy_states if searches else None,
        "search_exhausted": searches[-1].exhausted if searches else None,
        "search_sinks": search.sinks if search else None,
        "search_lr": search.lr if search else None,
        "learn_seconds": secs,
        **summary(A, 3),
    }
    if held:
        from automata import SmoothedPDFA

        info["heldout_traces"] = len(held)
        ppl = A.perplexity(held)
        info["heldout_perplexity"] = ppl if math.isfinite(ppl) else None
        info["heldout_perplexity_smoothed"] = SmoothedPDFA(A).perplexity(held)
        info["heldout_rejected"] = int(np.isinf(A.log_prob(held)).sum())
    if json_:
        emit_json(info)
        return
    typer.echo(
        f"learned {A.n_states} states over {list(A.alphabet)} from {len(data)} traces in {secs:.2f}s -> {out}"
    )
    if sat_runs:
        typer.echo(
            "dfasat: proved the smallest DFA consistent with the traces"
            if sat_runs[-1].exact
            else f"dfasat: not proved the smallest (the budget of {sat.conflicts} conflict"
            f"{'s' if sat.conflicts != 1 else ''} per call ran out): EDSM's DFA"
        )
    if searches:
        s = searches[-1]
        typer.echo(
            f"edsm-search: {s.states} states, EDSM's own {s.greedy_states}, in {s.runs} run"
            f"{'s' if s.runs != 1 else ''} of EDSM"
            + (" (the budget ran out)" if s.exhausted else " (no neighbour was smaller)")
        )
    if held:
        typer.echo(
            f"held-out perplexity {info['heldout_perplexity']} on {len(held)} traces "
            f"({info['heldout_rejected']} have probability 0); smoothed {info['heldout_perplexity_smoothed']:.4f}"
        )
    if dot:
        typer.echo(f"wrote {dot}" + (f" and {png}" if png else ""))


@spec_app.command("show")
def show(
    spec: Path,
    top: int = typer.Option(5, "--top"),
    json_: bool = typer.Option(False, "--json"),
    seed: int = unused_seed(),
) -> None:
    """States, alphabet and the most likely traces of a PDFA (runs such as ``empty^19`` collapsed;
    the search for likely traces is bounded)."""
    if top < 0:
        fail(f"--top must be >= 0, got {top}")
    A = _load(spec)
    s = summary(A, top)
    if not s["can_stop"]:
        warn(f"{spec}: no state that can stop is reachable, so every trace has probability 0")
    if json_:
        emit_json(s)
        return
    typer.echo(
        f"{spec}: {s['n_states']} states, {s['n_transitions']} transitions, {s['stopping_states']} can stop"
    )
    typer.echo(f"alphabet: {' '.join(s['alphabet'])}")
    for q in range(A.n_states):
        em = ", ".join(
            f"{A.alphabet[x]} {A.P[q, x]:.3g} -> q{A.delta[q, x]}" for x in np.flatnonzero(A.P[q] > 0)
        )
        typer.echo(f"  q{q}{' (initial)' if q == A.q0 else ''}: stop {A.F[q]:.3g}; {em}")
    typer.echo("most likely traces:")
    for row in s["most_likely"]:
        typer.echo(f"  {row['prob']:.4f}  {row['collapsed'] or '(empty)'}")


@spec_app.command("draw")
def draw(
    spec: Path = typer.Argument(..., help="a PDFA file"),
    out: Path = typer.Option(..., "--out", help="the picture (.png, .svg or .pdf)"),
    engine: str = typer.Option("auto", "--engine", help="auto (graphviz when installed), dot, or layered"),
    title: str = typer.Option("", "--title"),
    seed: int = unused_seed(),
) -> None:
    """A readable picture of a PDFA: runs collapsed, graphviz's dot when installed, a layered
    layout otherwise."""
    from automata.atomic import PICTURE, check_output_file
    from automata.draw import draw_pdfa

    if out.suffix.lower() not in PICTURE:
        fail(f"--out must end in .png, .svg or .pdf, got {out.name!r}")
    if engine not in ("auto", "dot", "layered"):
        fail(f"--engine must be one of auto, dot, layered, got {engine!r}")
    check_output_file(out, "picture", PICTURE[out.suffix.lower()])
    A = _load(spec)
    try:
        draw_pdfa(A, out, title=title or str(spec), engine=engine)
    except ValueError as e:
        fail(str(e))
    typer.echo(f"wrote {out}")


@spec_app.command("sample")
def sample(
    spec: Path,
    n: int = typer.Option(10, "-n", "--n"),
    seed: int = typer.Option(0, "--seed", min=0),
    out: Path | None = typer.Option(None, "--out", help="write a trace file instead of printing"),
    fmt: TraceFormat | None = typer.Option(
        None, "--format", help="default: text on stdout, else from --out's suffix"
    ),
    max_len: int = typer.Option(10_000, "--max-len", help="refuse traces longer than this"),
) -> None:
    """Draw traces from a PDFA (in --format; on stdout, text by default)."""
    from automata import trace_lines
    from automata.atomic import check_output_file

    if n < 0:
        fail(f"-n must be >= 0, got {n}")
    if max_len < 0:
        fail(f"--max-len must be >= 0, got {max_len}")
    A = _load(spec)
    if not A.can_stop():
        fail(f"{spec}: no state that can stop is reachable, so the PDFA has no trace to sample")
    if out is not None:
        if out.suffix.lower() not in TRACE_SUFFIXES:  # so that the file it writes can be replaced later
            fail(f"--out {out}: name the trace file {', '.join(TRACE_SUFFIXES[:-1])} or {TRACE_SUFFIXES[-1]}")
        if fmt is not None and fmt is not guess_format(out):
            fail(
                f"--format {fmt.value} does not fit --out {out}, which reads as {guess_format(out).value}; "
                "give the file the suffix of its format, or leave --format out"
            )
        check_output_file(out, "trace file", _looks_like_traces)
    try:
        traces = A.sample(n, np.random.default_rng(seed), max_len=max_len)
    except PDFAError as e:
        fail(f"{spec}: {e}")
    as_text = (fmt or (guess_format(out) if out is not None else TraceFormat.text)) is TraceFormat.text
    if as_text and any(len(t) == 0 for t in traces):
        # A blank line in a text file is no trace (read_traces refuses it): say so before printing.
        i = next(i for i, t in enumerate(traces) if len(t) == 0)
        fail(
            f"{spec}: trace {i + 1} of {n} is empty (the PDFA can stop at once), and the text "
            "format cannot hold an empty trace; use --format jsonl or abbadingo"
        )
    if out is not None:
        write_traces(out, traces, fmt)
        typer.echo(f"wrote {n} traces to {out}")
    else:
        for line in trace_lines(traces, fmt or TraceFormat.text):
            typer.echo(line)


#: The suffixes of ``spec sample --out`` (it refuses others, and replaces only such a file): any text
#: reads as plain-text traces, so a file of another suffix (``README.md``, ``notes``) is never taken
#: for one, and every file it writes can be replaced by a later run.
TRACE_SUFFIXES = (".jsonl", ".json", ".ndjson", ".abbadingo", ".abb", ".dat", ".txt", ".traces")


def _looks_like_traces(p: Path) -> bool:
    if p.suffix.lower() not in TRACE_SUFFIXES:
        return False
    read_traces(p)
    return True


@spec_app.command("score")
def score(
    spec: Path,
    traces: Path,
    fmt: TraceFormat | None = typer.Option(None, "--format"),
    log_: bool = typer.Option(False, "--log", help="log-probabilities (natural log; -inf if impossible)"),
    out: Path | None = typer.Option(None, "--out", help="write to a file instead of stdout"),
    smooth: float | None = typer.Option(
        None,
        "--smooth",
        help="score with the PDFA interpolated with a background of weight SMOOTH (e.g. 1e-3), so no "
        "trace has probability 0 (automata.SmoothedPDFA; the spec file is unchanged)",
    ),
    seed: int = unused_seed(),
    json_: bool = typer.Option(False, "--json", help="print JSON: the values and the counts"),
) -> None:
    """The probability of each trace, one per line, in input order.

    Traces with a symbol outside the spec's alphabet get probability 0 (log -inf); how many
    there are, and how many have probability 0 in all, is said on stderr and in --json."""
    from automata.atomic import check_output_file

    if out is not None:
        if out.resolve() in (traces.resolve(), spec.resolve()):
            fail(f"--out {out}: is an input of this command; give another file")
        check_output_file(out, "score file", _looks_like_scores)
    A = _load(spec)
    data = _read(traces, fmt)
    if smooth is not None:
        from automata import SmoothedPDFA, Smoothing

        if not 0 < smooth < 1:
            fail(f"--smooth must be in (0, 1), got {smooth}")
        lp = np.asarray(SmoothedPDFA(A, Smoothing(weight=smooth)).log_prob(data), dtype=float)
    else:
        lp = A.log_prob(data)
    vals = lp if log_ else np.exp(lp)
    alphabet = set(A.alphabet)
    unknown = [i for i, t in enumerate(data) if not alphabet.issuperset(t)]
    impossible = int(np.isneginf(lp).sum())
    if unknown:
        syms = sorted({x for i in unknown for x in data[i]} - alphabet)
        warn(
            f"{traces}: {len(unknown)} of {len(data)} traces use symbols outside the spec's alphabet "
            f"({', '.join(syms[:5])}{', ...' if len(syms) > 5 else ''}); "
            + (
                "the smoothing's background gives them a small probability"
                if smooth
                else "they get probability 0"
            )
        )
    if json_:
        emit_json(
            {
                "spec": str(spec),
                "traces": str(traces),
                "n_traces": len(data),
                "log": log_,
                "values": [float(v) if np.isfinite(v) else ("-inf" if v < 0 else "inf") for v in vals],
                "unknown_symbol_traces": len(unknown),
                "zero_probability_traces": impossible,
            }
        )
        return
    text = "\n".join(repr(float(v)) for v in vals) + "\n"
    if out is not None:
        write_text_atomic(out, text)
    else:
        typer.echo(text, nl=False)


def _looks_like_scores(p: Path) -> bool:
    """One number per line, as ``spec score --out`` writes (an Abbadingo file's lines hold two
    or more)."""
    lines = p.read_text(encoding="utf-8").splitlines()[:20]
    return all((len(ln.split()) == 1 and float(ln) == float(ln)) or ln.strip() == "nan" for ln in lines)


@spec_app.command("select")
def select(
    traces: Path = typer.Argument(..., help="trace file (the accepted traces are used)"),
    fmt: TraceFormat | None = typer.Option(None, "--format"),
    algo: Algo = typer.Option(Algo.alergia, "--algo"),
    k: int = typer.Option(5, "--k", min=2, help="folds"),
    seed: int = typer.Option(0, "--seed", min=0, help="seeds the fold assignment"),
    json_: bool = typer.Option(False, "--json"),
) -> None:
    """The held-out curve that `--eps auto` chooses from: k-fold held-out log-likelihood per
    symbol of the accepted traces, for every value of the learner's grid (on these traces only;
    ALERGIA's curve for alergia-negative, edsm-hoeffding and edsm-search)."""
    from automata import select_eps

    if algo in PARAMETERLESS:
        fail(f"--algo {algo.value} has no parameter to select (spec select is for the learners with --eps)")
    every, accepted = _read_labelled(traces, fmt)
    data = [t for t, a in zip(every, accepted) if a]
    if len(data) < k:
        fail(f"{traces}: {len(data)} accepted traces are fewer than --k {k} folds")
    with ends_at_once():  # nothing is written while it learns
        sel = select_eps(data, k=k, seed=seed, algo=algo)
    curve = (
        sel.algo
    )  # the learner scored: ALERGIA for alergia-negative, edsm-hoeffding and edsm-search, as --eps auto
    d = {**sel.to_dict(), "algo": algo.value, "curve": curve.value}  # curve: the learner scored
    if json_:
        emit_json(d)
        return
    whose = "" if curve is algo else f" ({curve.value}'s curve, which --eps auto uses)"
    typer.echo(
        f"{algo.value}{whose}, {k}-fold held-out log-likelihood per symbol of {len(data)} traces ({sel.RULE})"
    )
    for v, st, m, se, ns in zip(sel.grid, sel.status, sel.mean, sel.se, sel.n_states):
        mark = "  <- chosen" if v == sel.chosen else ""
        shown = f"{m:.5f} ± {se:.5f}, {int(np.mean(ns))} states" if st == "ok" else st
        typer.echo(f"  {v:<10.4g} {shown}{mark}")


@spec_app.command("write")
def write(
    name: str = typer.Argument(..., help="no-lava-until-goal, or universal"),
    out: Path = typer.Option(..., "--out", help="the specification file (a DFA, JSON)"),
    labels: str | None = typer.Option(
        None,
        "--labels",
        help="the alphabet, comma-separated (default empty,atGoal,lava; or --traces FILE for the labels seen)",
    ),
    traces: Path | None = typer.Option(
        None, "--traces", help="use the labels of these traces' accepted ones"
    ),
    seed: int = unused_seed(),
) -> None:
    """Write a hand-written specification: `no-lava-until-goal` (reach atGoal, never lava, any
    other label freely) or `universal` (any trace over the labels). `lfd synth` reads it like a
    learned PDFA."""
    from automata.atomic import check_output_file, json_format_is
    from automata.dfa import BUILTIN

    if name not in BUILTIN:
        fail(f"NAME must be one of {', '.join(BUILTIN)}, got {name!r}")
    check_output_file(out, "DFA file", json_format_is("lfd-dfa"))
    if traces is not None and labels is not None:
        fail("give --labels or --traces, not both")
    if traces is not None:
        every, accepted = _read_labelled(traces, None)
        alphabet = sorted({x for t, a in zip(every, accepted) if a for x in t})
        if not alphabet:
            fail(
                f"{traces}: no accepted trace has a label ({sum(accepted)} accepted, "
                f"{len(every) - sum(accepted)} rejected); there is no alphabet to write the spec over"
            )
    else:
        alphabet = ("empty,atGoal,lava" if labels is None else labels).split(",")
        if not any(alphabet):
            fail(f"--labels: no label in {labels!r}")
        if "" in alphabet:
            fail(f"--labels {labels!r}: an empty label (two commas, or one at an end)")
        if len(set(alphabet)) < len(alphabet):
            twice = next(x for i, x in enumerate(alphabet) if x in alphabet[:i])
            fail(f"--labels {labels!r}: {twice!r} is listed twice")
    from automata.traces import check_symbol

    for x in alphabet:
        if (why := check_symbol(x)) is not None:
            fail(f"--labels: {why}")
    dfa = BUILTIN[name](alphabet)
    dfa.save(out)
    typer.echo(f"wrote {out}: {dfa}")
