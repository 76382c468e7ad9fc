"""A scripted experiment is one launch file: a `replay:` entry drives fresh nodes from a recording
(the launcher starts `footfall replay`, which signals readiness like a node and exits 0)."""

from __future__ import annotations

import re
import signal
import socket
import subprocess

from recproc import bus_args, footfall

from footfall.bus.client import Bus
from footfall.recording import iter_messages


def _free_ports() -> tuple[int, int]:
    socks = [socket.socket() for _ in range(2)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return tuple(s.getsockname()[1] for s in socks)
    finally:
        for s in socks:
            s.close()


def test_launch_file_with_a_replay_entry(tmp_path, procs, broker):
    # A recording of the terrain node's profile for agent a0 (latched, sent at start).
    run = tmp_path / "inputs.mcap"
    rec = procs(footfall("record", "-o", str(run), "terrain/profile", *bus_args(broker)))
    rec.wait_ready()
    with Bus(pub_addr=broker[0], sub_addr=broker[1]) as bus:
        bus.subscribe("terrain/profile")
        bus.wait_ready(20.0)
        terrain = procs(footfall("run", "terrain", "--param=terrain=flat", "--param=agents=1",
                                 *bus_args(broker)))
        assert bus.recv_raw(30.0) is not None, "no profile from the terrain node"
    assert terrain.stop(signal.SIGTERM)[0] == 0
    assert rec.stop()[0] == 0
    assert [m.topic for m in iter_messages(run)] == ["terrain/profile"]

    pub, sub = _free_ports()
    launch = tmp_path / "experiment.yaml"
    launch.write_text(
        "description: recorded profile into fresh planner and gait\n"
        f"broker: {{pub: 'tcp://127.0.0.1:{pub}', sub: 'tcp://127.0.0.1:{sub}', start: true}}\n"
        "nodes:\n"
        "  - {name: footstep_planner, node: footstep_planner}\n"
        "  - {name: gait_generator, node: gait_generator, params: {rate: 0}}\n"
        f"  - name: replay\n    replay: {{file: '{run}', rate: 4.0, loop: false, topics: [terrain/profile]}}\n"
    )
    proc = subprocess.run(footfall("launch", str(launch), "--exit-when-done", "--timeout-s", "60",
                                   "--summary"), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    # the replay exits 0 by itself, or, when the walk is streamed before it has exited, the
    # launcher's orderly stop ends it with code 0 (a replay process exits 0 on SIGTERM)
    ended = re.search(r"replay (exited|stopped) \(code 0\)", out)
    assert ended, out[-3000:]
    # the replay starts only once the nodes are subscribed (stream topics are not cached)
    assert out.index("2 nodes ready; starting 1 replay(s): replay") < ended.start()
    assert "agent a0: complete" in out
