"""The observation study: exact evaluation of a greedy policy over observations against the
model's optimum, the reached-step logic, determinism, and resuming from per-cell files."""

import json

import gymnasium as gym
import numpy as np
import pytest

import envs
from lfd.exact import markov_stats
from lfd.experiments.observation_study import (
    Cell,
    ExactCurve,
    ObservationStudyConfig,
    ObservationStudyError,
    cell_path,
    cells,
    exact_greedy_value,
    markdown_table,
    obs_config,
    observation_ceiling,
    preset,
    reached,
    run_cell,
    run_grid,
    setting_mdp,
    stayed,
    summarise,
)


class LookupModel:
    """A stand-in for an SB3 model: ``predict`` maps each observation row back to its state (the
    rows must be distinct) and returns ``actions[state]``."""

    def __init__(self, table: np.ndarray, actions: np.ndarray) -> None:
        rows = np.asarray(table).reshape(len(table), -1)
        self.index = {r.tobytes(): s for s, r in enumerate(rows)}
        assert len(self.index) == len(rows), "observation rows must identify the state"
        self.actions = np.asarray(actions)
        self.observation_space = gym.spaces.Box(0.0, 255.0, shape=(rows.shape[1],), dtype=np.float32)

    def predict(self, obs, deterministic=True):
        rows = np.asarray(obs).reshape(len(obs), -1)
        return self.actions[[self.index[r.tobytes()] for r in rows]], None


def _optimal_stationary(mdp) -> np.ndarray:
    return np.asarray(mdp.optimal[1])[0].astype(np.int64)


def test_optimal_policy_over_observations_reaches_at_step_0_and_random_does_not():
    mdp = setting_mdp("SlipperyDistShift1-v0")
    table = np.asarray(envs.observation_table(mdp, obs_config("compact")))
    best = LookupModel(table, _optimal_stationary(mdp))
    curve = ExactCurve(mdp, "compact")
    curve.point(best, 0)
    assert curve.points[0]["exact_value"] == pytest.approx(mdp.optimal_value, rel=1e-9)
    assert reached(curve.points, 0.99, mdp.optimal_value)[0] == 0

    rng = np.random.default_rng(0)
    rand = ExactCurve(mdp, "compact")
    for n in (0, 5_000, 10_000):
        rand.point(LookupModel(table, rng.integers(mdp.n_actions, size=mdp.n_states)), n)
    values = [p["exact_value"] for p in rand.points]
    assert max(values) < 0.99 * mdp.optimal_value
    assert reached(rand.points, 0.99, mdp.optimal_value) == (None, None)
    # the wall time excludes the evaluations and never decreases
    walls = [p["wall_time"] for p in rand.points]
    assert walls == sorted(walls) and walls[0] >= 0


def test_reached_is_the_first_point_at_the_threshold():
    curve = [
        {"timesteps": 0, "exact_value": 0.0, "wall_time": 0.0},
        {"timesteps": 5_000, "exact_value": 0.5, "wall_time": 1.0},
        {"timesteps": 10_000, "exact_value": 0.99, "wall_time": 2.0},
        {"timesteps": 15_000, "exact_value": 0.9, "wall_time": 3.0},
        {"timesteps": 20_000, "exact_value": 1.0, "wall_time": 4.0},
    ]
    assert reached(curve, 0.99, 1.0) == (10_000, 2.0)
    assert reached(curve, 1.0, 1.0) == (20_000, 4.0)
    assert reached(curve, 0.99, 2.0) == (None, None)
    assert stayed(curve, 0.99, 1.0) == (20_000, 4.0)
    assert stayed(curve, 0.9, 1.0) == (10_000, 2.0)
    assert stayed(curve[:4], 0.99, 1.0) == (None, None)


def test_family_optimum_is_the_mean_of_its_layouts_and_is_reached_through_the_full_view():
    mdp = setting_mdp("family:3")
    layouts = envs.layout_family("train", 3)
    per_layout = [envs.compile_mdp(lay).optimal_value for lay in layouts]
    assert mdp.optimal_value == pytest.approx(np.mean(per_layout), rel=1e-9)
    table = np.asarray(envs.observation_table(mdp, obs_config("full")))
    assert table.shape == (mdp.n_states, 9 * 7 * 3)
    value = exact_greedy_value(LookupModel(table, _optimal_stationary(mdp)), "full", mdp)
    assert value == pytest.approx(mdp.optimal_value, rel=1e-9)


