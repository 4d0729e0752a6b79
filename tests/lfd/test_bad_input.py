"""Bad input, case by case: one error line and exit code 2, never a traceback, a silent wrong
result, a hang, or lost data (each case as it was reported, reproduced first)."""

import gzip
import json
import os
import stat

import pytest
from typer.testing import CliRunner

from lfd.cli import app

runner = CliRunner()
ENV = "SlipperyDistShift1-v0"


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def one_error_line(r, needle: str = "") -> str:
    assert r.exit_code == 2, (r.exit_code, r.output)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert "Traceback" not in r.output and "───" not in r.output
    assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def work(tmp_path_factory, oracle_demos):
    """Demonstrations, a spec and a product policy on DistShift1."""
    from automata import learn_pdfa, write_traces
    from lfd.demos import save_demos

    d = tmp_path_factory.mktemp("work")
    save_demos(oracle_demos.subset(20), d / "demos")
    write_traces(d / "traces.jsonl", oracle_demos.traces[:20])
    learn_pdfa(oracle_demos.traces[:20]).save(d / "spec.json")
    r = run("synth", ENV, d / "spec.json", "--out", d / "policy.json", "--objective", "reach")
    assert r.exit_code == 0, r.output
    return d


# --- 2. data loss at --out -------------------------------------------------------------
def test_demos_record_does_not_replace_an_existing_file(tmp_path):
    f = tmp_path / "mine.txt"
    f.write_text("my notes")
    one_error_line(run("demos", "record", "oracle", "--env", ENV, "-n", "2", "--out", f), "is a file")
    assert f.read_text() == "my notes" and sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]


def test_demos_record_does_not_delete_a_folder_of_other_files(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "notes.txt").write_text("keep me")
    one_error_line(
        run("demos", "record", "oracle", "--env", ENV, "-n", "2", "--out", tmp_path / "out"), "notes.txt"
    )
    assert (tmp_path / "out" / "notes.txt").read_text() == "keep me"


def test_demos_record_replaces_its_own_earlier_output(tmp_path):
    out = tmp_path / "d"
    assert run("demos", "record", "oracle", "--env", ENV, "-n", "2", "--out", out).exit_code == 0
    r = run("demos", "record", "oracle", "--env", ENV, "-n", "3", "--out", out, "--json")
    assert r.exit_code == 0, r.output
    assert json.loads((out / "meta.json").read_text())["n"] == 3


def test_a_killed_record_leaves_nothing_after_the_next_run(tmp_path):
    stale = tmp_path / ".d.abc123.partial"  # what a run killed while writing leaves behind
    (stale / "trajectories").mkdir(parents=True)
    assert run("demos", "record", "oracle", "--env", ENV, "-n", "2", "--out", tmp_path / "d").exit_code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_synth_validates_every_output_before_writing(work, tmp_path):
    out = tmp_path / "p.json"
    out.write_bytes((work / "policy.json").read_bytes())
    before = out.read_bytes()
    one_error_line(
        run("synth", ENV, work / "spec.json", "--out", out, "--export-dot", work / "spec.json"), "not a DOT"
    )
    one_error_line(
        run("synth", ENV, work / "spec.json", "--out", out, "--export-dot", tmp_path / "big.dot"), "DOT"
    )
    assert out.read_bytes() == before and not (tmp_path / "big.dot").exists()
    # --export-prism writes M.prism and M.props; a .props file of the user's is not replaced
    (tmp_path / "m.props").write_text("my props\n")
    one_error_line(
        run("synth", ENV, work / "spec.json", "--out", out, "--export-prism", tmp_path / "m.prism"),
        "m.props: exists and is not a PRISM property",
    )
    assert (tmp_path / "m.props").read_text() == "my props\n" and not (tmp_path / "m.prism").exists()
    assert out.read_bytes() == before


