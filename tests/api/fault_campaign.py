#!/usr/bin/env python3
"""Fault campaign: every simulator fault injected into every job type while it steps.

Usage: fault_campaign.py GYROCAL_BINARY API_DIR [--reps N] [--seed S] [--speed X]
                         [--faults NAME,...] [--types NAME,...] [--counts FILE]
       fault_campaign.py --summarize COUNTS...   (the table of several runs, summed)

A lab of five simulated stations (tests/api/lab_fixture.py), one per job type, and `gyrocal
serve` with 4 attempts per step (backoff 0.2-0.5 s). For each fault, N times: one short job
of each type is submitted, each on its own station and DUT, all five at once; once a job
steps (its table holds the step's motion, settled, or its record is filling) the fault is
injected through that station's admin registers (docs/modbus-register-map.md §6) with
pymodbus, as any Modbus tool would, and cleared again after a while where it lasts. The
faults:

  drop_connections  900 = 1: every client connection closed
  stall             901 = 1 for 6 s (longer than a window's 5 s wait for a block)
  exception_04/_06  902 = 4 (server device failure) / 6 (busy) for 2 s: every request but
                    the admin block is answered with that exception
  fault_1 .. 8      903 = the fault code (§7): the table brakes into fault (emergency stop)
  drop_blocks       904 = 3: the next 3 sample blocks are numbered but never sent
  delay_2s/_6s      906 = 2 s / 6 s: every sample block held back that long, then sent
  sim_killed        `gyrocal sim` SIGKILLed while all five jobs step, restarted on the same
                    ports (new tables, new stream sessions)

Then, for every job: the fault landed while it ran; (a) after its final state the table's
mode register reads 0 (idle), or its fault mode when a table fault is latched (the server's
"at rest", IsRestMode), and GetStation says at rest (unless the job's message says the
server could not reach the table at the end); (b) it COMPLETED (the step rows show the
retries) or FAILED with a message naming the fault; (c) a completed job's result is made of
exactly its steps' blobs and each blob's rows are one gapless run of the stream
(last_sample - first_sample + 1 == rows, docs/storage.md "Step data blobs"), and the rate
job measured the gyro's scale factor (a window of a stopped table would not); (d) at the
end, with the server stopped, `gyrocal verify` passes. A latched table fault is reset
between rounds as an operator would: the server stopped (it releases the tables),
reset_fault written over Modbus, the server started again.

Prints one line per cell and a table fault × job type → outcome counts (the table of
docs/reliability.md, "Fault campaign"); exits 1 when any cell broke a rule.
"""
import argparse
import collections
import json
import os
import random
import re
import shutil
import signal
import sqlite3
import struct
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab, Station, free_port, python_stubs  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("binary", nargs="?")
ap.add_argument("api_dir", nargs="?")
ap.add_argument("--reps", type=int, default=1, help="rounds of each fault")
ap.add_argument("--seed", type=int, default=1, help="the lab's seed and the injection offsets")
ap.add_argument("--speed", type=float, default=20)
ap.add_argument("--faults", default="", help="comma-separated fault names (default: all)")
ap.add_argument("--types", default="", help="comma-separated job types (default: all)")
ap.add_argument("--counts", default="", help="also write every cell's outcome to this JSON file")
ap.add_argument("--summarize", nargs="+", metavar="COUNTS",
                help="only print the table of the cells in these --counts files, summed")
args = ap.parse_args()
rng = random.Random(args.seed)


def summary_table(cells):
    """Markdown: a row per fault (in campaign order), a column per job type, each cell the
    outcomes with their counts."""
    faults, types, counts = [], [], {}
    for c in cells:
        if c["what"] not in faults:
            faults.append(c["what"])
        if c["type"] not in types:
            types.append(c["type"])
        key = c["outcome"] + (" **(broke a rule)**" if c["broke"] else "")
        counts.setdefault((c["what"], c["type"]), collections.Counter())[key] += 1
    lines = ["| fault | " + " | ".join(f"`{t}`" for t in types) + " |",
             "| --- |" + " --- |" * len(types)]
    for f in faults:
        lines.append(f"| {f} | " + " | ".join(
            "<br>".join(f"{n}× {o}" for o, n in sorted(counts.get((f, t), {}).items()))
            for t in types) + " |")
    return lines


