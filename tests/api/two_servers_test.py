#!/usr/bin/env python3
"""Two gyrocal servers configured with the same station: one owner per table.

Usage: two_servers_test.py GYROCAL_BINARY
One simulated rate table; server A (tests/api/lab_fixture.py) and server B, with separate
data directories and the same [[station]]. A holds the table's owner lease
(docs/modbus-register-map.md §9) under the id in its DATA_DIR/owner_id. Checked:
  - B's log and B's `stations get` name A's owner id; B's job for the station stays QUEUED
    with a message naming it, while A runs a job of its own to completion on the table;
  - all that time the table's owner register (input 232) reads A's id: B never claims the
    table, and never claims its job (no attempt, no station);
  - A stopped (SIGTERM releases the lease): B takes the table (owner register = B's id), its
    job completes at its first attempt, and the table ends at rest (mode 0) under B: B's
    final stop was executed, not skipped.
"""
import json
import os
import signal
import struct
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab, Station  # noqa: E402
from pymodbus.client import ModbusTcpClient  # noqa: E402

binary = sys.argv[1]
TOKENS = {"operator": "two-operator-token", "admin": "two-admin-token"}
MODE_REGISTER = 200   # input: the table's mode (0 idle)
OWNER_REGISTER = 232  # input: u64 owner id of the live lease (0: nobody)
PARAMS = '{"rates_dps": [90], "min_revolutions": 1}'


def owner_and_mode(port):
    c = ModbusTcpClient("127.0.0.1", port=port)
    assert c.connect(), "cannot connect to the table"
    try:
        mode = c.read_input_registers(MODE_REGISTER, count=1).registers[0]
        r = c.read_input_registers(OWNER_REGISTER, count=4).registers
        return struct.unpack(">Q", struct.pack(">4H", *r))[0], mode
    finally:
        c.close()


def owner_id_of(data_dir):
    with open(os.path.join(data_dir, "owner_id")) as f:
        return int(f.read().strip(), 16)


def client_at(lab, address, role, *args):
    saved = lab.address
    lab.address = address
    try:
        return lab.client(role, *args)
    finally:
        lab.address = saved


def job(lab, address, job_id):
    out = client_at(lab, address, "operator", "jobs", "get", job_id, "--json")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def submit(lab, address, dut):
    out = client_at(lab, address, "operator", "submit", "--dut", dut, "--type",
                    "rate_scale_factor", "--params", PARAMS, "--json")
    assert out.returncode == 0, (out.stdout, out.stderr)
    return str(json.loads(out.stdout)["job_id"])


def wait_final(lab, address, job_id, timeout_s, during=None):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        j = job(lab, address, job_id)
        if j["state"] in ("JOB_STATE_COMPLETED", "JOB_STATE_FAILED", "JOB_STATE_CANCELLED"):
            return j
        if during:
            during()
        time.sleep(0.2)
    raise AssertionError(f"job {job_id} at {address} not final after {timeout_s} s: {j}")


station = Station(f"two_rt_{os.getpid()}", "rate_table", ("rate_scale_factor",),
                  certificate="TWO-RT")
with Lab(binary, stations=[station], tokens=TOKENS, prefix="gyrocal_two_") as lab:
    a_id = owner_id_of(lab.data_dir)
    a_hex = f"0x{a_id:016x}"
    # A's station poller claims the table within its 0.5 s period.
    deadline = time.time() + 10
    while owner_and_mode(station.port)[0] != a_id:
        assert time.time() < deadline, "server A never claimed the table"
        time.sleep(0.1)

    # Server B: the same file, its own data directory.
    b_dir = os.path.join(lab.tmp, "data_b")
    with open(os.path.join(lab.tmp, "server.toml")) as f:
        text = f.read().replace(f'data_dir = "{lab.data_dir}"', f'data_dir = "{b_dir}"')
    b_toml = os.path.join(lab.tmp, "server_b.toml")
    with open(b_toml, "w") as f:
        f.write(text)
    b_addr = lab._start("serve_b", ["serve", "--config", b_toml], r"listening on (\S+)").group(1)
    b_serve = lab.procs[-1]
    b_id = owner_id_of(b_dir)
    assert b_id != a_id, "two data directories got one owner id"
    assert f"is owned by {a_hex}" in lab.log("serve_b"), lab.log("serve_b")

    out = client_at(lab, b_addr, "operator", "stations", "get", station.id, "--json")
    assert out.returncode == 0, out.stderr
    st = json.loads(out.stdout)
    assert f"is owned by {a_hex}" in st.get("table_problem", ""), st
    assert not st.get("table_reachable", False), st

    # A DUT in each record (each server has its own store).
    saved = lab.address
    lab.address = b_addr
    dut_b = lab.make_dut("two-fog", "B1")
    lab.address = saved
    dut_a = lab.make_dut("two-fog", "A1")

    job_b = submit(lab, b_addr, dut_b)
    job_a = submit(lab, lab.address, dut_a)

    seen = {"owners": set(), "b_messages": set()}

    def watch_b():
        seen["owners"].add(owner_and_mode(station.port)[0])
        j = job(lab, b_addr, job_b)
        assert j["state"] == "JOB_STATE_QUEUED", f"B's job left QUEUED while A owns the table: {j}"
        assert not j.get("attempts") and not j.get("station_id"), f"B claimed its job: {j}"
        seen["b_messages"].add(j.get("message", ""))

    ja = wait_final(lab, lab.address, job_a, 120, during=watch_b)
    assert ja["state"] == "JOB_STATE_COMPLETED", ja
    # A few more rounds with A idle and still holding the table.
    for _ in range(10):
        watch_b()
        time.sleep(0.2)
    assert seen["owners"] == {a_id}, f"owner register read {seen['owners']}, expected A only"
    assert any(f"is owned by {a_hex}" in m for m in seen["b_messages"]), seen["b_messages"]
    assert owner_and_mode(station.port) == (a_id, 0)

    # A stops and releases the table; B takes it and runs its job.
    lab.serve.send_signal(signal.SIGTERM)
    lab.serve.wait(timeout=20)
    lab.procs.remove(lab.serve)
    b_owner_seen = []

    def watch_owner():
        b_owner_seen.append(owner_and_mode(station.port)[0])

    jb = wait_final(lab, b_addr, job_b, 120, during=watch_owner)
    assert jb["state"] == "JOB_STATE_COMPLETED", jb
    assert set(b_owner_seen) <= {0, b_id} and b_id in b_owner_seen, b_owner_seen
    # The log is drained by a reader thread: the line may trail the job's end a little.
    deadline = time.time() + 10
    while "the table is ours again" not in lab.log("serve_b"):
        assert time.time() < deadline, lab.log("serve_b")
        time.sleep(0.1)
    # Every end at rest: B's stop was executed, not skipped as another client's repeat.
    deadline = time.time() + 2
    while owner_and_mode(station.port) != (b_id, 0):
        assert time.time() < deadline, owner_and_mode(station.port)
        time.sleep(0.05)
    assert jb.get("attempts") == 1, f"B's job was claimed more than once: {jb}"
    b_serve.send_signal(signal.SIGTERM)
    b_serve.wait(timeout=20)
    lab.procs.remove(b_serve)
print("two servers: ok")
