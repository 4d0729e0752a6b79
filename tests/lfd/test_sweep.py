"""``lfd sweep``: the same table inline and on Ray, resumption after a kill, a failing cell, a
malformed spec, and a Ray cluster of two local nodes."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lfd.cli import app
from lfd.experiments.sweep import SweepSpecError, load_spec, parse_spec, run_sweep

# Ray tests share one worker: two local clusters at once would fight over the two cores.
pytestmark = pytest.mark.xdist_group("ray")
runner = CliRunner()
TINY = """
name: tiny
seeds: 2
envs: [SlipperyDistShift1-v0]
eval_envs: [SlipperyDistShift3-v0]
methods:
  - {method: rl-expert, grid: {algo: [a2c]}, settings: {total_timesteps: 1024, n_envs: 4, curve_every: 512}}
  - {method: bc, settings: {n_epochs: 2}}
demos: {n: 5}
"""


def numbers(rows):
    """The rows without what differs between runs (wall times)."""
    return sorted(
        (r["cell"], r["eval_env"], r["metric"], r["value"])
        for r in rows
        if "seconds" not in r["metric"] and r["metric"] != "wall_time_s"
    )


def spec_file(tmp_path, text=TINY, name="tiny.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_malformed_spec_names_the_file_and_the_key(tmp_path):
    cases = {
        "seeds: -1\nenvs: [SlipperyDistShift1-v0]\nmethods: [bc]\n": "seeds",
        "envs: [NoSuchEnv-v0]\nmethods: [bc]\n": "envs[0]",
        "envs: [SlipperyDistShift1-v0]\nmethods: [{method: nope}]\n": "methods[0].method",
        "envs: [SlipperyDistShift1-v0]\nmethods: [{method: bc, grid: {n_epoch: [1]}}]\n": "methods[0].grid.n_epoch",
        "envs: [SlipperyDistShift1-v0]\nmethods: [{method: bc, grid: {n_epochs: [0]}}]\n": "methods[0].grid",
        "envs: [SlipperyDistShift1-v0]\nmethods: [bc]\ncolour: red\n": "colour",
        # a top-level setting that one method refuses (edsm has no eps): named as the top level's
        "envs: [SlipperyDistShift1-v0]\nsettings: {eps: 0.1}\nmethods: [synthesis-reach, synthesis-reach-edsm]\n": (
            "settings: synthesis-reach-edsm (methods[1]) refuses the top-level settings"
        ),
        "envs: [SlipperyDistShift1-v0]\nsettings: {eps: 0.1}\nmethods: [{method: synthesis-reach, grid: {eps: [3]}}]\n": (
            "methods[0].grid: eps must be"
        ),
        "envs: [SlipperyDistShift1-v0\n": "not valid YAML",
        "seeds: [-1]\nenvs: [SlipperyDistShift1-v0]\nmethods: [bc]\n": "seeds: seeds are at least 0",
        "seeds: 1\nseeds: 3\nenvs: [SlipperyDistShift1-v0]\nmethods: [bc]\n": "(line 2): the key 'seeds' is given twice",
        "seeds: [0, 0]\nenvs: [SlipperyDistShift1-v0]\nmethods: [bc]\n": "seeds: 0 is listed twice",
        "envs: [SlipperyDistShift1-v0, SlipperyDistShift1-v0]\nmethods: [bc]\n": "envs: 'SlipperyDistShift1-v0' is listed twice",
        # a string where a list belongs is not read letter by letter
        "envs: [SlipperyDistShift1-v0]\neval_envs: SlipperyDistShift2-v0\nmethods: [bc]\n": "eval_envs: a list",
        "envs: [SlipperyDistShift1-v0]\nmethods: [bc]\ndemos: {n: 3, foo: 1}\n": "demos.foo: unknown key",
        "envs: [SlipperyDistShift1-v0]\nsettings: {nosuch: 1}\nmethods: [bc]\n": "settings.nosuch: no method",
        "envs: [SlipperyDistShift1-v0]\neval_envs: ''\nmethods: [bc]\n": "eval_envs: a list",
    }
    for i, (text, key) in enumerate(cases.items()):
        p = spec_file(tmp_path, text, f"s{i}.yaml")
        with pytest.raises(SweepSpecError) as e:
            load_spec(p)
        assert str(e.value).startswith(f"{p}: ") and key in str(e.value), (text, str(e.value))
        r = runner.invoke(app, ["sweep", str(p), "--workers", "1", "--out", str(tmp_path / f"o{i}")])
        assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1 and key in r.stderr, r.output


def free_port() -> int:
    """A TCP port of 127.0.0.1 where nothing listens (bound, read, closed)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_tells_why_nothing_answers_at_an_address():
    import socket

    from lfd.experiments.executor import unreachable

    port = free_port()
    for address in (f"127.0.0.1:{port}", f"ray://127.0.0.1:{port}"):
        assert "connection refused" in unreachable(address)
    assert f"`ray start --head --port {port}`" in unreachable(f"127.0.0.1:{port}")
    assert f"--ray-client-server-port {port}" in unreachable(f"ray://127.0.0.1:{port}")
    assert unreachable("nosuchhost.invalid:6379") == "unknown host 'nosuchhost.invalid'"
    with socket.socket() as s:  # something listens: Ray's own connection decides the rest
        s.bind(("127.0.0.1", 0))
        s.listen()
        assert unreachable(f"127.0.0.1:{s.getsockname()[1]}") is None
        assert unreachable(f"ray://127.0.0.1:{s.getsockname()[1]}") is None
    for address in ("auto", "local", "127.0.0.1", "host:port"):  # no port: Ray's lookup
        assert unreachable(address) is None
    # A Ray Client address without a port: gRPC tried port 443 for 30 s before Ray's timeout.
    for address in ("ray://127.0.0.1", "ray://host:port", "ray://"):
        assert "needs its port: ray://HOST:PORT" in unreachable(address)