if args.summarize:
    runs = [json.load(open(f)) for f in args.summarize]
    cells = [c for r in runs for c in r["cells"]]
    print(f"{len(runs)} run(s): " + "; ".join(r["run"] for r in runs))
    print(f"{len(cells)} jobs, {sum(1 for c in cells if c['broke'])} broke a rule\n")
    print("\n".join(summary_table(cells)))
    sys.exit(1 if any(c["broke"] for c in cells) else 0)
if not args.binary or not args.api_dir:
    ap.error("GYROCAL_BINARY and API_DIR are required")

tmp = python_stubs(args.api_dir, "gyrocal_fault_")
import grpc  # noqa: E402
from gyrocal.v1 import catalog_pb2, catalog_pb2_grpc, jobs_pb2, jobs_pb2_grpc  # noqa: E402
from pymodbus.client import ModbusTcpClient  # noqa: E402

# Register map (docs/modbus-register-map.md).
STATUS, STATUS_COUNT = 200, 88   # input registers 200-287: mode, fault, settled bits, ...
COMMAND = 10                     # holding 10-24: the command block
DROP_CONNECTIONS, STALL, EXCEPTION, RAISE_FAULT, DROP_BLOCKS, DELAY_BLOCKS = (
    900, 901, 902, 903, 904, 906)
IDLE, POSITION, RATE, SINE, SHOCK, STOPPING, ESTOP, FAULT = range(8)
FAULT_NAMES = {1: "heartbeat_lost", 2: "over_speed", 3: "position_limit", 4: "following_error",
               5: "drive_fault", 6: "emergency_stop", 7: "encoder_error", 8: "internal"}
FINAL = {jobs_pb2.JOB_STATE_COMPLETED, jobs_pb2.JOB_STATE_FAILED, jobs_pb2.JOB_STATE_CANCELLED}
# Upper bounds that only turn a hang into a failure.
TRIGGER_TIMEOUT_S = 60
FINAL_TIMEOUT_S = 180
REST_WITHIN_S = 2.0

pid = os.getpid()
STATIONS = {
    "rate_scale_factor": Station(f"flt_rt_{pid}", "rate_table", ("rate_scale_factor",),
                                 certificate="FLT-RT"),
    # The IMU on a position table gives multiposition its six channels and Allan its deg/s
    # channel (gz); two position tables so that both types run at once.
    "multiposition": Station(f"flt_mp_{pid}", "position_table", ("multiposition",),
                             certificate="FLT-MP", sample_rate_hz=250),
    "allan_variance": Station(f"flt_av_{pid}", "position_table", ("allan_variance",),
                              certificate="FLT-AV", sample_rate_hz=250),
    "frequency_response": Station(f"flt_ve_{pid}", "vibration_exciter", ("frequency_response",),
                                  certificate="FLT-VE", sample_rate_hz=2000, block_samples=100),
    "shock_delay": Station(f"flt_st_{pid}", "shock_table", ("shock_delay",),
                           certificate="FLT-ST", sample_rate_hz=5000, block_samples=250,
                           server_extra="grating_pitch_deg = 0.1\n"),
}
# Short jobs whose windows last long enough (at 20x) for a fault to land inside one.
PARAMS = {
    "rate_scale_factor": {"rate_scale_factor": jobs_pb2.RateScaleFactorParams(
        rates_dps=[20], min_revolutions=1)},                      # 2 windows of 18 s
    "multiposition": {"multiposition": jobs_pb2.MultipositionParams(
        positions=8, dwell_s=4, settle_s=0.5)},                   # 8 windows of 4.5 s
    "allan_variance": {"allan_variance": jobs_pb2.AllanVarianceParams(
        duration_s=60, channel="gz")},                            # 1 window of 60 s
    "frequency_response": {"frequency_response": jobs_pb2.FrequencyResponseParams(
        points=[jobs_pb2.SinePoint(frequency_hz=5, amplitude_deg=1),
                jobs_pb2.SinePoint(frequency_hz=20, amplitude_deg=0.5)],
        periods=100)},                                            # windows of 20 s and 5 s
    "shock_delay": {"shock_delay": jobs_pb2.ShockDelayParams(
        # 40 steps (~2 s): still running when the slowest type reaches its window (the
        # simulator's kill waits for all five).
        pulses=[jobs_pb2.ShockPoint(width_s=0.02, peak_dps2=5000)], repeats=40)},
}
TYPES = [t for t in STATIONS if not args.types or t in args.types.split(",")]