def test_expert_train_refuses_a_folder_of_another_run(tmp_path):
    out = tmp_path / "e"
    assert run("expert", "train", ENV, "--out", out, "--timesteps", "256", "--episodes", "2").exit_code == 0
    metrics = (out / "metrics.json").read_bytes()
    args = ("expert", "train", "SlipperyDistShift2-v0", "--seed", "7", "--out", out, "--timesteps", "256")
    one_error_line(run(*args, "--episodes", "2"), "--overwrite")
    assert (out / "metrics.json").read_bytes() == metrics
    (out / "notes.txt").write_text("mine")
    r = run(*args, "--episodes", "2", "--overwrite", "--json")
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["env_id"] == "SlipperyDistShift2-v0" and m["seed"] == 7
    assert (out / "notes.txt").read_text() == "mine"  # --overwrite removes only what the old run wrote


# --- 3. artifacts that do not match the layout ---------------------------------------------
SMALL = "#####\n#>.G#\n#...#\n#####\n"


def test_frozen_policies_refuse_a_layout_of_another_size(work, tmp_path):
    small = tmp_path / "small.txt"
    small.write_text(SMALL)
    assert (
        run(
            "imitate", "bc", work / "demos", "--out", tmp_path / "bc", "--n-epochs", "1", "--episodes", "2"
        ).exit_code
        == 0
    )
    line = one_error_line(
        run("evaluate", tmp_path / "bc", "--env", small, "--episodes", "3"), "cannot run on"
    )
    assert "9x7" in line and "5x4" in line
    one_error_line(
        run("render", tmp_path / "bc" / "policy.zip", "--env", small, "--out", tmp_path / "x.gif"),
        "cannot run",
    )


