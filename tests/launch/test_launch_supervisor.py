"""The launcher with real child processes: readiness, stop order, grace kill, required, respawn.

The processes are tests/launch/fixtures/proc.py (an exec node that writes ``ready`` to
FOOTFALL_READY_FD and logs every event to a file); no broker is started (``start: false``).
"""

import os
import pathlib
import re
import sys

import pytest

from footfall.launch.testing import LaunchRun

pytestmark = pytest.mark.integration

PROC = pathlib.Path(__file__).resolve().parent / "fixtures" / "proc.py"


def launch_file(tmp_path, entries: str, extra: str = "") -> pathlib.Path:
    path = tmp_path / "t.yaml"
    path.write_text(f"broker: {{start: false}}\n{extra}nodes:\n{entries}")
    return path


def node(name: str, log: pathlib.Path, *flags: str, **keys) -> str:
    cmd = ", ".join(f'"{c}"' for c in (sys.executable, str(PROC), name, str(log), *flags))
    lines = [f"  - name: {name}", f"    exec: [{cmd}]", f"    ready: {keys.pop('ready', 'fd')}"]
    lines += [f"    {k}: {v}" for k, v in keys.items()]
    return "\n".join(lines) + "\n"


def events(log: pathlib.Path) -> list[str]:
    return [" ".join(line.split()[:2]) for line in log.read_text().splitlines()]


def test_ready_prefixes_and_sigterm_stops_in_reverse_order(tmp_path):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("a", log) + node("b", log) + node("c", log, env="{PROC_ENV: seen}"))
    with LaunchRun(f, "--colour", "always") as run:
        run.wait_for(r"3 processes ready: a, b, c")
        run.terminate()
        assert run.wait() == 0
        out = run.output()
    assert "stopping: received SIGTERM" in out
    assert re.search(r"\x1b\[\d+m\[c\]\x1b\[0m warning from c", out)
    ev = events(log)
    assert [e for e in ev if e.endswith("term")] == ["c term", "b term", "a term"]
    assert "env=seen" in log.read_text().splitlines()[[e for e in ev].index("c start")]


def test_a_node_that_ignores_sigterm_is_killed_after_its_grace(tmp_path):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("stubborn", log, "--ignore-term", grace_s=0.3) + node("polite", log))
    with LaunchRun(f) as run:
        run.wait_for(r"processes ready")
        run.terminate()
        assert run.wait() == 0
        assert "stubborn ignored SIGTERM for 0.3 s: killing it" in run.output()
    assert events(log)[-2:] == ["polite term", "stubborn ignored-term"]


@pytest.mark.parametrize("code, expected", [(0, 0), (4, 1)])
def test_a_required_node_exiting_stops_everything(tmp_path, code, expected):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("other", log) + node("boss", log, "--exit", str(code), required="true"))
    with LaunchRun(f) as run:
        assert run.wait() == expected
        out = run.output()
    assert f"stopping: required boss exited (code {code})" in out
    assert re.search(r"\[launch\] other stopped", out)


def test_respawn_with_backoff_until_it_stays_up(tmp_path):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("flaky", log, "--crash-first", "3", respawn="true",
                                   respawn_delay_s=0.05, respawn_backoff=3.0, respawn_max_delay_s=0.5))
    with LaunchRun(f) as run:
        run.wait_for(r"respawning in 0\.05 s")
        run.wait_for(r"respawning in 0\.15 s")
        run.wait_for(r"respawning in 0\.45 s")
        run.wait_for(r"respawning flaky \(restart 3\)")
        run.wait_for(r"\[flaky\] hello from flaky", timeout_s=10)
        # the fourth start stays up: wait until it wrote its start line, then stop
        run.terminate()
        assert run.wait() == 0
    starts = [float(line.split()[2]) for line in log.read_text().splitlines() if " start " in line]
    assert len(starts) == 4
    gaps = [b - a for a, b in zip(starts, starts[1:])]
    # each gap is at least the backoff delay (a lower bound: never a wall-clock upper bound)
    assert gaps[0] >= 0.05 and gaps[1] >= 0.15 and gaps[2] >= 0.45


