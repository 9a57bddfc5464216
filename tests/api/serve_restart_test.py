#!/usr/bin/env python3
"""gyrocal serve restarts: one server per data directory, and config changes take effect.

Usage: serve_restart_test.py GYROCAL_BINARY
- A second server on the same data directory exits 2 naming the first server's pid; the
  first keeps serving.
- A restart with an unchanged config updates nothing; a station whose job types change in
  the config is updated in the store when the server restarts (audited as update_station),
  and the API shows the new job types.
- A damaged DATA_DIR/owner_id: the server exits naming the file; restored, it serves again.
"""
import json
import os
import signal
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab, Station  # noqa: E402

binary = sys.argv[1]
# Two job types, not in sorted order: the store lists them sorted, which must not read as a
# change.
station = Station(f"rs_{os.getpid()}", job_types=("rate_scale_factor", "allan_variance"))
with Lab(binary, stations=[station], prefix="gyrocal_restart_") as lab:
    config = os.path.join(lab.tmp, "server.toml")
    second = subprocess.run([binary, "serve", "--config", config], capture_output=True,
                            text=True, env=lab.env, timeout=30)
    assert second.returncode == 2, (second.returncode, second.stdout, second.stderr)
    assert "is in use by another gyrocal serve (pid %d)" % lab.serve.pid in second.stderr, \
        second.stderr
    assert lab.serve.poll() is None, "the first server must keep running"

    # An unchanged config changes nothing: the stored station matches it (job types are a set).
    lab.restart_serve()
    assert "updated from the server config" not in lab.log("serve"), lab.log("serve")
    assert "differs from the config" not in lab.log("serve"), lab.log("serve")

    with open(config) as f:
        text = f.read()
    assert 'job_types = ["rate_scale_factor", "allan_variance"]' in text, text
    with open(config, "w") as f:
        f.write(text.replace('job_types = ["rate_scale_factor", "allan_variance"]',
                             'job_types = ["rate_scale_factor"]'))
    lab.restart_serve()  # the lock went with the old process: the new server takes it
    assert "updated from the server config" in lab.log("serve"), lab.log("serve")
    env = dict(lab.env, GYROCAL_SERVER=lab.address, GYROCAL_TOKEN=lab.tokens["operator"])
    out = subprocess.run([binary, "stations", "get", lab.stations[0].id, "--json"],
                         capture_output=True, text=True, env=env, timeout=30)
    assert out.returncode == 0, out.stderr
    types = json.loads(out.stdout)["job_types"]
    assert types == ["rate_scale_factor"], types

    # A damaged DATA_DIR/owner_id stops the server with one clear line naming the file
    # (docs/server.md, "One owner per table"); a deleted one is made again.
    owner_file = os.path.join(lab.data_dir, "owner_id")
    with open(owner_file) as f:
        owner = f.read().strip()
    lab.serve.send_signal(signal.SIGTERM)
    lab.serve.wait(timeout=20)
    lab.procs.remove(lab.serve)
    with open(owner_file, "w") as f:
        f.write("not-an-id\n")
    damaged = subprocess.run([binary, "serve", "--config", config], capture_output=True,
                             text=True, env=lab.env, timeout=30)
    assert damaged.returncode != 0, (damaged.stdout, damaged.stderr)
    assert f"{owner_file}: not an owner id ('not-an-id')" in damaged.stderr, damaged.stderr
    with open(owner_file, "w") as f:
        f.write(owner + "\n")
    lab.start_serve()  # serves again under the same id, which it keeps
    with open(owner_file) as f:
        assert f.read().strip() == owner
print("serve restart: ok")
