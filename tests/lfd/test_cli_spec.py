import json

import pytest
from typer.testing import CliRunner

from lfd.cli import app

runner = CliRunner()


@pytest.mark.parametrize(
    "name, content, needle",
    [
        ("bad.jsonl", '["a"]\n\n["b"]\n', "bad.jsonl:2: empty line where a trace is required"),
        (
            "bad.abbadingo",
            "2 2\n1 2 a b\n1 3 a\n",
            "bad.abbadingo:3: length field says 3 but the line has 1 symbols",
        ),
        ("bad2.abbadingo", "3 2\n1 1 a\n", "bad2.abbadingo:1: header says 3 traces but the file has 1"),
        ("empty.txt", "", "empty.txt: no traces (the file is empty)"),
    ],
)
def test_bad_trace_files_give_one_line(tmp_path, name, content, needle):
    p = tmp_path / name
    p.write_text(content)
    r = runner.invoke(app, ["spec", "learn", str(p), "--out", str(tmp_path / "s.json")])
    assert r.exit_code == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert "Traceback" not in r.output
    assert not (tmp_path / "s.json").exists()


def test_learn_show_sample_score(tmp_path):
    t = tmp_path / "t.txt"
    t.write_text("empty empty atGoal\nempty atGoal\nempty empty empty atGoal\n")
    r = runner.invoke(
        app,
        [
            "spec",
            "learn",
            str(t),
            "--format",
            "text",
            "--out",
            str(tmp_path / "s.json"),
            "--json",
            "--dot",
            str(tmp_path / "s.dot"),
        ],
    )
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["alphabet"] == ["atGoal", "empty"]
    assert (tmp_path / "s.dot").read_text().startswith("digraph")
    r = runner.invoke(app, ["spec", "show", str(tmp_path / "s.json"), "--json"])
    assert json.loads(r.stdout)["most_likely"][0]["trace"] == ["empty", "atGoal"]
    r1 = runner.invoke(app, ["spec", "sample", str(tmp_path / "s.json"), "-n", "5", "--seed", "3"])
    r2 = runner.invoke(app, ["spec", "sample", str(tmp_path / "s.json"), "-n", "5", "--seed", "3"])
    assert r1.stdout == r2.stdout and len(r1.stdout.splitlines()) == 5
    r = runner.invoke(app, ["spec", "score", str(tmp_path / "s.json"), str(t), "--format", "text"])
    probs = [float(x) for x in r.stdout.split()]
    assert len(probs) == 3 and probs[1] == pytest.approx(0.5)  # input order kept
    t2 = tmp_path / "u.txt"
    t2.write_text("empty lava\n")
    r = runner.invoke(app, ["spec", "score", str(tmp_path / "s.json"), str(t2), "--log"])
    assert r.stdout.strip() == "-inf"