def test_a_node_that_dies_before_ready_fails_the_launch(tmp_path):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("ok", log) + node("dead", log, "--no-ready", "--exit", "5"))
    with LaunchRun(f) as run:
        assert run.wait() == 1
        out = run.output()
    assert "dead exited with code 5 before it was ready" in out
    assert re.search(r"\[launch\] ok stopped", out)


def test_ready_timeout_fails_the_launch(tmp_path):
    log = tmp_path / "log"
    # 2 s: long enough for the interpreter to start and take SIGTERM on a loaded machine
    f = launch_file(tmp_path, node("mute", log, "--no-ready", ready_timeout_s=2.0))
    with LaunchRun(f) as run:
        assert run.wait() == 1
        assert "mute was not ready within 2 s" in run.output()
    assert events(log)[-1] == "mute term"


def test_a_program_that_does_not_exist_fails_cleanly(tmp_path):
    f = tmp_path / "t.yaml"
    f.write_text("broker: {start: false}\nnodes:\n  - {name: x, exec: [/nonexistent/prog]}\n")
    with LaunchRun(f) as run:
        assert run.wait() == 1
        out = run.output()
    assert "x: cannot start '/nonexistent/prog'" in out and "Traceback" not in out


def test_bad_launch_file_starts_nothing_and_names_the_line(tmp_path):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("a", log) + node("b", log, respawm="true"))
    with LaunchRun(f) as run:
        assert run.wait() == 2
        out = run.output()
    assert f"{f}:9: nodes[1].respawm: unknown key (did you mean 'respawn'?)" in out
    assert not log.exists()


def test_started_mode_and_every_process_exiting_ends_the_launch(tmp_path):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("one", log, "--exit", "0", ready="started")
                    + node("two", log, "--exit", "0", ready="started"))
    with LaunchRun(f) as run:
        assert run.wait() == 0
        assert "stopping: every process has exited" in run.output()


def test_ctrl_c_stops_everything_with_exit_0(tmp_path):
    import signal
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("a", log) + node("b", log))
    with LaunchRun(f) as run:
        run.wait_for(r"2 processes ready")
        run.proc.send_signal(signal.SIGINT)
        assert run.wait() == 0
        out = run.output()
    assert "stopping: received SIGINT" in out
    assert out.index("[launch] b stopped") < out.index("[launch] a stopped")


def test_check_prints_the_wiring_and_starts_nothing(tmp_path):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("a", log))
    with LaunchRun(f, "--check") as run:
        assert run.wait() == 0
        out = run.output()
    assert "ok, 1 processes" in out and not log.exists()


def test_children_do_not_outlive_a_launcher_killed_with_sigkill(tmp_path):
    import os
    import select
    import signal
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("orphan", log))
    with LaunchRun(f) as run:
        run.wait_for(r"1 processes ready")
        pid = int(log.read_text().split("pid=")[1].split()[0])
        pidfd = os.pidfd_open(pid)
        try:
            os.kill(run.proc.pid, signal.SIGKILL)
            assert run.wait() == -signal.SIGKILL
            # the kernel sends the child SIGTERM when its parent dies (PR_SET_PDEATHSIG)
            readable, _, _ = select.select([pidfd], [], [], 10.0)
        finally:
            os.close(pidfd)
    assert readable, "the child outlived the launcher"
    assert "orphan term" in log.read_text()


def test_nice_lowers_a_process_priority_and_only_its_own(tmp_path):
    log = tmp_path / "log"
    f = launch_file(tmp_path, node("viewer", log, nice=10) + node("pipeline", log))
    base = os.getpriority(os.PRIO_PROCESS, 0)
    with LaunchRun(f) as run:
        run.wait_for(r"2 processes ready")
        pids = {line.split()[0]: int(line.split("pid=")[1]) for line in log.read_text().splitlines()
                if " start " in line}
        got = {name: os.getpriority(os.PRIO_PROCESS, pid) for name, pid in pids.items()}
        run.terminate()
        assert run.wait() == 0
    assert got == {"viewer": min(19, base + 10), "pipeline": base}