def test_an_address_where_nothing_listens_is_one_error_line_not_ray_s_retries(tmp_path):
    """ray.init retries a dead address for more than 10 minutes in silence; the sweep and the comparison
    check it first (a TCP connection) and stop with one line naming the address, before they
    write anything; so does the library's Ray backend."""
    from lfd.experiments.executor import RayStartError, ray_init

    port = free_port()
    p = spec_file(tmp_path)
    for args in (["sweep", str(p)], ["compare", "--tiny"]):
        r = runner.invoke(app, [*args, "--address", f"127.0.0.1:{port}", "--out", str(tmp_path / args[0])])
        assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1, r.output
        assert f"--address 127.0.0.1:{port}: nothing listens on port {port}" in r.stderr, r.stderr
        assert not (tmp_path / args[0]).exists()
    with pytest.raises(RayStartError, match=f"the cluster at 127.0.0.1:{port}: nothing listens"):
        ray_init(1, f"127.0.0.1:{port}")


def test_a_cell_whose_rows_file_is_not_its_own_runs_again(tmp_path):
    """A cell's rows.json of junk, ``[]`` or another cell's rows: a traceback, a cell missing
    from results.csv, or its rows twice, all with exit 0; now the cell runs again."""
    spec = load_spec(spec_file(tmp_path))
    first = run_sweep(spec, tmp_path / "out", workers=1)
    cells = sorted((tmp_path / "out" / "cells").glob("*/rows.json"))
    cells[0].write_text("{junk")
    cells[1].write_text("[]")
    cells[2].write_text(cells[3].read_text())
    # a cell's recorded demonstrations, junk: recorded again (they were a failed cell, exit 1)
    meta = next(iter((tmp_path / "out" / "cells").glob("*/demos/meta.json")))
    meta.write_text("{junk")
    (meta.parent.parent / "rows.json").unlink()
    again = run_sweep(spec, tmp_path / "out", workers=1)
    assert (
        again.cached == (0 if meta.parent.parent == cells[3].parent else 1)
        and not again.failures
        and numbers(again.rows) == numbers(first.rows)
    )
    curve = next(iter((tmp_path / "out" / "cells").glob("*/run/learning_curve.json")))
    curve.write_text("{junk")  # left out of the plot, with a warning (it was a traceback)
    r = runner.invoke(app, ["sweep", "report", str(tmp_path / "out")])
    assert r.exit_code == 0 and "Traceback" not in r.output, r.output


def test_yaml_merge_keys_may_be_overridden_and_are_not_keys_given_twice(tmp_path):
    text = (
        "envs: [SlipperyDistShift1-v0]\nmethods:\n  - {method: bc, settings: &s {n_epochs: 3}}\n"
        "  - {method: bc, settings: {<<: *s, n_epochs: 4}}\n"
    )
    spec = load_spec(spec_file(tmp_path, text, "merge.yaml"))
    assert [dict(c.settings)["n_epochs"] for c in spec.cells] == [3, 4]