def test_a_product_policy_on_another_layout_is_replanned_and_says_so(work, tmp_path):
    small = tmp_path / "small.txt"
    small.write_text(SMALL)
    r = run("evaluate", work / "policy.json", "--env", small, "--episodes", "3", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["replanned"] is True and "replanned on" in r.stderr


# --- 4. tracebacks ------------------------------------------------------------------------
def test_gzip_traces_are_read_and_binary_files_refused(work, tmp_path):
    gz = tmp_path / "t.jsonl.gz"
    gz.write_bytes(gzip.compress((work / "traces.jsonl").read_bytes()))
    assert run("spec", "learn", gz, "--format", "jsonl", "--out", tmp_path / "s.json").exit_code == 0
    bad = tmp_path / "bad.jsonl"
    bad.write_bytes(b'["empty"]\n\xff\xfe\n')
    one_error_line(run("spec", "learn", bad, "--out", tmp_path / "s2.json"), "bad.jsonl:2: not UTF-8")
    lay = tmp_path / "lay.txt"
    lay.write_bytes(b"###\n#\xff#\n###\n")
    one_error_line(run("env", "info", lay), "not a UTF-8 text file")
    glay = tmp_path / "lay.txt.gz"
    glay.write_bytes(gzip.compress(SMALL.encode()))
    assert run("env", "info", glay, "--json").exit_code == 0


@pytest.mark.parametrize(
    "args",
    [
        ("spec", "learn", "{traces}", "--out", "{dir}"),
        ("spec", "learn", "{traces}", "--out", "{spec}/x.json"),
        ("spec", "draw", "{spec}", "--out", "{dir}/"),
        ("synth", ENV, "{spec}", "--out", "{dir}"),
        ("synth", ENV, "{spec}", "--out", "{dir}/p.json", "--export-prism", "{dir}"),
        ("env", "show", ENV, "--png", "{dir}"),
        ("render", "oracle:" + ENV, "--out", "{dir}/x"),
    ],
)
def test_bad_output_paths_give_one_line(work, tmp_path, args):
    fill = {"traces": work / "traces.jsonl", "spec": work / "spec.json", "dir": tmp_path}
    one_error_line(run(*(a.format(**fill) for a in args)))


@pytest.mark.parametrize(
    "args, needle",
    [
        (("synth", ENV, "{spec}", "--out", "{dir}/p.json", "--horizon", "-1"), "horizon"),
        (("evaluate", "oracle:" + ENV, "--episodes", "0"), "--episodes"),
        (("evaluate", "oracle:" + ENV, "--episodes", "-3"), "--episodes"),
        # numpy refused an array of this many episodes with a traceback
        (
            ("evaluate", "oracle:" + ENV, "--episodes", "100000000000000000000"),
            "--episodes must be at most 10,000,000",
        ),
        (("imitate", "gail", "{demos}", "--out", "{dir}/g", "--timesteps", "1000"), "less than one round"),
        (("spec", "learn", "{traces}", "--out", "{dir}/s.json", "--eps", "5"), "eps"),
        (("compare", "--tiny", "--seeds", "0", "--out", "{dir}/c"), "--seeds"),
        (
            (
                "demos",
                "record",
                "oracle",
                "--env",
                ENV,
                "-n",
                "1",
                "--failures",
                "1",
                "--epsilon",
                "nan",
                "--out",
                "{dir}/d",
            ),
            "--epsilon must be in [0, 1], got nan",
        ),
    ],
)
def test_bad_numbers_give_one_line(work, tmp_path, args, needle):
    fill = {
        "spec": work / "spec.json",
        "dir": tmp_path,
        "demos": work / "demos",
        "traces": work / "traces.jsonl",
    }
    one_error_line(run(*(a.format(**fill) for a in args)), needle)


# --- 5. silent wrong results ----------------------------------------------------------------
def test_a_format_mismatch_is_refused(work, tmp_path):
    txt = tmp_path / "traces.txt"
    txt.write_bytes((work / "traces.jsonl").read_bytes())
    one_error_line(run("spec", "learn", txt, "--out", tmp_path / "s.json"), "looks like JSON Lines")
    labelled = tmp_path / "labelled.txt"
    labelled.write_text('{"trace": ["a", "b"], "accepted": true}\n{"trace": ["b"], "accepted": false}\n')
    one_error_line(run("spec", "learn", labelled, "--out", tmp_path / "s.json"), "looks like JSON Lines")
    braces = tmp_path / "braces.txt"  # symbols in braces, not JSON: plain text
    braces.write_text("{a} {b}\n{b}\n")
    assert run("spec", "learn", braces, "--out", tmp_path / "b.json").exit_code == 0
    abb = tmp_path / "abb.txt"
    abb.write_text("2 2\n1 2 a b\n1 1 a\n")
    one_error_line(run("spec", "learn", abb, "--out", tmp_path / "s.json"), "Abbadingo")
    assert not (tmp_path / "s.json").exists()


def test_an_unreachable_goal_warns_and_strict_fails(work, tmp_path):
    lay = tmp_path / "walled.txt"
    lay.write_text("#######\n#>.#.G#\n#..#..#\n#######\n")
    r = run("env", "info", lay, "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["optimal_value"] == 0.0
    assert "goal cannot be reached" in r.stderr
    one_error_line(run("env", "info", lay, "--strict"), "goal cannot be reached")
    r = run("synth", lay, work / "spec.json", "--out", tmp_path / "p.json")
    assert r.exit_code == 0 and "cannot be satisfied" in r.stderr
    one_error_line(
        run("synth", lay, work / "spec.json", "--out", tmp_path / "p2.json", "--strict"),
        "cannot be satisfied",
    )
    assert not (tmp_path / "p2.json").exists()  # --strict fails before writing anything


def test_score_counts_unknown_symbols(work, tmp_path):
    t = tmp_path / "t.jsonl"
    t.write_text('["empty", "waterfall"]\n["empty", "atGoal"]\n')
    r = run("spec", "score", work / "spec.json", t, "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["unknown_symbol_traces"] == 1 and d["n_traces"] == 2 and "waterfall" in r.stderr


# --- 6. a hang ------------------------------------------------------------------------------
def test_show_a_pdfa_that_never_stops_returns_at_once(tmp_path):
    from automata import pdfa_from_table

    p = tmp_path / "loop.json"
    pdfa_from_table(["a", "b"], {0: {"a": (0.5, 0), "b": (0.5, 1)}, 1: {"a": (1.0, 0)}}, {}).save(p)
    r = run("spec", "show", p, "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["most_likely"] == [] and "probability 0" in r.stderr
    one_error_line(run("spec", "sample", p, "-n", "3"), "no trace")


# --- 7. smaller points ----------------------------------------------------------------------
def test_artifacts_respect_the_umask(work, tmp_path):
    old = os.umask(0o022)
    try:
        # The umask is read when automata.atomic is imported; this process's is 022 already in CI,
        # and the files below are written by the same code as every artifact.
        from automata.atomic import FILE_MODE

        assert run("synth", ENV, work / "spec.json", "--out", tmp_path / "p.json").exit_code == 0
        mode = stat.S_IMODE(os.stat(tmp_path / "p.json").st_mode)
        assert mode == FILE_MODE and mode != 0o600
    finally:
        os.umask(old)


def test_an_interrupt_exits_130_with_one_line(monkeypatch, tmp_path):
    from lfd.learners import expert

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(expert.PPOExpert, "fit", interrupted)
    r = run("expert", "train", ENV, "--out", tmp_path / "e", "--timesteps", "256")
    line = f"interrupted: the same command again continues from {tmp_path / 'e'} (--no-resume starts over)"
    assert r.exit_code == 130 and r.stderr.strip() == line and "Traceback" not in r.output
    # with --no-resume, a rerun starts over: the line does not promise to continue
    r = run("expert", "train", ENV, "--out", tmp_path / "e", "--timesteps", "256", "--no-resume")
    assert r.exit_code == 130 and r.stderr.strip() == "interrupted"
    # GAIL continues from its checkpoints; BC, which keeps none, starts over
    from lfd.learners import bc, gail

    monkeypatch.setattr(gail.GAILLearner, "fit", interrupted)
    monkeypatch.setattr(bc.BC, "fit", interrupted)
    demos = tmp_path / "d"
    assert run("demos", "record", "oracle", "--env", ENV, "-n", "2", "--out", demos).exit_code == 0
    r = run("imitate", "gail", demos, "--out", tmp_path / "g")
    want = f"interrupted: the same command again continues from {tmp_path / 'g'} (--no-resume starts over)"
    assert r.exit_code == 130 and r.stderr.strip() == want, r.stderr
    r = run("imitate", "bc", demos, "--out", tmp_path / "b")
    assert r.exit_code == 130 and r.stderr.strip() == "interrupted", r.stderr
    # a command that does not resume says only that it was interrupted
    from lfd.cli import spec as spec_cli

    monkeypatch.setattr(spec_cli, "learn_pdfa", interrupted)
    traces = tmp_path / "t.abbadingo"
    traces.write_text("2 2\n1 2 a b\n1 1 a\n")
    r = run("spec", "learn", traces, "--out", tmp_path / "s.json")
    assert r.exit_code == 130 and r.stderr.strip() == "interrupted"
    # the studies read their finished units back: task compare has --no-resume, compare has none
    from lfd.experiments import compare, tasks

    monkeypatch.setattr(tasks, "run_task_study", interrupted)
    monkeypatch.setattr(compare, "run_compare", interrupted)
    r = run("task", "compare", "--preset", "tiny", "--out", tmp_path / "t")
    want = f"interrupted: the same command again continues from {tmp_path / 't'} (--no-resume starts over)"
    assert r.exit_code == 130 and r.stderr.strip() == want, r.stderr
    r = run("compare", "--tiny", "--out", tmp_path / "c")
    want = f"interrupted: the same command again continues from {tmp_path / 'c'}"
    assert r.exit_code == 130 and r.stderr.strip() == want, r.stderr


def test_score_and_learn_never_write_over_their_inputs_or_each_other(tmp_path):
    """spec score --out naming its own trace file, or another Abbadingo file of numeric symbols
    (which once passed for a score file); spec learn --dot naming the --out file, or a .png (the
    PNG goes beside the DOT file): one error line each, and every file as it was."""
    data = "3 2\n1 2 0 1\n0 1 1\n1 1 0\n"
    traces, other = tmp_path / "num.abbadingo", tmp_path / "other.abbadingo"
    traces.write_text(data)
    other.write_text(data)
    spec = tmp_path / "n.json"
    assert run("spec", "learn", traces, "--algo", "edsm", "--out", spec).exit_code == 0
    learned = spec.read_bytes()
    one_error_line(run("spec", "score", spec, traces, "--out", traces), "is an input of this command")
    one_error_line(run("spec", "score", spec, traces, "--out", other), "is not a score file")
    scores = tmp_path / "scores.txt"
    for _ in range(2):  # its own earlier output is replaced
        assert run("spec", "score", spec, traces, "--out", scores).exit_code == 0
    assert len(scores.read_text().split()) == 3
    one_error_line(
        run("spec", "learn", traces, "--algo", "edsm", "--out", spec, "--dot", spec), "is the --out file"
    )
    one_error_line(
        run("spec", "learn", traces, "--algo", "edsm", "--out", spec, "--dot", tmp_path / "n.png"),
        "name it .dot",
    )
    png_out = tmp_path / "s.png"
    one_error_line(
        run("spec", "learn", traces, "--algo", "edsm", "--out", png_out, "--dot", tmp_path / "s.dot"),
        "its PNG would be the --out file",
    )
    assert not png_out.exists()
    one_error_line(
        run("spec", "learn", traces, "--algo", "edsm", "--holdout", "0.9", "--out", tmp_path / "h.json"),
        "--holdout 0.9 holds out all 2 accepted traces",
    )
    one_error_line(
        run("spec", "learn", traces, "--algo", "edsm", "--holdout", "0.2", "--out", tmp_path / "h.json"),
        "--holdout 0.2 of the 2 accepted traces of",
    )
    assert not (tmp_path / "h.json").exists()
    assert traces.read_text() == data and other.read_text() == data and spec.read_bytes() == learned


@pytest.mark.parametrize(
    "args, needle",
    [
        (("--eps", "0"), "--eps: eps must be in (0, 2], got 0.0"),
        (("--eps", "nan"), "--eps: eps must be a number or 'auto', got nan"),
        (("--algo", "mdi", "--eps", "-1"), "--eps: mdi's eps (alpha) must be >= 0"),
        (("--algo", "edsm", "--eps", "auto"), "--eps: edsm has no parameter"),
    ],
)
def test_a_bad_eps_is_the_one_line_even_with_rejected_traces_set_aside(tmp_path, args, needle):
    """--eps is checked before the file is read: no "set aside" warning before the error."""
    p = tmp_path / "l.abbadingo"
    p.write_text("4 2\n1 2 a b\n1 1 a\n0 1 b\n0 2 b b\n")
    one_error_line(run("spec", "learn", p, "--out", tmp_path / "s.json", *args), needle)
    assert not (tmp_path / "s.json").exists()


@pytest.mark.parametrize("suffix", [".svg", ".pdf", ".png"])
def test_draw_replaces_its_own_picture_and_nothing_else(work, tmp_path, suffix):
    precious = tmp_path / f"notes{suffix}"
    precious.write_text("precious\n")
    one_error_line(run("spec", "draw", work / "spec.json", "--out", precious), "is not a picture")
    assert precious.read_text() == "precious\n"
    pic = tmp_path / f"pic{suffix}"
    for _ in range(2):
        assert run("spec", "draw", work / "spec.json", "--out", pic).exit_code == 0


def test_spec_sample_does_not_replace_a_text_file_of_another_kind(tmp_path):
    """Any text reads as plain-text traces, so --out must have a trace file's suffix: a file of
    another name is refused, new or not (so a file it wrote can always be replaced), and a trace
    file it wrote is replaced by the next run; a file of a trace suffix that is no trace file is
    kept."""
    from automata import pdfa_from_table

    spec = tmp_path / "s.json"
    pdfa_from_table(["a"], {0: {"a": (0.9, 0)}}, {0: 0.1}).save(spec)
    for name in ("README.md", "notes", "new-samples", "new.csv"):
        f = tmp_path / name
        if not name.startswith("new"):
            f.write_text("my notes\n")
        one_error_line(
            run("spec", "sample", spec, "--out", f, "--format", "jsonl"), "name the trace file .jsonl"
        )
        if name.startswith("new"):
            assert not f.exists()
        else:
            assert f.read_text() == "my notes\n"
    bad = tmp_path / "data.json"
    bad.write_text('{"format": "lfd-pdfa"}\n')
    one_error_line(run("spec", "sample", spec, "--out", bad), "is not a trace file")
    assert bad.read_text() == '{"format": "lfd-pdfa"}\n'
    for old in (tmp_path / "old.jsonl", tmp_path / "old.abbadingo"):  # (it may sample an empty trace)
        assert run("spec", "sample", spec, "--out", old, "--seed", "1").exit_code == 0
        r = run("spec", "sample", spec, "--out", old, "--seed", "2")
        assert r.exit_code == 0, r.output


def test_spec_sample_refuses_an_empty_trace_in_plain_text(tmp_path):
    """A blank line is no trace in plain text (read_traces refuses it), on stdout as in a file."""
    from automata import pdfa_from_table, read_traces

    spec = tmp_path / "s.json"
    pdfa_from_table(["a"], {0: {"a": (0.5, 0)}}, {0: 0.5}).save(spec)
    one_error_line(run("spec", "sample", spec, "-n", "20"), "cannot hold an empty trace")
    one_error_line(run("spec", "sample", spec, "-n", "20", "--out", tmp_path / "t.txt"), "is empty")
    assert not (tmp_path / "t.txt").exists()
    r = run("spec", "sample", spec, "-n", "20", "--format", "jsonl")
    assert r.exit_code == 0 and "[]" in r.stdout.splitlines()
    assert run("spec", "sample", spec, "-n", "20", "--out", tmp_path / "t.jsonl").exit_code == 0
    assert [] in read_traces(tmp_path / "t.jsonl")


# --- reported by a probe of the CLI with bad input (stop 31) -----------------------------------
def test_jsonl_keys_given_twice_are_refused_and_a_bom_is_skipped(tmp_path):
    """json keeps the last of a key given twice: the trace ["b"], or a trace counted rejected."""
    from automata import read_labelled_traces

    for line in ('{"trace": ["a"], "trace": ["b"]}', '{"trace": ["a"], "accepted": true, "accepted": false}'):
        p = tmp_path / "dup.jsonl"
        p.write_text(line + "\n")
        one_error_line(run("spec", "learn", p, "--out", tmp_path / "s.json"), "dup.jsonl:1: the key")
        assert not (tmp_path / "s.json").exists()
    p = tmp_path / "bom.jsonl"  # a byte-order mark, as Windows editors write it: read as UTF-8
    p.write_bytes('["empty", "atGoal"]\n{"trace": ["lava"], "accepted": false}\n'.encode("utf-8-sig"))
    assert read_labelled_traces(p) == ([["empty", "atGoal"], ["lava"]], [True, False])
    assert run("spec", "learn", p, "--out", tmp_path / "s.json").exit_code == 0


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("initial", True, "'initial' must be an integer, got True"),
        ("n_states", 3.5, "'n_states' must be an integer, got 3.5"),
        ("alphabet", "ab", "'alphabet' must be a list"),
    ],
)
def test_a_pdfa_file_with_a_boolean_or_float_for_an_index_is_refused(tmp_path, field, value, needle):
    """int(True) is 1 and int(3.5) is 3: such files were read as other PDFAs."""
    from automata import pdfa_from_table

    d = pdfa_from_table(["a", "b"], {0: {"a": (0.5, 0)}}, {0: 0.5}).to_dict()
    d[field] = value
    p = tmp_path / "s.json"
    p.write_text(json.dumps(d))
    one_error_line(run("spec", "show", p), needle)


def test_pdfa_transitions_with_a_boolean_or_float_state_are_refused(tmp_path):
    from automata import PDFA, PDFAError, pdfa_from_table

    d = pdfa_from_table(["a"], {0: {"a": (0.5, 0)}}, {0: 0.5}).to_dict()
    for bad, needle in (
        ([0, "a", 0.5, True], "target"),
        ([0.0, "a", 0.5, 0], "source"),
        ([0, "a", True, 0], "probability"),
    ):
        with pytest.raises(PDFAError, match=needle):
            PDFA.from_dict({**d, "transitions": [bad]})


@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda m: m["labels"][0].__setitem__(0, "zzz"), "trajectory 0, step 0: label 'zzz', but its state"),
        (lambda m: m["labels"][0].__setitem__(1, "lava"), "step 1: label 'lava', but its state"),
        (lambda m: m["states"][0].__setitem__(1, m["states"][0][1] + 0.5), "every state must be an integer"),
        (lambda m: m["actions"][0].__setitem__(0, True), "every action must be an integer"),
        (lambda m: m["labels"].pop(), "different numbers of trajectories"),
    ],
)
def test_demos_whose_labels_or_states_do_not_fit_the_layout_are_refused(work, tmp_path, change, needle):
    """A label that is not its state's (it went into the learned spec's alphabet), or a float
    state (truncated), in a demonstrations folder's meta.json."""
    import shutil

    d = tmp_path / "demos"
    shutil.copytree(work / "demos", d)
    meta = json.loads((d / "meta.json").read_text())
    change(meta)
    (d / "meta.json").write_text(json.dumps(meta))
    one_error_line(run("imitate", "synthesis-reach", d, "--out", tmp_path / "out"), needle)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "args, needle",
    [
        (("--eps", "0.1"), "--eps is not an option of --method counts"),
        (("--observe", "label+state"), "--observe is not an option of --method counts"),
        (("--demos", "{demos}"), "--demos is read only with --explore demos"),
        (("--method", "ioalergia", "--alpha", "0.2"), "--alpha is not an option of --method ioalergia"),
        (
            ("--method", "ioalergia", "--explore", "uniform"),
            "--explore is not an option of --method ioalergia",
        ),
    ],
)
def test_model_learn_refuses_an_option_the_method_ignores(work, tmp_path, args, needle):
    fill = {"demos": work / "demos"}
    out = tmp_path / "m.json"
    r = run("model", "learn", ENV, "--steps", "100", "--out", out, *(a.format(**fill) for a in args))
    one_error_line(r, needle)
    assert not out.exists()