def f32_regs(v):
    return list(struct.unpack(">2H", struct.pack(">f", v)))


def u64(regs):
    return struct.unpack(">Q", b"".join(struct.pack(">H", r) for r in regs))[0]


class Modbus:
    """A pymodbus client of one station's table (its own connection, reopened after the
    simulator dropped it or was restarted)."""

    def __init__(self, station):
        self.station = station
        self.c = None

    def _client(self):
        if self.c is None or not self.c.connected:
            if self.c is not None:
                self.c.close()
            self.c = ModbusTcpClient("127.0.0.1", port=self.station.port, timeout=2)
            self.c.connect()
        return self.c

    def call(self, fn, tries=2):
        """A request, sent again on a fresh connection when the link is gone (`tries` times in
        all). None when there is no answer."""
        for _ in range(tries):
            try:
                r = fn(self._client())
                if r is not None and not (hasattr(r, "isError") and r.isError()
                                          and not hasattr(r, "exception_code")):
                    return r
            except Exception:  # the simulator closed the connection or is being restarted
                pass
            if self.c is not None:
                self.c.close()
                self.c = None
        return None

    def status(self):
        """The status registers 200-287, or None (no answer, or an exception answer)."""
        r = self.call(lambda c: c.read_input_registers(STATUS, STATUS_COUNT, slave=1))
        return None if r is None or r.isError() else r.registers

    def write(self, addr, values):
        """One write, never repeated: an injection must happen once (3 blocks dropped, not 6)."""
        r = self.call(lambda c: c.write_registers(addr, values, slave=1), tries=1)
        assert r is not None and not r.isError(), f"{self.station.id}: write {addr}: {r}"

    def close(self):
        if self.c is not None:
            self.c.close()
            self.c = None


class Fault:
    def __init__(self, name, what, inject=None, clear=None, last_s=0, names=(), code=0,
                 whole_lab=False):
        self.name, self.what = name, what
        self.inject, self.clear, self.last_s = inject, clear, last_s
        # A FAILED job's message must name the fault: one of these (case-insensitive).
        self.names = names
        self.code = code  # a table fault code (§7) that the fault latches, 0: none
        self.whole_lab = whole_lab  # the simulator process itself (every station at once)


def raise_fault(code):
    return lambda m: m.write(RAISE_FAULT, [code])


# What names each fault in a job's message: the server's words for what it saw.
LINK = ("connection", "connect to turntable", "disconnected")
STALLED = ("no sample block", "stalled")
LOST = ("sample block(s) lost", "sample stream restarted")
FAULTS = [
    Fault("drop_connections", "900: connections dropped", inject=lambda m: m.write(
        DROP_CONNECTIONS, [1]), names=LINK),
    Fault("stall", "901: stalled 6 s", inject=lambda m: m.write(STALL, [1]),
          clear=lambda m: m.write(STALL, [0]), last_s=6, names=STALLED),
    Fault("exception_04", "902: exception 04 for 2 s", inject=lambda m: m.write(EXCEPTION, [4]),
          clear=lambda m: m.write(EXCEPTION, [0]), last_s=2,
          names=("Modbus exception 04",)),
    Fault("exception_06", "902: exception 06 for 2 s", inject=lambda m: m.write(EXCEPTION, [6]),
          clear=lambda m: m.write(EXCEPTION, [0]), last_s=2, names=("Modbus exception 06",)),
] + [
    Fault(f"fault_{k}", f"903: fault {k} {n}", inject=raise_fault(k), names=(n,), code=k)
    for k, n in FAULT_NAMES.items()
] + [
    Fault("drop_blocks", "904: 3 blocks dropped", inject=lambda m: m.write(DROP_BLOCKS, [0, 3]),
          names=LOST),
    Fault("delay_2s", "906: blocks held 2 s", inject=lambda m: m.write(DELAY_BLOCKS, f32_regs(2)),
          names=STALLED + LOST),
    Fault("delay_6s", "906: blocks held 6 s", inject=lambda m: m.write(DELAY_BLOCKS, f32_regs(6)),
          names=STALLED + LOST),
    Fault("sim_killed", "gyrocal sim SIGKILLed, restarted", whole_lab=True,
          names=LINK + STALLED + LOST),
]
FAULTS = [f for f in FAULTS if not args.faults or f.name in args.faults.split(",")]


