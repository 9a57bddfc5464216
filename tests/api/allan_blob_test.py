#!/usr/bin/env python3
"""The server's Allan result is `gyrocal analyze allan` of the record it stored.

Usage: allan_blob_test.py GYROCAL_BINARY
`gyrocal sim` + `gyrocal serve` (tests/api/lab_fixture.py) run an allan_variance job of five
station minutes on a 1 kHz rate table carrying a 6-channel IMU. The record streams to its
blob as it arrives and the server analyses the mapped blob file (docs/architecture.md §3);
`gyrocal analyze allan` then reads that same file from the data directory
(DATA/blobs/ab/cd/HASH, no --rate: the blob's own) and must give the same numbers bit for
bit — both print JSON numbers in their shortest round-trip form, so equal doubles are equal
text. Finally no temporary of a streamed blob is left and `gyrocal verify` passes.
"""
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab, Station  # noqa: E402

binary = sys.argv[1]
TOKENS = {"operator": "blob-operator-token", "qa": "blob-qa-token", "admin": "blob-admin-token"}
failures = []


def check(cond, what, out=None):
    if not cond:
        failures.append(what)
        print("FAILED:", what, file=sys.stderr)
        if out is not None:
            print(f"  exit {out.returncode}\n  stdout: {out.stdout[-2000:]}\n"
                  f"  stderr: {out.stderr[-2000:]}", file=sys.stderr)
    return cond


def ok(lab, role, *args):
    out = lab.client(role, *args)
    if not check(out.returncode == 0, f"exit 0 from {' '.join(args)}", out):
        raise SystemExit(1)
    return out


def comparable(analysis):
    """The numbers of an Allan result: without where they came from (the CLI's `input` and
    `software`) and the server's note on decimation (factor 1 here)."""
    return {k: v for k, v in analysis.items() if k not in ("input", "software", "decimation")}


def main():
    station = Station(f"blob_{os.getpid()}", job_types=("allan_variance",),
                      certificate="BLOB-CERT-1", sample_rate_hz=1000, block_samples=100,
                      dut_model="imu")
    with Lab(binary, stations=[station], tokens=TOKENS, speed=100,
             prefix="gyrocal_blob_") as lab:
        ok(lab, "admin", "models", "create", "--model-id", "blob-imu", "--kind", "imu",
           *sum((["--channel", f"{c}:deg/s"] for c in ("gx", "gy", "gz")), []))
        out = ok(lab, "operator", "duts", "create", "--model", "blob-imu", "--serial", "IMU-1")
        dut = next(l.split()[1] for l in out.stdout.splitlines() if l.startswith("dut_id:"))
        out = ok(lab, "operator", "submit", "--dut", dut, "--type", "allan_variance",
                 "--params", '{"duration_s": 300, "channel": "gz"}', "--json")
        job = json.loads(out.stdout)["job_id"]
        env = dict(lab.env, GYROCAL_SERVER=lab.address, GYROCAL_TOKEN=TOKENS["operator"])
        out = subprocess.run([binary, "watch", job], capture_output=True, text=True, env=env,
                             timeout=180)
        check(out.returncode == 0 and "COMPLETED" in out.stdout, "the Allan job completes", out)
        result = json.loads(ok(lab, "qa", "result", "--job", job, "--json").stdout)
        server = json.loads(result["analysis_json"])
        hashes = result["raw_data_sha256"]
        check(len(hashes) == 1, f"one raw data blob (got {hashes})")
        h = hashes[0]
        blob = os.path.join(lab.data_dir, "blobs", h[:2], h[2:4], h)
        check(os.path.getsize(blob) > 300 * 1000 * 8, "the blob holds the 300 000 samples")
        out = subprocess.run([binary, "analyze", "allan", "--input", blob, "--json"],
                             capture_output=True, text=True, env=env, timeout=60)
        check(out.returncode == 0, "analyze allan reads the stored blob", out)
        cli = json.loads(out.stdout)
        check(cli["input"] == {"path": blob, "column": "dut.gz"}, "the blob's one channel", out)
        check(server["n_samples"] == 300 * 1000 and cli["n_samples"] == 300 * 1000,
              "300 s at 1 kHz")
        check(server.get("decimation", {}).get("factor") == 1, "no decimation")
        a, b = comparable(server), comparable(cli)
        if not check(a == b, "the server's result is analyze allan's, bit for bit"):
            for k in sorted(set(a) | set(b)):
                if a.get(k) != b.get(k):
                    print(f"  {k}: server {a.get(k)!r}\n  {' ' * len(k)}  cli    {b.get(k)!r}",
                          file=sys.stderr)
        check(len(server["adev"]) > 10 and server["noise"]["angle_random_walk"]["resolved"],
              "a real curve (the comparison is not vacuous)")
        incoming = os.path.join(lab.data_dir, "blobs", "incoming")
        left = os.listdir(incoming) if os.path.isdir(incoming) else []
        check(left == [], f"no streamed blob's temporary is left (got {left})")
        out = subprocess.run([binary, "verify", "--data-dir", lab.data_dir], capture_output=True,
                             text=True, env={k: v for k, v in env.items()
                                             if k != "GYROCAL_SERVER"}, timeout=60)
        check(out.returncode == 0, "gyrocal verify passes", out)
    if failures:
        print(f"{len(failures)} check(s) failed", file=sys.stderr)
        return 1
    print("allan_blob_test: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
