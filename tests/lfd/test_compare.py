"""``lfd compare`` with a tiny budget, the notebooks executed on its cached results, and a
user's own method added as the README says."""

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from envs import ENV_IDS
from lfd.cli import app
from lfd.experiments.compare import CompareConfig
from lfd.experiments.report import COLUMNS

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compare")]
ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    r = CliRunner().invoke(app, ["compare", "--tiny", "--seeds", "2", "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    return out, json.loads(r.stdout)


def test_result_files_one_row_per_method_and_seed(tiny_run):
    out, _ = tiny_run
    rows = list(csv.DictReader((out / "results.csv").read_text().splitlines()))
    methods = CompareConfig().methods
    assert "expert" in methods and "rl-expert" not in methods  # the expert, then every learner from demos
    assert sorted((r["method"], r["seed"]) for r in rows) == sorted(
        (m, str(s)) for m in methods for s in (0, 1)
    )
    for r in rows:
        assert set(COLUMNS) <= set(r)
        # every policy here has exact statistics; only the neural ones have a stochastic version
        assert all(r[c] not in ("", None) for c in COLUMNS if not c.startswith("stochastic")), r
        neural = r["method"] in ("expert", "gail", "bc")
        assert (r["stochastic_return"] != "") == neural, r
    data = json.loads((out / "results.json").read_text())
    assert len(data["rows"]) == len(rows)
    md = (out / "results.md").read_text()
    assert "## On the training layout" in md and "## Transfer" in md
    transfer = list(csv.DictReader((out / "transfer.csv").read_text().splitlines()))
    assert {r["eval_env"] for r in transfer} == set(ENV_IDS) - {"SlipperyDistShift1-v0"}
    for p in (
        "learning_curves_SlipperyDistShift1-v0.png",
        "demo_sizes.png",
        "mce_reward_heatmap.png",
        "pdfa.png",
    ):
        assert (out / "plots" / p).read_bytes()[:4] == b"\x89PNG"
    assert (out / "plots" / "gifs" / "synthesis-reach_SlipperyDistShift3-v0.gif").read_bytes()[:3] == b"GIF"


def test_tiny_shows_the_result(tiny_run):
    """The quick look works: the expert and synthesis (reach) reach the optimum on the training
    layout (exact values, every seed), synthesis still does after transfer, and only the expected
    specifications warn that they cannot be satisfied: eps chosen by held-out likelihood keeps
    the demonstrations' one length (synthesis-reach-auto, on DistShift3), and on DistShift3a,
    whose only route passes a label no demonstration showed, every learned specification that does
    not smooth unseen labels in. (The likelihood objective imitates the demonstrations' most
    likely trace rather than the fastest one, so it is held to 95%.)"""
    _, res = tiny_run
    smoothing = {"synthesis-reach-smoothed", "spec-no-lava"}
    for w in res["warnings"]:
        method, rest = w.split(" trained on ", 1)
        assert "value 0 on" in rest, w
        assert method == "synthesis-reach-auto" or (
            rest.endswith("SlipperyDistShift3a-v0: the learned specification cannot be satisfied there, so its "
                          "controller acts blindly") and method not in smoothing
        ), w  # fmt: skip
    assert any(w.startswith("synthesis-reach trained") and "3a-v0" in w for w in res["warnings"])
    for row in res["rows"]:
        if row["method"] in ("expert", "synthesis-reach"):
            assert row["exact_value"] >= 0.99 * row["optimal_value"], row
        if row["method"] == "synthesis-likelihood":
            assert row["exact_value"] >= 0.95 * row["optimal_value"], row
    for row in res["transfer"]:
        spec = row["method"].startswith(("synthesis", "spec-")) and row["method"] != "synthesis-reach-auto"
        unseen = row["eval_env"] == "SlipperyDistShift3a-v0" and row["method"] not in smoothing
        if spec and not unseen:  # replanned: it reaches the goal, though maybe slowly
            assert row["success_rate"] >= 0.95 and row["lava_rate"] == 0.0, row
        if row["method"].startswith("mce-irl-labels"):  # a label reward replanned transfers everywhere
            assert row["exact_success"] >= 0.99, row


def test_a_weak_expert_and_an_unsatisfiable_spec_are_flagged():
    from lfd.experiments.compare import flag_rows

    rows = [
        {"method": "bc", "train_env": "A", "eval_env": "A", "seed": 0},
        {"method": "synthesis-reach", "train_env": "A", "eval_env": "B", "seed": 0, "predicted_value": 0.0},
    ]
    warnings = flag_rows(rows, [{"train_env": "A", "seed": 0, "expert_fraction": 0.4}])
    assert len(warnings) == 2 and "40%" in warnings[0] and "value 0 on B" in warnings[1]
    assert rows[0]["flags"] == ["weak expert"] and rows[1]["flags"] == ["weak expert", "spec value 0"]


def test_second_run_reuses_artifacts(tiny_run):
    out, first = tiny_run
    r = CliRunner().invoke(app, ["compare", "--tiny", "--seeds", "2", "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    second = json.loads(r.stdout)
    assert second["rows"] == first["rows"]  # same seeds, cached artifacts: identical numbers
    assert second["transfer"] == first["transfer"]
    assert second["wall_time_s"] < first["wall_time_s"]


def test_a_damaged_cache_file_is_redone_or_named(tiny_run, tmp_path):
    """An evaluation cached as ``{}`` gave a blank row in the tables, junk a traceback: it is
    evaluated again. A training result that is junk stops the run with one line naming it (the
    pipeline's own error, not a traceback of RuntimeError)."""
    import shutil

    out, first = tiny_run
    c = tmp_path / "c"
    shutil.copytree(out, c)
    evals = sorted(c.glob("cache/*/seed0/bc-*/eval/*.json"))
    assert evals
    evals[0].write_text("{}")
    evals[-1].write_text("{junk")
    r = CliRunner().invoke(app, ["compare", "--tiny", "--seeds", "2", "--out", str(c), "--json"])
    assert r.exit_code == 0, r.output

    def numbers(rows):  # the rows without wall times (a redone evaluation takes its own)
        return [{k: v for k, v in row.items() if "time" not in k and "seconds" not in k} for row in rows]

    assert numbers(json.loads(r.stdout)["transfer"]) == numbers(first["transfer"])
    # a policy that cannot be loaded: its row says so, and is not cached, so a repaired file counts
    zipf = next(iter(c.glob("cache/*/seed0/bc-*/policy.zip")))
    good = zipf.read_bytes()
    zipf.write_bytes(good[:200])
    for e in c.glob("cache/*/seed0/bc-*/eval/*.json"):
        e.unlink()
    r = CliRunner().invoke(app, ["compare", "--tiny", "--seeds", "2", "--out", str(c), "--json"])
    assert r.exit_code == 0, r.output
    bc0 = [t for t in json.loads(r.stdout)["transfer"] if t["method"] == "bc" and t["seed"] == 0]
    assert bc0 and all("cannot load the policy" in t["status"] for t in bc0), bc0
    zipf.write_bytes(good)
    r = CliRunner().invoke(app, ["compare", "--tiny", "--seeds", "2", "--out", str(c), "--json"])
    assert r.exit_code == 0, r.output
    assert numbers(json.loads(r.stdout)["transfer"]) == numbers(first["transfer"])
    metrics = next(iter(c.glob("cache/*/seed0/bc-*/metrics.json")))
    metrics.write_text("{junk")
    r = CliRunner().invoke(app, ["compare", "--tiny", "--seeds", "2", "--out", str(c)])
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("error: ")]
    assert r.exit_code == 2 and len(lines) == 1, r.output
    assert f"{metrics}: not a training result" in lines[0] and "Traceback" not in r.output


NOTEBOOK_CHECKS = {
    # notebook: text each must show in its outputs (the results it is for)
    "01_pipeline.ipynb": ["states, labels", "most likely traces", "reach"],
    "02_imitation_vs_synthesis.ipynb": ["| DistShift1 | synthesis-reach |", "image/png"],
    "03_transfer.ipynb": ["| DistShift1 | DistShift3 | synthesis-reach |", "exact_success", "image/png"],
    "06_bring_your_own.ipynb": [
        "predicted P(task) 1.0000; achieved 1.0000",
        "P(task) by the hand-written task",
        "image/png",
    ],
}


@pytest.mark.parametrize("name", sorted(NOTEBOOK_CHECKS))
def test_notebook_executes_and_shows_its_results(tiny_run, tmp_path, name, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    out, _ = tiny_run
    monkeypatch.setenv("LFD_NOTEBOOK_BUDGET", "tiny")
    monkeypatch.setenv("LFD_NOTEBOOK_OUT", str(out))
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    NotebookClient(
        nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    shown = json.dumps([o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])])
    for needle in NOTEBOOK_CHECKS[name]:
        assert needle in shown, (name, needle)
    assert not list(tmp_path.iterdir()), "notebooks write into their output folder, not their own"


def readme_plugin() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"## Add a method.*?```python\n(.*?)```", text, re.S)
    assert m, "the README has an 'Add a method' section with a Python block"
    return m.group(1)


def test_readme_add_a_method_runs_through_compare(tmp_path):
    """The README's own example learner, registered through LFD_PLUGINS, runs in `lfd compare --tiny`
    in a fresh process with two workers, and gets a row on every layout."""
    (tmp_path / "my_methods.py").write_text(readme_plugin())
    env = dict(os.environ, PYTHONPATH=str(tmp_path), LFD_PLUGINS="my_methods")
    out = tmp_path / "cmp"
    cmd = [
        sys.executable,
        "-m",
        "lfd.cli",
        "compare",
        "--tiny",
        "--seeds",
        "1",
        "--method",
        "uniform",
        "--out",
        str(out),
        "--json",
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    rows = res["rows"] + res["transfer"]
    uniform = [row for row in rows if row["method"] == "uniform"]
    assert {row["eval_env"] for row in uniform} == set(ENV_IDS)
    assert all(row["status"] == "ok" and 0 <= row["success_rate"] < 1 for row in uniform)
    assert {row["method"] for row in rows} == {"expert", "uniform"}