def stepping(type_name, job, st):
    """The job runs a step whose window records: its table holds the step's motion,
    settled (rate, position, sine), or its record reports progress (Allan), or it has
    reached its second shock (a shock step is nearly all window)."""
    if job.state != jobs_pb2.JOB_STATE_RUNNING or job.progress.step < 1 or st is None:
        return False
    mode, settled = st[0], st[2]
    if type_name == "rate_scale_factor":
        return mode == RATE and settled & 1
    if type_name == "multiposition":
        return job.progress.step >= 2 and mode == POSITION and settled & 0b111 == 0b111
    if type_name == "frequency_response":
        return mode == SINE and settled & 1
    if type_name == "allan_variance":
        return "recorded" in job.progress.activity
    return job.progress.step >= 2  # shock_delay


class Campaign:
    def __init__(self):
        self.lab = Lab(args.binary, stations=list(STATIONS.values()),
                       tokens={"operator": "fault-operator-token", "admin": "fault-admin-token"},
                       speed=args.speed, prefix="gyrocal_fault_lab_", server_port=free_port(),
                       server_extra="[site]\nlatitude_deg = 52.3\n[retry]\nmax_attempts = 4\n"
                                    "initial_backoff_s = 0.2\nmax_backoff_s = 0.5\n",
                       seed=args.seed)
        self.op = [("authorization", "Bearer fault-operator-token")]
        self.admin = [("authorization", "Bearer fault-admin-token")]
        self.cells = []  # dicts: fault, type, rep, job, state, message, mode, fault_code, ...
        self.n = 0
        self.lock = threading.Lock()

    def start(self):
        self.lab.start()
        self.connect()
        channels = [catalog_pb2.Channel(name=n, unit=u) for n, u in
                    [("out", "mV"), ("ax", "m/s^2"), ("ay", "m/s^2"), ("az", "m/s^2"),
                     ("gx", "deg/s"), ("gy", "deg/s"), ("gz", "deg/s")]]
        self.catalog.CreateDutModel(catalog_pb2.CreateDutModelRequest(model=catalog_pb2.DutModel(
            model_id="fault-unit", kind=catalog_pb2.DUT_KIND_IMU, channels=channels)),
            metadata=self.admin, timeout=10)
        # One DUT per type: a DUT runs one job at a time, and the five run at once.
        self.duts = {t: self.catalog.CreateDut(catalog_pb2.CreateDutRequest(
            model_id="fault-unit", serial=f"F-{t}"), metadata=self.op, timeout=10).dut_id
            for t in TYPES}

    def connect(self):
        self.channel = grpc.insecure_channel(self.lab.address)
        grpc.channel_ready_future(self.channel).result(timeout=15)
        self.catalog = catalog_pb2_grpc.CatalogServiceStub(self.channel)
        self.jobs = jobs_pb2_grpc.JobServiceStub(self.channel)

    def get(self, job):
        return self.jobs.GetJob(jobs_pb2.GetJobRequest(job_id=job), metadata=self.op, timeout=10)

    def submit(self, type_name):
        with self.lock:
            self.n += 1
            n = self.n
        spec = jobs_pb2.JobSpec(type=jobs_pb2.JobType.Value("JOB_TYPE_" + type_name.upper()),
                                dut_id=self.duts[type_name], **PARAMS[type_name])
        return self.jobs.SubmitJob(jobs_pb2.SubmitJobRequest(
            job=spec, request_id=f"fault-{pid}-{n}"), metadata=self.op, timeout=10).job_id

    def round(self, fault, rep):
        """One job of each type with `fault` injected while it steps; a cell per job."""
        ready = threading.Barrier(len(TYPES) + 1) if fault.whole_lab else None
        cells = {t: {"fault": fault.name, "type": t, "rep": rep} for t in TYPES}
        threads = [threading.Thread(target=self.cell, args=(fault, t, cells[t], ready))
                   for t in TYPES]
        for th in threads:
            th.start()
        if fault.whole_lab:
            try:
                ready.wait(timeout=TRIGGER_TIMEOUT_S + 10)
                time.sleep(rng.uniform(0, 0.2))
                for t in TYPES:
                    cells[t]["state_at_fault"] = self.get(cells[t]["job"]).state
                self.kill_and_restart_sim()
            finally:
                ready.abort()
        for th in threads:
            th.join()
        self.cells.extend(cells[t] for t in TYPES)
        if any(cells[t].get("fault_code") for t in TYPES):
            self.reset_latched_faults()

    def cell(self, fault, type_name, cell, ready):
        station = STATIONS[type_name]
        m = Modbus(station)
        try:
            submitted = time.time()
            job = self.submit(type_name)
            cell["job"] = job
            deadline = time.time() + TRIGGER_TIMEOUT_S
            j = self.get(job)
            while not stepping(type_name, j, m.status()):
                if j.state in FINAL or time.time() > deadline:
                    raise AssertionError(f"job {job} never stepped: "
                                         f"{jobs_pb2.JobState.Name(j.state)} {j.message}")
                time.sleep(0.005)
                j = self.get(job)
            cell["injected_at_step"] = j.progress.step
            if fault.whole_lab:
                ready.wait(timeout=TRIGGER_TIMEOUT_S)  # the main thread kills the simulator
            else:
                time.sleep(rng.uniform(0, 0.2))  # where in the window: varied by the seed
                cell["state_at_fault"] = self.get(job).state  # just before the injection
                fault.inject(m)
                if fault.clear:
                    time.sleep(fault.last_s)  # how long the fault lasts: part of the fault
                    fault.clear(m)
            deadline = time.time() + FINAL_TIMEOUT_S
            j = self.get(job)
            while j.state not in FINAL and time.time() < deadline:
                time.sleep(0.05)
                j = self.get(job)
            cell["wall_s"] = time.time() - submitted
            cell["state"] = jobs_pb2.JobState.Name(j.state).replace("JOB_STATE_", "").lower()
            cell["message"] = j.message
            # (a) at rest: read the mode register with our own client.
            rest_deadline = time.time() + REST_WITHIN_S
            st = m.status()
            while (st is None or st[0] not in (IDLE, ESTOP, FAULT)) and time.time() < rest_deadline:
                time.sleep(0.05)
                st = m.status()
            cell["mode"] = None if st is None else st[0]
            cell["fault_code"] = None if st is None else st[1]
            s = self.catalog.GetStation(catalog_pb2.GetStationRequest(station_id=station.id),
                                        metadata=self.op, timeout=10)
            cell["station_at_rest"] = s.table_at_rest
        except Exception as e:  # recorded as the cell's outcome; the campaign goes on
            cell.setdefault("state", "error")
            cell["message"] = f"{type(e).__name__}: {e}"
        finally:
            m.close()

    def kill_and_restart_sim(self):
        sim = self.lab.sim
        sim.send_signal(signal.SIGKILL)
        sim.wait(timeout=10)
        self.lab.procs.remove(sim)
        self.lab.start_sim()

    def reset_latched_faults(self):
        """As an operator would: the server stopped (it stops and releases its tables),
        reset_fault written to each table in fault, the server started again."""
        self.channel.close()
        self.lab.serve.send_signal(signal.SIGTERM)
        assert self.lab.serve.wait(timeout=30) == 0, self.lab.log("serve")[-3000:]
        self.lab.procs.remove(self.lab.serve)
        for t in TYPES:
            m = Modbus(STATIONS[t])
            try:
                deadline = time.time() + 30
                st = m.status()
                while st is not None and st[0] != IDLE and time.time() < deadline:
                    # No owner may hold the lease (232-235) and the axes must be at rest
                    # before a reset is accepted (§5.1, §9); retried until then.
                    if u64(st[32:36]) == 0 and st[0] in (ESTOP, FAULT):
                        seq = (st[6] + 1) & 0xFFFF or 1
                        m.call(lambda c: c.write_registers(COMMAND, [7, 0] + [0] * 12 + [seq],
                                                           slave=1))
                    time.sleep(0.05)
                    st = m.status()
                assert st is not None and st[0] == IDLE, f"{t}: table not reset: {st and st[:2]}"
            finally:
                m.close()
        self.lab.start_serve()
        self.connect()

    def stop(self):
        self.channel.close()
        self.lab.serve.send_signal(signal.SIGTERM)
        code = self.lab.serve.wait(timeout=30)
        self.lab.procs.remove(self.lab.serve)
        return code