def test_render_gif(tmp_path):
    out = tmp_path / "o.gif"
    r = runner.invoke(
        app, ["render", "oracle:SlipperyDistShift1-v0", "--env", "SlipperyDistShift1-v0", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    assert out.read_bytes()[:3] == b"GIF"


@pytest.mark.parametrize("command", ["render", "evaluate"])
def test_bad_policy_file_is_one_clear_line(tmp_path, command):
    bad = tmp_path / "policy.json"
    bad.write_text("{not json")
    extra = ["--out", str(tmp_path / "o.gif")] if command == "render" else ["--episodes", "5"]
    for arg, reason in ((str(tmp_path / "missing.json"), "no such policy file"), (str(bad), str(bad))):
        r = runner.invoke(app, [command, arg, "--env", "SlipperyDistShift1-v0", *extra])
        assert r.exit_code == 2, r.output
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:") and reason in lines[0], r.stderr
        assert "Traceback" not in r.output


def test_rejected_traces_are_not_learned_as_accepted(tmp_path):
    """A STAMINA-style Abbadingo file: learning uses the accepted traces only, and says how
    many rejected ones it set aside; a file of rejected traces only is refused."""
    p = tmp_path / "stamina.abbadingo"
    p.write_text("4 3\n1 2 a b\n0 2 a c\n1 3 a b b\n0 1 c\n")
    r = runner.invoke(app, ["spec", "learn", str(p), "--out", str(tmp_path / "s.json"), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["n_traces"] == 2 and info["rejected_set_aside"] == 2 and "c" not in info["alphabet"]
    assert "2 rejected ones set aside" in r.stderr
    q = tmp_path / "none.abbadingo"
    q.write_text("2 2\n0 1 a\n0 1 b\n")
    r = runner.invoke(app, ["spec", "learn", str(q), "--out", str(tmp_path / "t.json")])
    assert r.exit_code == 2 and "labelled rejected" in r.stderr and not (tmp_path / "t.json").exists()


@pytest.mark.parametrize("algo", ["alergia-negative", "edsm", "edsm-hoeffding", "dfasat"])
def test_learners_of_rejected_traces_learn_from_them(tmp_path, algo):
    """--algo alergia-negative / edsm / edsm-hoeffding / dfasat use the rejected traces of the file: each gets probability 0."""
    from automata import PDFA, read_labelled_traces

    p = tmp_path / "stamina.abbadingo"
    p.write_text("6 2\n1 1 a\n1 2 a a\n1 4 a a a a\n1 5 a a a a a\n0 3 a a a\n0 1 b\n")
    out = tmp_path / "s.json"
    r = runner.invoke(app, ["spec", "learn", str(p), "--algo", algo, "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["rejected_learned_from"] == 2 and info["rejected_set_aside"] == 0
    assert "set aside" not in r.stderr
    A = PDFA.load(out)
    traces, accepted = read_labelled_traces(p)
    assert [A.prob(t) > 0 for t in traces] == accepted


@pytest.mark.parametrize("algo", ["alergia-negative", "edsm", "edsm-hoeffding", "dfasat"])
@pytest.mark.parametrize(
    "name, content, line",
    [
        (
            "t.abbadingo",
            "4 2\n1 2 a b\n0 1 a\n1 1 b\n0 2 a b\n",
            "t.abbadingo:5: this trace is labelled rejected, and accepted on line 2",
        ),
        (
            "t.jsonl",
            '{"trace": ["a"], "accepted": false}\n["b"]\n["a"]\n',
            "t.jsonl:3: this trace is labelled accepted, and rejected on line 1",
        ),
    ],
)
def test_a_trace_with_both_labels_is_one_line_naming_both(tmp_path, algo, name, content, line):
    """The learners of rejected traces refuse a trace labelled both ways, naming the two lines;
    the others set the rejected traces aside and learn."""
    p = tmp_path / name
    p.write_text(content)
    out = tmp_path / "s.json"
    r = runner.invoke(app, ["spec", "learn", str(p), "--algo", algo, "--out", str(out)])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and lines[0].endswith(line), r.output
    assert not out.exists()
    r = runner.invoke(app, ["spec", "learn", str(p), "--out", str(out)])
    assert r.exit_code == 0 and "set aside" in r.stderr, r.output


@pytest.mark.parametrize("algo", ["edsm", "dfasat"])
def test_parameterless_learners_refuse_eps(tmp_path, algo):
    p = tmp_path / "stamina.abbadingo"
    p.write_text("2 2\n1 1 a\n0 1 b\n")
    r = runner.invoke(
        app, ["spec", "learn", str(p), "--algo", algo, "--eps", "0.1", "--out", str(tmp_path / "s.json")]
    )
    assert r.exit_code == 2 and f"{algo} has no parameter" in r.stderr and "Traceback" not in r.output
    assert not (tmp_path / "s.json").exists()


def test_edsm_hoeffding_takes_eps_and_auto_uses_alergias_curve(tmp_path):
    """--algo edsm-hoeffding: --eps is its Hoeffding confidence (default 0.05, the PDFA the
    library learns with it), out of (0, 2] is one error line, and auto is what ALERGIA's held-out
    curve on the accepted traces chooses."""
    from automata import PDFA, isomorphic, learn_pdfa, select_eps

    acc = [["a"] * n + ["b"] for n in (1, 2, 2, 3, 3, 3, 4, 5, 1, 2)]
    rej = [["b"], ["a", "a", "a", "a", "a", "a", "b"], ["a", "b", "b"]]
    p = tmp_path / "t.abbadingo"
    rows = [(1, t) for t in acc] + [(0, t) for t in rej]
    p.write_text(f"{len(rows)} 2\n" + "".join(" ".join([str(a), str(len(t)), *t]) + "\n" for a, t in rows))
    out = tmp_path / "s.json"
    for eps, want in ((None, 0.05), ("0.5", 0.5), ("auto", select_eps(acc, k=5, algo="alergia").chosen)):
        args = ["spec", "learn", str(p), "--algo", "edsm-hoeffding", "--out", str(out), "--json"]
        r = runner.invoke(app, args + ([] if eps is None else ["--eps", eps]))
        assert r.exit_code == 0, r.output
        info = json.loads(r.stdout)
        assert info["eps"] == want and info["rejected_learned_from"] == 3
        assert isomorphic(PDFA.load(out), learn_pdfa(acc, "edsm-hoeffding", eps=want, rejected=rej))
        assert all(PDFA.load(out).prob(t) == 0 for t in rej)
    r = runner.invoke(app, ["spec", "select", str(p), "--algo", "edsm-hoeffding", "--json"])
    sel = json.loads(r.stdout)  # the curve that auto chose from: ALERGIA's on the accepted traces
    assert sel["algo"] == "edsm-hoeffding" and sel["curve"] == "alergia" and sel["chosen"] == info["eps"]
    out.unlink()
    r = runner.invoke(
        app, ["spec", "learn", str(p), "--algo", "edsm-hoeffding", "--eps", "3", "--out", str(out)]
    )
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and "(0, 2]" in lines[0] and not out.exists(), r.output


def test_json_reports_the_eps_that_auto_chose(tmp_path):
    """--eps auto: --json gives the number learned with (the one select_eps chooses on the same
    traces) and what was asked for; the PDFA is the one learned with that number."""
    from automata import PDFA, isomorphic, learn_pdfa, read_traces, select_eps

    p = tmp_path / "t.txt"
    p.write_text("".join("a " * n + "b\n" for n in (1, 2, 2, 3, 3, 3, 4, 5, 1, 2)))
    out = tmp_path / "s.json"
    r = runner.invoke(app, ["spec", "learn", str(p), "--eps", "auto", "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    traces = read_traces(p)
    chosen = select_eps(traces, k=5).chosen
    assert info["eps_requested"] == "auto" and info["eps"] == chosen
    assert isomorphic(PDFA.load(out), learn_pdfa(traces, eps=chosen))


def test_conflicts_sets_dfasats_budget_and_says_when_it_runs_out(tmp_path):
    """--conflicts 1 on the 10-state target of the known-target study: dfasat runs out, returns
    EDSM's 17 states and warns on stderr; the default budget learns 10 states. --conflicts with
    another learner, or below 1, is one error line and writes nothing."""
    import subprocess
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
    from labelled import make_problem
    from study_negatives import suite

    p = make_problem({s.name: s for s in suite()}["pdfa-10x4-s2"], n_train=1000)
    f = tmp_path / "t.abbadingo"
    rows = [(1, t) for t in p.train_accepted] + [(0, t) for t in p.train_rejected]
    f.write_text(f"{len(rows)} 4\n" + "".join(" ".join([str(a), str(len(t)), *t]) + "\n" for a, t in rows))
    lfd = str(Path(sys.executable).with_name("lfd"))
    out = tmp_path / "s.json"
    states = {}
    for budget in ("1", "20000"):
        cmd = [
            lfd,
            "spec",
            "learn",
            str(f),
            "--algo",
            "dfasat",
            "--conflicts",
            budget,
            "--out",
            str(out),
            "--json",
        ]
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        info = json.loads(r.stdout)
        assert info["conflicts"] == int(budget)
        assert info["dfasat_exact"] is (budget != "1")  # proved, or EDSM's fallback
        assert info["dfasat_lower_bound"] == 8  # the clique (README: 8 of its 10 states)
        states[budget] = info["n_states"]
        ran_out = f"budget ({budget} conflicts) ran out" in r.stderr
        assert ran_out == (budget == "1"), r.stderr
        if ran_out:  # the library's warning, worded as the CLI's own
            assert r.stderr.splitlines()[0].startswith("warning: dfasat: the solver's budget"), r.stderr
    assert states == {"1": 17, "20000": 10}
    r = subprocess.run(
        [lfd, "spec", "learn", str(f), "--algo", "dfasat", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and json.loads(r.stdout)["conflicts"] == 20_000  # the default, reported
    r = subprocess.run(
        [lfd, "spec", "learn", str(f), "--algo", "dfasat", "--conflicts", "1", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert (
        r.returncode == 0
        and "not proved the smallest (the budget of 1 conflict per call ran out)" in r.stdout
    )
    r = subprocess.run(
        [lfd, "spec", "learn", str(f), "--algo", "edsm", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and json.loads(r.stdout)["dfasat_exact"] is None
    for algo, budget, needle in (
        ("edsm", "5", "--algo edsm has none"),
        ("dfasat", "0", "must be in 1..9223372036854775807"),
        ("dfasat", str(2**63), "must be in 1..9223372036854775807"),
    ):
        out2 = tmp_path / f"{algo}{budget}.json"
        r = runner.invoke(
            app, ["spec", "learn", str(f), "--algo", algo, "--conflicts", budget, "--out", str(out2)]
        )
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.exit_code == 2 and len(lines) == 1 and needle in lines[0], r.stderr
        assert not out2.exists()


def test_runs_sets_edsm_searchs_budget_and_reports_the_search(tmp_path):
    """--algo edsm-search on the 20-state target of the known-target study (seed 1): --json
    reports the budget, the runs made (at most the budget), the size of EDSM's own DFA and whether
    the budget ran out; the PDFA is the library's with that budget. --runs with another learner,
    or out of range, is one error line and writes nothing."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
    from labelled import make_problem
    from study_negatives import suite

    from automata import PDFA, SearchConfig, isomorphic, learn_pdfa

    p = make_problem({s.name: s for s in suite()}["dfa-20x4-s1"], n_train=1000)
    f = tmp_path / "t.abbadingo"
    rows = [(1, t) for t in p.train_accepted] + [(0, t) for t in p.train_rejected]
    f.write_text(f"{len(rows)} 4\n" + "".join(" ".join([str(a), str(len(t)), *t]) + "\n" for a, t in rows))
    greedy = learn_pdfa(p.train_accepted, "edsm-hoeffding", rejected=p.train_rejected).n_states
    for budget in (1, 40):
        out = tmp_path / f"s{budget}.json"
        r = runner.invoke(
            app,
            [
                "spec",
                "learn",
                str(f),
                "--algo",
                "edsm-search",
                "--runs",
                str(budget),
                "--out",
                str(out),
                "--json",
            ],
        )
        assert r.exit_code == 0, r.output
        info = json.loads(r.stdout)
        assert info["search_budget"] == budget and 1 <= info["search_runs"] <= budget
        assert info["search_greedy_states"] == greedy and info["search_exhausted"] is True
        want = learn_pdfa(
            p.train_accepted, "edsm-search", rejected=p.train_rejected, search=SearchConfig(runs=budget)
        )
        assert isomorphic(PDFA.load(out), want)
    r = runner.invoke(
        app, ["spec", "learn", str(f), "--algo", "edsm-search", "--out", str(tmp_path / "d.json")]
    )
    assert r.exit_code == 0 and "edsm-search:" in r.stdout and f"EDSM's own {greedy}" in r.stdout, r.output
    r = runner.invoke(
        app, ["spec", "learn", str(f), "--algo", "edsm", "--out", str(tmp_path / "e.json"), "--json"]
    )
    assert json.loads(r.stdout)["search_runs"] is None
    for algo, budget, needle in (
        ("edsm-hoeffding", "5", "--algo edsm-hoeffding has none"),
        ("edsm-search", "0", "must be in 1..1000000000"),
        ("edsm-search", str(10**10), "must be in 1..1000000000"),
    ):
        out2 = tmp_path / f"{algo}{budget}.json"
        r = runner.invoke(
            app, ["spec", "learn", str(f), "--algo", algo, "--runs", budget, "--out", str(out2)]
        )
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.exit_code == 2 and len(lines) == 1 and needle in lines[0], r.stderr
        assert not out2.exists()


def test_sinks_gives_edsm_search_rejecting_sinks(tmp_path):
    """--sinks: the library's search with SearchConfig(sinks=True), reported in --json as
    search_sinks (False without it); with another learner, one error line and nothing written."""
    from automata import PDFA, SearchConfig, isomorphic, learn_pdfa
    from tests.automata.test_edsm import random_labelled

    acc, rej = random_labelled(5)  # where the two PDFAs differ (8 and 7 states)
    f = tmp_path / "t.abbadingo"
    rows = [(1, t) for t in acc] + [(0, t) for t in rej]
    f.write_text(f"{len(rows)} 3\n" + "".join(" ".join([str(a), str(len(t)), *t]) + "\n" for a, t in rows))
    infos = {}
    for flag in ([], ["--sinks"]):
        out = tmp_path / f"s{len(flag)}.json"
        args = ["spec", "learn", str(f), "--algo", "edsm-search", "--out", str(out), "--json", *flag]
        r = runner.invoke(app, args)
        assert r.exit_code == 0, r.output
        infos[bool(flag)] = json.loads(r.stdout)
        want = learn_pdfa(acc, "edsm-search", rejected=rej, search=SearchConfig(sinks=bool(flag)))
        assert isomorphic(PDFA.load(out), want)
    assert infos[True]["search_sinks"] is True and infos[False]["search_sinks"] is False
    assert not isomorphic(PDFA.load(tmp_path / "s0.json"), PDFA.load(tmp_path / "s1.json"))
    out = tmp_path / "e.json"
    r = runner.invoke(app, ["spec", "learn", str(f), "--algo", "edsm", "--sinks", "--out", str(out)])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and "--sinks is an option of edsm-search" in lines[0]
    assert not out.exists()


def test_lr_gives_edsm_search_the_likelihood_ratio_runs(tmp_path):
    """--lr: the library's search with SearchConfig(lr=True), reported in --json as search_lr
    (and eps null);
    with another learner, or with --eps (the test it replaces), one error line and nothing
    written."""
    from automata import PDFA, SearchConfig, isomorphic, learn_pdfa
    from tests.automata.test_edsm import random_labelled

    acc, rej = random_labelled(0)  # where the two PDFAs differ (6 and 7 states)
    f = tmp_path / "t.abbadingo"
    rows = [(1, t) for t in acc] + [(0, t) for t in rej]
    f.write_text(f"{len(rows)} 3\n" + "".join(" ".join([str(a), str(len(t)), *t]) + "\n" for a, t in rows))
    out = tmp_path / "lr.json"
    r = runner.invoke(
        app, ["spec", "learn", str(f), "--algo", "edsm-search", "--lr", "--out", str(out), "--json"]
    )
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["search_lr"] is True and info["eps"] is None  # no Hoeffding test ran
    want = learn_pdfa(acc, "edsm-search", rejected=rej, search=SearchConfig(lr=True))
    assert isomorphic(PDFA.load(out), want)
    assert not isomorphic(want, learn_pdfa(acc, "edsm-search", rejected=rej))
    for extra, needle in (
        (["--algo", "edsm", "--lr"], "--lr is an option of edsm-search"),
        (["--algo", "edsm-search", "--lr", "--eps", "0.1"], "which --lr replaces"),
    ):
        out2 = tmp_path / "e.json"
        r = runner.invoke(app, ["spec", "learn", str(f), *extra, "--out", str(out2)])
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.exit_code == 2 and len(lines) == 1 and needle in lines[0], r.stderr
        assert not out2.exists()


@pytest.mark.parametrize("algo", ["edsm", "dfasat"])
def test_select_refuses_learners_without_a_parameter(tmp_path, algo):
    p = tmp_path / "t.abbadingo"
    p.write_text("6 2\n1 1 a\n1 2 a a\n1 4 a a a a\n1 5 a a a a a\n0 3 a a a\n0 1 b\n")
    r = runner.invoke(app, ["spec", "select", str(p), "--algo", algo, "--k", "2"])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and f"--algo {algo} has no parameter to select" in lines[0]
    assert "Traceback" not in r.output


def test_write_takes_the_alphabet_of_the_accepted_traces_and_refuses_an_empty_one(tmp_path):
    """spec write universal --traces: the labels of the accepted traces only; a file with no
    accepted label, an empty --labels, or both options is one error line and writes nothing."""
    from automata import load_spec

    good = tmp_path / "t.abbadingo"
    good.write_text("3 3\n1 2 a b\n1 1 a\n0 1 c\n")
    out = tmp_path / "u.json"
    r = runner.invoke(app, ["spec", "write", "universal", "--out", str(out), "--traces", str(good)])
    assert r.exit_code == 0, r.output
    assert load_spec(out).alphabet == ("a", "b")
    allrej = tmp_path / "r.abbadingo"
    allrej.write_text("2 2\n0 2 a b\n0 1 b\n")
    for args, needle in (
        (["--traces", str(allrej)], "no accepted trace has a label (0 accepted, 2 rejected)"),
        (["--labels", ","], "--labels: no label in ','"),
        (["--labels", "a", "--traces", str(good)], "give --labels or --traces, not both"),
    ):
        bad = tmp_path / "bad.json"
        r = runner.invoke(app, ["spec", "write", "universal", "--out", str(bad), *args])
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.exit_code == 2 and len(lines) == 1 and needle in lines[0], r.output
        assert not bad.exists()


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_an_interrupt_while_learning_ends_it_at_once(tmp_path, sig):
    """EDSM on 30,000 traces with random labels takes minutes in compiled kernels, which a
    Python handler would wait for (and then break inside them, with a traceback): Ctrl-C (to the
    process group) or SIGTERM ends the command at once, by the signal, with nothing written."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    import numpy as np

    rng = np.random.default_rng(0)
    rows = [(int(rng.random() < 0.5), rng.choice(list("abcd"), rng.integers(20, 30))) for _ in range(30_000)]
    f = tmp_path / "random.abbadingo"
    f.write_text(f"{len(rows)} 4\n" + "".join(f"{a} {len(t)} {' '.join(t)}\n" for a, t in rows))
    out = tmp_path / "s.json"
    lfd = str(Path(sys.executable).with_name("lfd"))
    proc = subprocess.Popen(
        [lfd, "spec", "learn", str(f), "--algo", "edsm", "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        # Ctrl-C as a terminal delivers it, even where this test runs in a background job (which
        # ignores SIGINT, and its children with it)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )

    def caught() -> int:  # the signals the process handles (SigCgt of /proc/PID/status)
        status = Path(f"/proc/{proc.pid}/status").read_text()
        return int(next(ln.split()[1] for ln in status.splitlines() if ln.startswith("SigCgt:")), 16)

    sigint, sigterm = 1 << (signal.SIGINT - 1), 1 << (signal.SIGTERM - 1)
    try:
        t0 = time.time()
        for started in (True, False):  # the CLI's handlers are set, then (learning) taken off
            while bool(caught() & sigint and caught() & sigterm) != started:
                assert time.time() - t0 < 120 and proc.poll() is None, "learning did not start"
                time.sleep(0.02)
        time.sleep(0.5)
        assert proc.poll() is None, proc.stderr.read()
        os.killpg(proc.pid, getattr(signal, sig))
        t0 = time.time()
        _, err = proc.communicate(timeout=30)
        assert time.time() - t0 < 5
        assert proc.returncode == -getattr(signal, sig) and "Traceback" not in err, err
        assert not out.exists()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def test_an_interrupt_broken_inside_a_kernel_counts_as_one():
    """lfd.cli.interrupted: a SystemError with a KeyboardInterrupt in its context chain (a
    compiled call that the interrupt broke), and nothing else. (A KeyboardInterrupt itself is
    handled before it.)"""
    from lfd.cli import interrupted

    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher returned a result with an exception set")  # noqa: B904
    except SystemError as e:
        assert interrupted(e)
    try:
        try:
            raise ValueError("bad")
        except ValueError:
            raise SystemError("other")  # noqa: B904
    except SystemError as e:
        assert not interrupted(e)
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise OSError("cleanup failed")  # noqa: B904
    except OSError as e:
        assert not interrupted(e)  # a real error, reported as itself
    assert not interrupted(KeyboardInterrupt()) and not interrupted(ValueError())
