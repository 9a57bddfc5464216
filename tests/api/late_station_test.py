#!/usr/bin/env python3
"""A station whose table is down when gyrocal serve starts joins once its table answers.

Usage: late_station_test.py GYROCAL_BINARY
The simulated lab is stopped and the server restarted without it: submitting a job is
FAILED_PRECONDITION (no reachable station). Then the lab starts again: within the server's
probe period (5 s) the station is reachable, a job submitted then runs and completes.
"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab  # noqa: E402

binary = sys.argv[1]
TOKENS = {"operator": "late-operator-token", "admin": "late-admin-token"}


with Lab(binary, tokens=TOKENS, prefix="gyrocal_late_") as lab:
    dut = lab.make_dut("late-fog", "L1")
    params = '{"rates_dps": [100], "min_revolutions": 1}'

    lab.stop_sim()
    lab.restart_serve()
    assert "cannot read capabilities" in lab.log("serve"), lab.log("serve")
    out = lab.client("operator", "submit", "--dut", dut, "--type", "rate_scale_factor",
                     "--params", params)
    assert out.returncode == 2 and "FAILED_PRECONDITION" in out.stderr, (out.stdout, out.stderr)

    lab.start_sim()
    deadline = time.time() + 30  # the probe period is 5 s
    while "reachable at" not in lab.log("serve") and time.time() < deadline:
        time.sleep(0.2)
    assert "takes jobs now" in lab.log("serve"), lab.log("serve")
    out = lab.client("operator", "submit", "--dut", dut, "--type", "rate_scale_factor",
                     "--params", params)
    assert out.returncode == 0, (out.stdout, out.stderr)
    job = next(l.split()[1] for l in out.stdout.splitlines() if l.startswith("job_id:"))
    out = lab.client("operator", "watch", job)
    assert out.returncode == 0 and "COMPLETED" in out.stdout, (out.stdout, out.stderr)
print("late station: ok")
