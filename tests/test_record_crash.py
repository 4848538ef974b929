"""Crash safety: a recorder killed with SIGKILL leaves logs readable up to about the last second."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from gcs.record.controller_log import load_controller_log
from gcs.record.tlog import TlogScan, read_tlog_raw

# The child records as fast as a control loop would (faster, to make torn records likely) and
# stamps each record with the wall time at which it was handed to the writer.
CHILD = r"""
import sys, time
import numpy as np
from gcs.record.controller_log import ControllerLogWriter
from gcs.record.records import TickRecord
from gcs.record.tlog import TlogWriter
from pymavlink import mavutil

folder = sys.argv[1]
mav = mavutil.mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
tlog = TlogWriter(folder + "/mavlink.tlog")
ctl = ControllerLogWriter(folder + "/controller.log", ["a", "b", "c"])
z = np.zeros((3, 3))
k = 0
print("ready", flush=True)
while True:
    t = time.time()
    ctl.write_tick(TickRecord(t=t, positions=z + k, velocities=z, active=np.ones(3, bool),
                              leader=np.zeros(3), state=k % 5, action=k % 11, k_coh=1.0,
                              k_rep=2.0, commanded=z, sent=z, events=()))
    tlog.write(bytes(mav.statustext_encode(6, b"tick %d" % k).pack(mav)), t)
    k += 1
    time.sleep(0.001)
"""


def test_sigkill_leaves_logs_readable_to_the_last_second(tmp_path: Path) -> None:
    env = {**os.environ, "MAVLINK20": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(tmp_path)], stdout=subprocess.PIPE, env=env, text=True
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(1.6)
        t_kill = time.time()
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=10)
        if proc.stdout is not None:
            proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL

    ticks = load_controller_log(tmp_path / "controller.log").ticks
    assert len(ticks) > 100
    assert [int(r.positions[0, 0]) for r in ticks] == list(range(len(ticks)))
    print(f"ticks lost at kill: {t_kill - ticks[-1].t:.3f} s")
    assert ticks[-1].t >= t_kill - 1.0, f"lost {t_kill - ticks[-1].t:.2f} s of ticks"

    scan = TlogScan()
    recs = list(read_tlog_raw(tmp_path / "mavlink.tlog", scan))
    assert scan.bad_crc == 0 and scan.skipped_bytes == 0
    assert [r.msg.text for r in recs] == [f"tick {k}" for k in range(len(recs))]
    assert recs[-1].t >= t_kill - 1.0, f"lost {t_kill - recs[-1].t:.2f} s of packets"
