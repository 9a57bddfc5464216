#!/usr/bin/env python3
"""One gyrocal serve per data directory: a second one on the same directory refuses to start.

Usage: serve_lock_test.py GYROCAL_BINARY
The second server exits 2 naming the directory and the first server's pid; the first keeps
serving; after it stops, a new server starts on the directory again.
"""
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab  # noqa: E402

binary = sys.argv[1]
with Lab(binary, prefix="gyrocal_lock_") as lab:
    config = os.path.join(lab.tmp, "server.toml")
    second = subprocess.run([binary, "serve", "--config", config], capture_output=True,
                            text=True, env=lab.env, timeout=30)
    assert second.returncode == 2, (second.returncode, second.stdout, second.stderr)
    assert "is in use by another gyrocal serve (pid %d)" % lab.serve.pid in second.stderr, \
        second.stderr
    assert lab.serve.poll() is None, "the first server must keep running"
    lab.restart_serve()  # the lock goes with the process: a new server takes it
    assert lab.serve.poll() is None
print("serve lock: ok")