def read_blob(data_dir, h):
    with open(os.path.join(data_dir, "blobs", h[:2], h[2:4], h), "rb") as f:
        b = f.read()
    assert b[:8] == b"GYCSTEP\0", h
    n = struct.unpack("<I", b[12:16])[0]
    return json.loads(b[16:16 + n])


def judge(cell, db, data_dir, fault):
    """The cell's outcome and the rules it broke (empty: it behaved as required)."""
    broke = []
    state, msg = cell.get("state"), cell.get("message", "")
    job = cell.get("job")
    mode, code = cell.get("mode"), cell.get("fault_code")
    # (a) at rest: idle, or the fault mode of a latched fault.
    if mode == IDLE:
        rest = "idle"
    elif mode in (FAULT, ESTOP) and code:
        rest = f"in {FAULT_NAMES.get(code, code)}"
        if fault.code and code != fault.code:
            broke.append(f"table latched fault {code}, not the injected {fault.code}")
    else:
        rest = f"mode {mode}"
        broke.append(f"table not at rest (mode {mode})")
    # The server's view: at rest, unless the job's message says the table could not be
    # reached at the end (docs/server.md "Every end at rest"), its register read at rest.
    unreachable = "could not be reached" in msg or "status after the stop failed" in msg
    if unreachable:
        rest += ", server could not reach it"
    elif mode is not None and not cell.get("station_at_rest"):
        broke.append("GetStation does not report the table at rest")
    if cell.get("state_at_fault") not in (jobs_pb2.JOB_STATE_RUNNING,
                                          jobs_pb2.JOB_STATE_ANALYZING):
        broke.append("the fault did not land while the job ran (state "
                     f"{cell.get('state_at_fault')}): the campaign missed the cell")
    retries = 0
    if job is not None:
        rows = db.execute("SELECT step_index, state, raw_blob_hash, message FROM job_steps "
                          "WHERE job_id = ? ORDER BY step_index", (int(job),)).fetchall()
        retries = sum(len(re.findall(r"attempt \d+ failed", r[3])) for r in rows)
        cell["retried"] = [r[3] for r in rows if "attempt" in r[3]]
    if state == "completed":
        # (c) the result is made of the steps' blobs, each a gapless run of the stream.
        res = db.execute("SELECT id FROM results WHERE job_id = ?", (int(job),)).fetchall()
        if len(res) != 1:
            broke.append(f"{len(res)} results")
        else:
            used = [h for (h,) in db.execute("SELECT blob_hash FROM result_blobs WHERE "
                                             "result_id = ? ORDER BY position", res[0])]
            if any(r[1] != "done" for r in rows) or used != [r[2] for r in rows]:
                broke.append("the result's blobs are not its done steps' blobs")
            for h in used:
                hd = read_blob(data_dir, h)
                first, last = hd.get("first_sample"), hd.get("last_sample")
                if first is None or last is None or last - first + 1 != hd["rows"]:
                    broke.append(f"step {hd['index']}: rows {hd['rows']} are not one gapless "
                                 f"run (samples {first}..{last})")
            # The fog-analog gyro of the rate table: 6.6 mV/(deg/s) with 200 ppm scale-factor
            # error and 50 ppm asymmetry (simulator.md); noise over 18 s windows is ~1e-5.
            # 2e-3 is a wide margin; windows of a table stopped under the step give ~0.
            if cell["type"] == "rate_scale_factor" and len(res) == 1:
                (sf,) = db.execute("SELECT value FROM metrics WHERE result_id = ? AND metric = "
                                   "'rate.scale_factor'", res[0]).fetchone() or (None,)
                if sf is None or abs(sf / 6.6 - 1) > 2e-3:
                    broke.append(f"scale factor {sf} mV/(deg/s), not the gyro's 6.6")
        outcome = f"completed after {retries} retr{'y' if retries == 1 else 'ies'}" \
            if retries else "completed, no retry needed"
    elif state == "failed":
        low = msg.lower()
        if any(n.lower() in low for n in fault.names):
            outcome = "failed naming it"
        else:
            outcome = "failed, fault not named"
            broke.append(f"FAILED without naming {fault.name}: {msg}")
    else:
        outcome = state or "error"
        broke.append(f"ended {state}: {msg}")
    return f"{outcome}, {rest}", broke