def test_config_errors_name_the_setting():
    with pytest.raises(ObservationStudyError, match="algos"):
        ObservationStudyConfig(algos=("ppo", "sac"))
    with pytest.raises(ObservationStudyError, match="family:N"):
        ObservationStudyConfig(settings=("family:x",))
    with pytest.raises(ObservationStudyError, match="Nope-v0"):
        ObservationStudyConfig(settings=("Nope-v0",))
    with pytest.raises(ObservationStudyError, match="total_timesteps"):
        ObservationStudyConfig(total_timesteps=0)
    with pytest.raises(ObservationStudyError, match="unknown setting"):
        preset("tiny", budget=3)
    assert preset("tiny", seeds=[1, 2]).seeds == (1, 2)


def _without_wall(row: dict) -> dict:
    r = {k: v for k, v in row.items() if k not in ("train_seconds", "seconds_to_threshold")}
    r["curve"] = [{k: v for k, v in p.items() if k != "wall_time"} for p in row["curve"]]
    return r


def test_run_cell_is_deterministic_and_its_final_value_is_exact():
    cfg = preset("tiny")
    mdp = setting_mdp("SlipperyDistShift1-v0")
    a = run_cell(cfg, Cell("SlipperyDistShift1-v0", "ppo", "egocentric+compact", 0), mdp)
    b = run_cell(cfg, Cell("SlipperyDistShift1-v0", "ppo", "egocentric+compact", 0), mdp)
    c = run_cell(cfg, Cell("SlipperyDistShift1-v0", "ppo", "egocentric+compact", 1), mdp)
    assert _without_wall(a) == _without_wall(b)
    assert a["final_actions"] != c["final_actions"]
    # the last point is taken after learn(), so after the last update (SB3 updates after the step's callback)
    assert [p["timesteps"] for p in a["curve"]] == [0, 1_024, 2_048] and a["env_steps"] == 2_048
    st = markov_stats(mdp, np.array(a["final_actions"]))
    assert a["final_value"] == pytest.approx(st.expected_return, abs=1e-12)
    assert a["final_success"] == pytest.approx(st.p_success, abs=1e-12)
    assert a["obs_dim"] == 7 * 7 * 3 + 9 + 7 + 4


def test_run_grid_resumes_from_cell_files(tmp_path):
    cfg = preset("tiny")
    calls = []
    first = run_grid(cfg, tmp_path, on_cell=lambda c, r, cached: calls.append((c.key, cached)))
    assert calls == [(c.key, False) for c in cells(cfg)]
    gone = cells(cfg)[1]
    kept = cell_path(tmp_path, cells(cfg)[0])
    mtime = kept.stat().st_mtime_ns
    cell_path(tmp_path, gone).unlink()
    calls.clear()
    second = run_grid(cfg, tmp_path, on_cell=lambda c, r, cached: calls.append((c.key, cached)))
    assert calls == [(c.key, c != gone) for c in cells(cfg)]
    assert kept.stat().st_mtime_ns == mtime
    assert [_without_wall(r) for r in second] == [_without_wall(r) for r in first]
    assert not list((tmp_path / "cells").glob(".*"))  # no temporary files left behind

    table = markdown_table(cfg, summarise(cfg, second))
    assert table.count("\n") == 1 + len(cfg.observations)
    assert "not reached" in table or "/1 |" in table

    with pytest.raises(ObservationStudyError, match="total_timesteps"):
        run_grid(preset("tiny", total_timesteps=4_096), tmp_path)
    cell_path(tmp_path, gone).write_text("{not json")
    with pytest.raises(ObservationStudyError, match="not a readable result"):
        run_grid(cfg, tmp_path)