def test_misleading_messages_now_say_what_is_wrong(tmp_path):
    """An empty env name was "'.': is a folder"; --max-len -1 blamed the spec; an Abbadingo file
    whose header says 0 traces was "empty"; a DFA's "accepting": "done" was read letter by
    letter; --format against --out's suffix wrote a file that reads as another format."""
    from automata import pdfa_from_table

    one_error_line(run("env", "info", ""), "no env given ('')")
    one_error_line(run("evaluate", "oracle:"), "no env given ('')")
    spec = tmp_path / "s.json"
    pdfa_from_table(["a"], {0: {"a": (0.5, 0)}}, {0: 0.5}).save(spec)
    one_error_line(run("spec", "sample", spec, "--max-len", "-1"), "--max-len must be >= 0, got -1")
    one_error_line(
        run("spec", "sample", spec, "--out", tmp_path / "t.jsonl", "--format", "abbadingo"),
        "--format abbadingo does not fit --out",
    )
    assert not (tmp_path / "t.jsonl").exists()
    for labels, needle in (
        ("a,,b", "an empty label"),
        ("a,a", "'a' is listed twice"),
    ):  # were dropped, merged
        one_error_line(
            run("spec", "write", "universal", "--labels", labels, "--out", tmp_path / "u.json"), needle
        )
    assert not (tmp_path / "u.json").exists()
    (tmp_path / "z.abbadingo").write_text("0 2\n")
    one_error_line(
        run("spec", "learn", tmp_path / "z.abbadingo", "--out", tmp_path / "z.json"),
        "z.abbadingo:1: no traces (the header says 0",
    )
    task = {
        "format": "lfd-task", "version": 1, "name": "mine", "description": "x", "env": "DistShift1",
        "dfa": {"format": "lfd-dfa", "version": 1, "alphabet": ["empty", "atGoal", "lava"],
                "states": ["running", "done"], "initial": "running", "accepting": "done",
                "transitions": [["running", "atGoal", "done"]]},
    }  # fmt: skip
    (tmp_path / "task.json").write_text(json.dumps(task))
    one_error_line(run("task", "show", tmp_path / "task.json"), "'accepting' must be a list, got 'done'")