def main():
    c = Campaign()
    started = time.time()
    try:
        c.start()
        stopped = None  # why the rounds stopped early (a table that could not be reset)
        try:
            for fault in FAULTS:
                for rep in range(args.reps):
                    t0 = time.time()
                    c.round(fault, rep)
                    print(f"round {fault.name} #{rep + 1}: {time.time() - t0:.1f} s", flush=True)
        except AssertionError as e:
            stopped = f"the campaign stopped in round {fault.name} #{rep + 1}: {e}"
            print(stopped, flush=True)
        code = c.stop()
        assert code == 0, f"gyrocal serve exited {code}"
        db = sqlite3.connect(f"file:{os.path.join(c.lab.data_dir, 'gyrocal.db')}?mode=ro",
                             uri=True)
        by_name = {f.name: f for f in FAULTS}
        records, bad = [], []
        for cell in c.cells:
            outcome, broke = judge(cell, db, c.lab.data_dir, by_name[cell["fault"]])
            records.append({"fault": cell["fault"], "what": by_name[cell["fault"]].what,
                            "type": cell["type"], "outcome": outcome, "broke": broke,
                            "message": cell.get("message", "")})
            print(f"{cell['fault']:16} {cell['type']:18} job {cell.get('job')} "
                  f"({cell.get('wall_s', 0):.1f} s): {outcome}"
                  f"{' -- ' + '; '.join(broke) if broke else ''} | {cell.get('message', '')}"
                  + "".join(f"\n    step: {r}" for r in cell.get("retried", [])))
            if broke:
                bad.append((cell, broke))
        db.close()
        if stopped:
            bad.append(({"fault": "-", "type": "-"}, [stopped]))
        v = subprocess.run([args.binary, "verify", "--data-dir", c.lab.data_dir],
                           capture_output=True, text=True, env=c.lab.env, timeout=120)
        if v.returncode != 0:
            bad.append(({"fault": "-", "type": "-"}, ["gyrocal verify: " + v.stdout + v.stderr]))
        run = (f"{args.reps} round(s) per fault, seed {args.seed}, speed {args.speed:g}: "
               f"{len(c.cells)} jobs in {time.time() - started:.0f} s")
        print("\nFault campaign, " + run + "\n")
        print("\n".join(summary_table(records)))
        if args.counts:
            with open(args.counts, "w") as f:
                json.dump({"run": run + (f" ({stopped})" if stopped else ""), "cells": records},
                          f, indent=1)
        assert not bad, f"{len(bad)} cell(s) broke a rule: " + "; ".join(
            f"{cl['fault']} × {cl['type']}: {'; '.join(b)}" for cl, b in bad)
        print(f"fault campaign: {len(c.cells)} jobs, every cell as required, verify ok: ok")
    except BaseException:
        for name in ("sim", "serve"):
            sys.stderr.write(f"--- gyrocal {name} ---\n{c.lab.log(name)[-8000:]}\n")
        raise
    finally:
        c.lab.stop()
        shutil.rmtree(tmp, ignore_errors=True)


main()