def test_summary_counts_seeds_that_reached():
    cfg = preset("tiny", observations=("compact",), seeds=(0, 1, 2))
    base = {"setting": "SlipperyDistShift1-v0", "algo": "ppo", "obs": "compact", "train_seconds": 1.0}
    base["optimal_value"] = 1.0
    base["curve"] = [{"timesteps": 0, "exact_value": 0.0}, {"timesteps": 500, "exact_value": 1.0}]
    rows = [
        {
            **base,
            "steps_to_threshold": 1_000,
            "seconds_to_threshold": 1.0,
            "final_fraction": 1.0,
            "final_success": 1.0,
        },
        {
            **base,
            "steps_to_threshold": 3_000,
            "seconds_to_threshold": 3.0,
            "final_fraction": 0.9,
            "final_success": 0.9,
        },
        {
            **base,
            "steps_to_threshold": None,
            "seconds_to_threshold": None,
            "final_fraction": 0.2,
            "final_success": 0.2,
        },
    ]
    (s,) = summarise(cfg, rows)
    assert (s["seeds"], s["reached"]) == (3, 2)
    assert s["steps"][0] == pytest.approx(2_000)
    assert s["final_fraction"][0] == pytest.approx(0.7)
    line = markdown_table(cfg, [s]).splitlines()[2]
    assert "| 2/3 | 2.0 ± " in line and "0.700 ± " in line and "| 3/3: 0.5 ± 0.0 |" in line
    rows[1]["steps_to_threshold"] = rows[1]["seconds_to_threshold"] = None
    (one,) = summarise(cfg, rows)
    assert "| 1/3 | 1.0 (1 seed) | 1.0 (1 seed) |" in markdown_table(cfg, [one])


def test_script_prints_the_table(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "bench" / "study_observations.py"
    spec = importlib.util.spec_from_file_location("study_observations", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    png = tmp_path / "curves.png"
    mod.main(
        ["--preset", "tiny", "--out", str(tmp_path), "--set", 'observations=["compact"]', "--plot", str(png)]
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert out.startswith("| setting | algorithm | observation |")
    assert "| SlipperyDistShift1-v0 | PPO | compact |" in out
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["config"]["observations"] == ["compact"]


@pytest.mark.slow
def test_ppo_on_the_compact_view_reaches_the_optimum():
    """The sweep's PPO (lambda 0.95) reaches 99% on DistShift1 within 40k steps (README, Sweeps);
    the step the run reports is a curve point whose exact value is there, and none before it is."""
    cfg = preset("study", total_timesteps=40_000, eval_every=4_096)
    r = run_cell(cfg, Cell("SlipperyDistShift1-v0", "ppo", "compact", 0))
    steps = r["steps_to_threshold"]
    assert steps is not None and steps > 0
    opt = r["optimal_value"]
    before = [p["exact_value"] for p in r["curve"] if p["timesteps"] < steps]
    at = next(p for p in r["curve"] if p["timesteps"] == steps)
    assert at["exact_value"] >= 0.99 * opt and max(before) < 0.99 * opt


def test_observation_ceiling_against_brute_force():
    mdp = setting_mdp("family:3")
    q = mdp.q_values(0, mdp.optimal[0][1])
    for obs in ("compact", "egocentric", "full"):
        table = np.asarray(envs.observation_table(mdp, obs_config(obs)))
        c = observation_ceiling(mdp, table)
        groups: dict[bytes, list[int]] = {}
        for s in np.flatnonzero(~mdp.terminal):
            groups.setdefault(table[s].tobytes(), []).append(int(s))
        conflicted = 0
        for members in groups.values():
            sets = [set(np.flatnonzero(q[s] >= q[s].max() - 1e-9)) for s in members]
            if not set.intersection(*sets):
                conflicted += len(members)
        assert (c["states"], c["distinct"], c["conflicted"]) == (
            int((~mdp.terminal).sum()),
            len(groups),
            conflicted,
        )
        assert 0 <= c["lower_bound"] <= 1 + 1e-9
    # the full view identifies the state: nothing conflicts and the optimum is reached
    assert c["distinct"] == c["states"] and c["conflicted"] == 0
    assert c["lower_bound"] == pytest.approx(1.0, abs=1e-9)
    # the compact view cannot tell the layouts apart
    compact = observation_ceiling(mdp, np.asarray(envs.observation_table(mdp, obs_config("compact"))))
    assert compact["distinct"] < compact["states"] and compact["conflicted"] > 0
