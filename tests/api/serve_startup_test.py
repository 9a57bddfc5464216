#!/usr/bin/env python3
"""gyrocal serve claims jobs only once its API serves (docs/server.md "Startup").

Usage: serve_startup_test.py GYROCAL_BINARY
A long job runs, then the server stops: the job is handed back (queued, one attempt). A
server started on the same data directory whose API cannot bind (its port is held by another
socket) exits with the bind error without claiming the job: the store still holds it queued
after one attempt, with one claim in the audit log. Started properly, the server prints
`listening on` and only then claims and runs the job (a second attempt).
"""
import os
import re
import socket
import sqlite3
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab  # noqa: E402

binary = sys.argv[1]
TOKENS = {"operator": "startup-operator-token", "admin": "startup-admin-token"}


def job_state(lab, job):
    out = lab.client("operator", "jobs", "get", job)
    assert out.returncode == 0, out.stderr
    return out.stdout


def wait_running(lab, job):
    deadline = time.time() + 30
    while time.time() < deadline:
        text = job_state(lab, job)
        if "RUNNING" in text:
            return text
        time.sleep(0.1)
    raise AssertionError("job %s never ran: %s" % (job, job_state(lab, job)))


def stored(lab, job):
    """(state, attempts, claims) of the job, read from the store while no server runs."""
    db = sqlite3.connect("file:%s?mode=ro" % os.path.join(lab.data_dir, "gyrocal.db"), uri=True)
    try:
        state, attempts = db.execute("SELECT state, attempts FROM jobs WHERE id = ?",
                                     (int(job),)).fetchone()
        claims = db.execute("SELECT COUNT(*) FROM audit_log WHERE action = 'claim_job' AND "
                            "entity_type = 'job' AND entity_id = ?", (job,)).fetchone()[0]
        return state, attempts, claims
    finally:
        db.close()


with Lab(binary, tokens=TOKENS, prefix="gyrocal_startup_") as lab:
    dut = lab.make_dut("startup-fog", "S1")
    # 2 × 200 revolutions at 10 deg/s: 4 station hours, minutes at the lab's speed.
    out = lab.client("operator", "submit", "--dut", dut, "--type", "rate_scale_factor",
                     "--params", '{"rates_dps": [10], "min_revolutions": 200}')
    assert out.returncode == 0, (out.stdout, out.stderr)
    job = next(l.split()[1] for l in out.stdout.splitlines() if l.startswith("job_id:"))
    wait_running(lab, job)

    # SIGTERM: the running job is handed back, queued for the next start.
    lab.serve.terminate()
    lab.serve.wait(timeout=10)
    lab.procs.remove(lab.serve)
    assert stored(lab, job) == ("queued", 1, 1), stored(lab, job)

    config = os.path.join(lab.tmp, "server.toml")
    with open(config) as f:
        text = f.read()
    with socket.socket() as held:  # the new server's port, taken
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        with open(config, "w") as f:
            f.write(re.sub(r'address = "127\.0\.0\.1:\d+"', 'address = "127.0.0.1:%d"' % port,
                           text))
        failed = subprocess.run([binary, "serve", "--config", config], capture_output=True,
                                text=True, env=lab.env, timeout=60)
    assert failed.returncode != 0, (failed.stdout, failed.stderr)
    assert "listening on" not in failed.stdout, failed.stdout
    assert stored(lab, job) == ("queued", 1, 1), (stored(lab, job), failed.stderr)

    with open(config, "w") as f:
        f.write(text)
    lab._start_serve()
    assert "attempts: 2" in wait_running(lab, job), job_state(lab, job)
print("serve startup: ok")