def test_a_setting_that_asks_for_more_memory_than_there_is_is_one_line(monkeypatch):
    """numpy's MemoryError (``synth --horizon 1000000000`` asked for 864 GiB, ``model learn
    --steps 10000000000000`` for 73 TiB) was a traceback. Raised here by a stand-in, so that the
    test does not depend on whether the machine's kernel refuses such an allocation up front."""
    import envs

    def huge(*a, **k):
        raise MemoryError("Unable to allocate 864. GiB for an array with shape (1000000001, 116)")

    monkeypatch.setattr(envs.EnvSpec, "resolve", huge)
    one_error_line(run("env", "info", ENV), "out of memory: Unable to allocate 864. GiB")


def test_overwrite_removes_only_the_run_s_own_files(work, tmp_path):
    """`--overwrite` removed whatever run.json listed as outputs: `../precious.txt`, an absolute
    path, `.` (the whole folder, the user's notes in it). A junk run.json was a traceback."""
    out = tmp_path / "o"
    assert run("imitate", "synthesis-reach", work / "demos", "--out", out).exit_code == 0
    stamp = json.loads((out / "run.json").read_text())
    (tmp_path / "precious.txt").write_text("keep\n")
    for bad in ("../precious.txt", str(tmp_path / "precious.txt"), "."):
        (out / "run.json").write_text(json.dumps({**stamp, "outputs": [*stamp["outputs"], bad]}))
        r = run("imitate", "synthesis-reach", work / "demos", "--out", out, "--eps", "0.2", "--overwrite")
        one_error_line(r, f"lists {bad!r} among its outputs, which is not a file of")
        assert (tmp_path / "precious.txt").exists() and (out / "policy.json").exists()
    # the journal of a run killed before it listed its outputs: names outside the folder would make
    # every entry of it the run's (the user's notes too)
    (out / "notes.txt").write_text("mine\n")
    for bad in (["../x"], ["a/b"], [".."], ["run.json"]):
        (out / "run.json").write_text(json.dumps({**stamp, "present_before": bad}))
        r = run("imitate", "synthesis-reach", work / "demos", "--out", out, "--eps", "0.2", "--overwrite")
        one_error_line(r, f"lists {bad[0]!r} among the entries there before the run, which is not a name in")
        assert (out / "notes.txt").exists() and (out / "policy.json").exists()
    for junk in (
        "{junk",
        "[1, 2]",
        json.dumps({**stamp, "outputs": [["x"]]}),
        json.dumps({**stamp, "present_before": "x"}),
    ):
        (out / "run.json").write_text(junk)
        one_error_line(
            run("imitate", "synthesis-reach", work / "demos", "--out", out), "run.json: not a run record"
        )


def test_json_files_with_a_key_given_twice_are_refused(work, tmp_path):
    """json keeps the last of two equal keys: a PDFA's second "initial", a policy's second
    "horizon", a demonstrations folder's second "labels" were read silently."""
    import shutil

    spec = (work / "spec.json").read_text()
    p = tmp_path / "s.json"
    p.write_text(spec.replace('"initial"', '"initial": 0, "initial"', 1))
    one_error_line(run("spec", "show", p), "the key 'initial' is given twice")
    pol = (work / "policy.json").read_text()
    q = tmp_path / "p.json"
    q.write_text(pol.replace('"horizon"', '"horizon": 5, "horizon"', 1))
    one_error_line(run("evaluate", q, "--episodes", "2"), "the key 'horizon' is given twice")
    d = tmp_path / "demos"
    shutil.copytree(work / "demos", d)
    meta = (d / "meta.json").read_text()
    (d / "meta.json").write_text(meta.replace('"labels"', '"labels": [], "labels"', 1))
    one_error_line(
        run("imitate", "synthesis-reach", d, "--out", tmp_path / "o"), "the key 'labels' is given twice"
    )