def test_a_second_run_redoes_nothing(tmp_path):
    spec = load_spec(spec_file(tmp_path))
    first = run_sweep(spec, tmp_path / "out", workers=1)
    assert first.cells == 4 and first.cached == 0 and not first.failures
    second = run_sweep(spec, tmp_path / "out", workers=1)
    assert second.cached == 4 and numbers(second.rows) == numbers(first.rows)
    assert (tmp_path / "out" / "results.parquet").exists() and (tmp_path / "out" / "results.csv").exists()
    r = runner.invoke(app, ["sweep", "report", str(tmp_path / "out"), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert "| rl-expert |" in info["markdown"] and "| bc |" in info["markdown"]
    # the curves: one PNG for the one training env, from the cells that log a learning curve
    assert [Path(p).name for p in info["plots"]] == ["curves_SlipperyDistShift1-v0.png"]
    assert Path(info["plots"][0]).read_bytes()[:4] == b"\x89PNG"
    # bad input to the report: one error line each, and nothing of the user's replaced
    r = runner.invoke(app, ["sweep", "report", str(tmp_path / "out"), "--metric", "nosuch"])
    assert r.exit_code == 2 and "no metric 'nosuch' in this sweep (it has exact_value" in r.stderr, r.output
    (tmp_path / "out" / "report.md").write_text("my notes\n")
    r = runner.invoke(app, ["sweep", "report", str(tmp_path / "out")])
    assert r.exit_code == 2 and "report.md: exists and is not a sweep report" in r.stderr, r.output
    assert (tmp_path / "out" / "report.md").read_text() == "my notes\n"
    (tmp_path / "out" / "report.md").unlink()
    (tmp_path / "out" / "results.parquet").write_text("junk\n")
    r = runner.invoke(app, ["sweep", "report", str(tmp_path / "out")])
    assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1, r.output
    assert "results.parquet: not a readable results table" in r.stderr, r.stderr


@dataclass(frozen=True)
class BoomConfig:
    pass


def test_a_failing_cell_is_reported_and_the_others_finish(tmp_path):
    from lfd.learners import Learner, register

    class Boom(Learner):
        Config = BoomConfig
        uses_demos = False

        def fit(self, *a, **k):
            raise RuntimeError("this cell always fails")

    register("boom", Boom)
    text = TINY.replace("methods:\n", "methods:\n  - {method: boom}\n")
    res = run_sweep(parse_spec(__import__("yaml").safe_load(text), "tiny"), tmp_path / "out", workers=1)
    assert len(res.failures) == 2 and all("this cell always fails" in f["error"] for f in res.failures)
    assert {r["method"] for r in res.rows} == {"rl-expert", "bc"}
    assert json.loads((tmp_path / "out" / "failures.json").read_text())[0]["method"] == "boom"


@pytest.mark.slow
def test_local_ray_gives_the_same_table_as_no_ray(tmp_path):
    spec = load_spec(spec_file(tmp_path))
    inline = run_sweep(spec, tmp_path / "inline", workers=1)
    ray = run_sweep(spec, tmp_path / "ray", workers=2)
    assert not ray.failures and numbers(ray.rows) == numbers(inline.rows)


@pytest.mark.slow
def test_a_killed_sweep_resumes_without_redoing_its_cells(tmp_path):
    text = TINY.replace("seeds: 2", "seeds: 4")
    p = spec_file(tmp_path, text)
    out = tmp_path / "out"
    lfd = str(Path(sys.executable).with_name("lfd"))
    proc = subprocess.Popen(
        [lfd, "sweep", str(p), "--workers", "1", "--out", str(out)], stderr=subprocess.DEVNULL
    )
    t0 = time.time()
    while len(list((out / "cells").glob("*/rows.json"))) < 2 and time.time() - t0 < 120:
        time.sleep(0.2)
    proc.kill()
    proc.wait()
    done = {q.parent.name: q.stat().st_mtime_ns for q in (out / "cells").glob("*/rows.json")}
    assert 2 <= len(done) < 8
    r = subprocess.run(
        [lfd, "sweep", str(p), "--workers", "1", "--out", str(out), "--json"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["cached"] == len(done) and info["failed"] == 0 and info["cells"] == 8
    for key, mtime in done.items():
        assert (out / "cells" / key / "rows.json").stat().st_mtime_ns == mtime  # not redone


@pytest.mark.slow
@pytest.mark.skipif(
    shutil.which("ray") is None and not Path(sys.executable).with_name("ray").exists(), reason="no ray CLI"
)
def test_a_cluster_of_a_head_and_a_worker_node(tmp_path):
    """`ray start --head`, a second node joining it, and `lfd sweep SPEC --address`: the README's
    cluster instructions, on this machine with two local processes."""
    ray = str(Path(sys.executable).with_name("ray"))
    env = dict(os.environ, RAY_AUTH_MODE="disabled")
    port = "6391"
    # Each node runs in the foreground (--block) in a session of its own, so that the test stops
    # exactly the processes it started (`ray stop` would stop every Ray on the machine, including
    # another test's or the user's).
    nodes = []

    def node(*args):
        nodes.append(
            subprocess.Popen(
                [ray, "start", "--block", *args],
                env=env,
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )

    try:
        node("--head", f"--port={port}", "--num-cpus=1", "--include-dashboard=false")
        wait_for_nodes(ray, port, 1, env)
        node(f"--address=127.0.0.1:{port}", "--num-cpus=1")
        wait_for_nodes(ray, port, 2, env)
        lfd = str(Path(sys.executable).with_name("lfd"))
        p = spec_file(tmp_path)
        r = subprocess.run([lfd, "sweep", str(p), "--address", f"127.0.0.1:{port}", "--out", str(tmp_path / "out"), "--json"],
                           capture_output=True, text=True, env=env)  # fmt: skip
        assert r.returncode == 0, r.stderr
        info = json.loads(r.stdout)
        assert info["cells"] == 4 and info["failed"] == 0
        inline = run_sweep(load_spec(p), tmp_path / "inline", workers=1)
        rows = [json.loads(q.read_text()) for q in sorted((tmp_path / "out" / "cells").glob("*/rows.json"))]
        assert numbers([r for rr in rows for r in rr]) == numbers(inline.rows)
    finally:
        for n in reversed(nodes):
            stop_session(n)


def wait_for_nodes(ray: str, port: str, n: int, env: dict, timeout: float = 60.0) -> None:
    """Wait until the cluster at ``port`` has ``n`` alive nodes (``ray status`` lists them)."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        r = subprocess.run(
            [ray, "status", f"--address=127.0.0.1:{port}"], env=env, capture_output=True, text=True
        )
        if r.returncode == 0 and r.stdout.count("node_") >= n:
            return
        time.sleep(1.0)
    raise AssertionError(f"the Ray cluster did not reach {n} node(s) in {timeout:.0f} s")


def stop_session(proc: subprocess.Popen) -> None:
    """SIGTERM to the node's whole session (its raylet, GCS and workers), SIGKILL if it lingers."""
    import signal

    for sig, wait in ((signal.SIGTERM, 20), (signal.SIGKILL, 10)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


@pytest.mark.slow
def test_sigterm_stops_a_ray_sweep_quietly_and_its_local_cluster(tmp_path):
    """ray.init installs its own SIGTERM handler (a C++ stack trace, exit 1, the cluster left to
    die alone); the sweep puts the CLI's back: one "interrupted" line, 130, and Ray shut down."""
    import psutil

    p = spec_file(tmp_path, TINY.replace("total_timesteps: 1024", "total_timesteps: 1000000"))
    out = tmp_path / "out"
    lfd = str(Path(sys.executable).with_name("lfd"))
    t0 = time.time()
    proc = subprocess.Popen(
        [lfd, "sweep", str(p), "--workers", "2", "--out", str(out)], stderr=subprocess.PIPE, text=True
    )
    try:
        while not list((out / "cells").glob("*/run/run.json")):  # a cell runs on a Ray worker
            assert time.time() - t0 < 120 and proc.poll() is None, "no cell started"
            time.sleep(0.2)
        ours = [c for c in psutil.Process(proc.pid).children(recursive=True)]
        assert any("raylet" in " ".join(c.cmdline()) for c in ours), "no local Ray cluster"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        line = f"interrupted: the same command again continues from {out}"
        assert proc.returncode == 130 and err.strip() == line, err
        _, alive = psutil.wait_procs(ours, timeout=30)
        assert not alive, [c.cmdline()[:2] for c in alive]
    finally:
        if proc.poll() is None:
            proc.kill()
