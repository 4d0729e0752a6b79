"""The local pool's interrupts: Ctrl-C (SIGINT to the whole process group) and SIGTERM to the
parent stop the run at once, with no traceback from the workers (lfd.experiments.executor)."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

SCRIPT = textwrap.dedent(
    """
    import signal, sys, time
    from pathlib import Path
    from lfd.experiments.executor import execute

    def terminate(signum, frame):  # as lfd.cli.main does
        raise KeyboardInterrupt

    def cell(c, report):
        Path(sys.argv[1], f"started-{c}").write_text("")
        time.sleep(120)
        return c

    signal.signal(signal.SIGTERM, terminate)
    try:
        execute([0, 1], cell, workers=2)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    """
)


@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_an_interrupt_stops_the_workers_at_once_and_quietly(tmp_path, how):
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(tmp_path)],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal gives it
        # Ctrl-C as a terminal delivers it, even where this test runs in a background job (which
        # ignores SIGINT, and its children with it)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        t0 = time.time()
        while len(list(tmp_path.glob("started-*"))) < 2:
            assert time.time() - t0 < 60 and proc.poll() is None, "the cells did not start"
            time.sleep(0.1)
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)  # what the terminal sends: every process of the group
        else:
            proc.send_signal(signal.SIGTERM)  # kill PID: the parent only
        t1 = time.time()
        _, err = proc.communicate(timeout=30)
        assert time.time() - t1 < 30  # not the cells' 120 s
        assert proc.returncode == 130 and err.strip() == "interrupted", err
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        else:
            try:  # no worker is left behind
                os.killpg(proc.pid, 0)
                time.sleep(1)
                os.killpg(proc.pid, 0)
                leftover = True
            except ProcessLookupError:
                leftover = False
            assert not leftover, "a worker outlived the interrupted run"
