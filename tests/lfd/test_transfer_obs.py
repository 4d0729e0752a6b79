"""The transfer study over observations (lfd.experiments.transfer_obs), its command
(bench/study_transfer_obs.py) and notebook 05."""

import importlib.util
import json
from pathlib import Path

import pytest
from scipy import stats

from lfd.experiments.transfer_obs import (
    TransferStudyError,
    aggregate,
    markdown,
    run_transfer_study,
    study_config,
    target,
)

ROOT = Path(__file__).resolve().parents[2]


def _bench():
    spec = importlib.util.spec_from_file_location(
        "study_transfer_obs", ROOT / "bench" / "study_transfer_obs.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _numbers(rows):
    return [{k: v for k, v in r.items() if k != "train_s"} for r in rows]


def test_the_tiny_study_is_deterministic_and_reuses_its_runs(tmp_path):
    cfg = study_config("tiny", n_seeds=1)
    a = run_transfer_study(cfg, tmp_path / "a")
    b = run_transfer_study(cfg, tmp_path / "b")
    assert _numbers(a["rows"]) == _numbers(b["rows"])
    # every (obs, n_layouts) has the train, held-out and DistShift3 rows
    keys = {(r["method"], r["obs"], r["n_layouts"], r["eval"]) for r in a["rows"]}
    runs = [("bc", o) for o in cfg.obs] + [("synthesis-reach", "labels")]
    evals = ("train", "held-out", "DistShift3")
    assert keys == {(m, o, k, e) for m, o in runs for k in cfg.n_layouts for e in evals}
    # synthesis replans on each layout's model: it reaches the goal there; it has no sampling
    syn = [r for r in a["rows"] if r["method"] == "synthesis-reach" and r["eval"] == "held-out"]
    assert syn and all(r["p_success"] > 0.9 and "p_success_sampled" not in r for r in syn)
    held = [r for r in a["rows"] if r["eval"] == "held-out"]
    assert all(r["layouts"] == cfg.heldout and 0 <= r["p_success"] + r["p_lava"] <= 1 + 1e-9 for r in held)
    stamps = sorted((tmp_path / "a").rglob("eval.json"))
    before = [p.stat().st_mtime_ns for p in stamps]
    again = run_transfer_study(cfg, tmp_path / "a")
    assert (
        again["rows"] == a["rows"] and [p.stat().st_mtime_ns for p in stamps] == before
    )  # nothing retrained
    assert "| bc | egocentric | 3 |" in markdown(a)


def test_aggregate_gives_the_t_interval_over_seeds_and_target_reads_it():
    rows = [
        {
            "method": "bc",
            "obs": "egocentric",
            "n_layouts": 100,
            "eval": ev,
            "seed": s,
            "runs": True,
            "p_success": p,
            "p_lava": 0.0,
            "return": 0.8 * p,
            "optimal": 0.9,
        }
        for s, p in enumerate((0.90, 0.95, 1.0))
        for ev in ("held-out", "DistShift3")
    ]
    table = aggregate(rows)
    h = next(r for r in table if r["eval"] == "held-out")
    half = stats.t.ppf(0.975, 2) * stats.tstd([0.90, 0.95, 1.0]) / 3**0.5
    assert h["p_success"] == pytest.approx(0.95) and h["p_success_ci"] == pytest.approx(half)
    assert h["return_ratio"] == pytest.approx(0.8 * 0.95 / 0.9)
    assert target(table)["bc"]["met"]
    rows[-1]["p_success"] = 0.1  # DistShift3 of the last seed fails: the mean drops below 0.9
    assert not target(aggregate(rows))["bc"]["met"]


def test_the_command_is_seeded_and_refuses_bad_settings(tmp_path, capsys):
    bench = _bench()
    args = [
        "--preset",
        "tiny",
        "--seeds",
        "1",
        "--obs",
        "egocentric",
        "--n-layouts",
        "2",
        "--methods",
        "bc",
        "--json",
    ]
    assert bench.main([*args, "--seed", "4", "--out", str(tmp_path / "a")]) == 0
    first = json.loads(capsys.readouterr().out)
    assert bench.main([*args, "--seed", "4", "--out", str(tmp_path / "b")]) == 0
    second = json.loads(capsys.readouterr().out)
    assert _numbers(first["rows"]) == _numbers(second["rows"]) and first["config"]["seed"] == 4
    assert (tmp_path / "a" / "transfer_obs.png").stat().st_size > 0
    for bad in (
        ["--preset", "huge"],
        ["--preset", "tiny", "--obs", "pixels"],
        ["--preset", "tiny", "--n-layouts", "0"],
    ):
        assert bench.main([*bad, "--out", str(tmp_path / "c")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: "), err
    with pytest.raises(TransferStudyError, match="gail_obs"):
        study_config("tiny", methods=("gail",), gail_obs=("full",))


def test_notebook_05_executes_and_shows_its_results(tmp_path, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("LFD_NOTEBOOK_BUDGET", "tiny")
    monkeypatch.setenv("LFD_NOTEBOOK_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("PYTHONPATH", str(ROOT))  # the kernel imports this checkout's packages
    (tmp_path / "cwd").mkdir()
    nb = nbformat.read(ROOT / "notebooks" / "05_observations.ipynb", as_version=4)
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path / "cwd")}}
    ).execute()
    shown = json.dumps([o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])])
    for needle in (
        "the tiny study",
        "| bc | egocentric |",
        "Target (bc",
        "image/png",
        "MiniGrid's 7x7 egocentric view",
    ):
        assert needle in shown, needle
    assert "Error" not in shown
    assert not list((tmp_path / "cwd").iterdir()), "the notebook writes into its output folder only"
