#!/usr/bin/env python3
"""Crash campaign: a five-job plan survives `gyrocal serve` killed again and again.

Usage: crash_campaign.py GYROCAL_BINARY API_DIR [--kills N] [--seed S] [--speed X]

A lab of four simulated stations (tests/api/lab_fixture.py) and `gyrocal serve` (lease_s 2)
run a plan with one job of each type for one DUT. The server is killed with SIGKILL:
  - first once at each failpoint (docs/reliability.md, "Failpoints"): between a step's blob
    and its step row (engine.checkpoint), between a blob file and its row (store.put_blob),
    during the analysis (engine.analysis) and inside the transaction that stores the result
    and completes the job (store.complete_job) — the server is started with
    GYROCAL_FAILPOINTS and kills itself there (the campaign checks that each one fired);
  - then N times at random instants (uniform in 0.2-2.5 s after it started), spread over
    the rest of the plan.
After every kill the server is started again at once on the same data directory. When the
plan is done the campaign checks: every job COMPLETED (none failed, cancelled, running or
interrupted), exactly one result per job, every table's mode register 0, and,
with the server stopped, `gyrocal verify` passes. It prints one line of numbers (kills,
kills that landed mid-step, restarts, plan time) that docs/reliability.md records.
"""
import argparse
import os
import random
import sqlite3
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab, Station, python_stubs  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("binary")
ap.add_argument("api_dir")
ap.add_argument("--kills", type=int, default=5, help="random SIGKILLs (besides the failpoints)")
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--speed", type=float, default=20)
ap.add_argument("--no-failpoints", action="store_true")
args = ap.parse_args()
rng = random.Random(args.seed)

tmp = python_stubs(args.api_dir, "gyrocal_crash_")
import grpc  # noqa: E402
from gyrocal.v1 import (catalog_pb2, catalog_pb2_grpc, jobs_pb2, jobs_pb2_grpc,  # noqa: E402
                        results_pb2, results_pb2_grpc)
from pymodbus.client import ModbusTcpClient  # noqa: E402

FAILPOINTS = [] if args.no_failpoints else [
    "engine.checkpoint=2", "store.put_blob=3", "engine.analysis=1", "store.complete_job=1"]
FINAL = {jobs_pb2.JOB_STATE_COMPLETED, jobs_pb2.JOB_STATE_FAILED, jobs_pb2.JOB_STATE_CANCELLED}
PLAN_TIMEOUT_S = 600

pid = os.getpid()
stations = [
    Station(f"crash_rt_{pid}", "rate_table", ("rate_scale_factor",), certificate="CRASH-RT"),
    Station(f"crash_pt_{pid}", "position_table", ("multiposition", "allan_variance"),
            certificate="CRASH-PT", sample_rate_hz=250),
    Station(f"crash_ve_{pid}", "vibration_exciter", ("frequency_response",),
            certificate="CRASH-VE", sample_rate_hz=2000, block_samples=100),
    Station(f"crash_st_{pid}", "shock_table", ("shock_delay",), certificate="CRASH-ST",
            sample_rate_hz=5000, block_samples=250, server_extra="grating_pitch_deg = 0.1\n"),
]
PLAN = [
    jobs_pb2.JobSpec(type=jobs_pb2.JOB_TYPE_MULTIPOSITION, multiposition=jobs_pb2.MultipositionParams(
        positions=8, dwell_s=4, settle_s=0.5)),
    jobs_pb2.JobSpec(type=jobs_pb2.JOB_TYPE_RATE_SCALE_FACTOR,
                     rate_scale_factor=jobs_pb2.RateScaleFactorParams(rates_dps=[30, 90],
                                                                      min_revolutions=2)),
    jobs_pb2.JobSpec(type=jobs_pb2.JOB_TYPE_FREQUENCY_RESPONSE,
                     frequency_response=jobs_pb2.FrequencyResponseParams(
                         points=[jobs_pb2.SinePoint(frequency_hz=5, amplitude_deg=1),
                                 jobs_pb2.SinePoint(frequency_hz=20, amplitude_deg=0.5),
                                 jobs_pb2.SinePoint(frequency_hz=40, amplitude_deg=0.5)],
                         periods=20)),
    jobs_pb2.JobSpec(type=jobs_pb2.JOB_TYPE_SHOCK_DELAY, shock_delay=jobs_pb2.ShockDelayParams(
        pulses=[jobs_pb2.ShockPoint(width_s=0.02, peak_dps2=5000)], repeats=4)),
    jobs_pb2.JobSpec(type=jobs_pb2.JOB_TYPE_ALLAN_VARIANCE, allan_variance=jobs_pb2.AllanVarianceParams(
        duration_s=120, channel="gz")),
]
TOKENS = {"operator": "crash-operator-token", "admin": "crash-admin-token"}
OP = [("authorization", "Bearer crash-operator-token")]
ADMIN = [("authorization", "Bearer crash-admin-token")]

lab = Lab(args.binary, stations=stations, tokens=TOKENS, speed=args.speed,
          prefix="gyrocal_crash_lab_", server_port=0,
          server_extra="lease_s = 2\n[site]\nlatitude_deg = 52.3\n")


def stubs():
    channel = grpc.insecure_channel(lab.address)
    grpc.channel_ready_future(channel).result(timeout=15)
    return (channel, catalog_pb2_grpc.CatalogServiceStub(channel),
            jobs_pb2_grpc.JobServiceStub(channel), results_pb2_grpc.ResultServiceStub(channel))


def call(fn, req, md, tries=50):
    """A call that rides out a server being killed: UNAVAILABLE is retried."""
    for _ in range(tries):
        try:
            return fn(req, metadata=md, timeout=10)
        except grpc.RpcError as e:
            if e.code() not in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED,
                                grpc.StatusCode.DEADLINE_EXCEEDED):
                raise
            time.sleep(0.2)
    raise RuntimeError("the server stayed unavailable")


def plan_state(jobs):
    return call(jobs.GetPlan, jobs_pb2.GetPlanRequest(plan_id=plan_id), OP)


def try_plan_state(jobs):
    """The plan, or None when the server does not answer (it may have just died)."""
    try:
        return jobs.GetPlan(jobs_pb2.GetPlanRequest(plan_id=plan_id), metadata=OP, timeout=2)
    except grpc.RpcError:
        return None


def restart(env=None):
    global channel, catalog, jobs, results
    channel.close()
    lab.start_serve(env)
    channel, catalog, jobs, results = stubs()


kills = mid_step = restarts = 0
started = time.time()
try:
    lab.start()
    channel, catalog, jobs, results = stubs()
    channels = [catalog_pb2.Channel(name=n, unit=u) for n, u in
                [("out", "mV"), ("ax", "m/s^2"), ("ay", "m/s^2"), ("az", "m/s^2"),
                 ("gx", "deg/s"), ("gy", "deg/s"), ("gz", "deg/s")]]
    call(catalog.CreateDutModel, catalog_pb2.CreateDutModelRequest(model=catalog_pb2.DutModel(
        model_id="crash-unit", kind=catalog_pb2.DUT_KIND_IMU, channels=channels)), ADMIN)
    dut = call(catalog.CreateDut, catalog_pb2.CreateDutRequest(model_id="crash-unit",
                                                               serial="C1"), OP).dut_id
    plan = call(jobs.SubmitPlan, jobs_pb2.SubmitPlanRequest(
        dut_id=dut, jobs=PLAN, request_id=f"crash-plan-{pid}"), OP)
    plan_id = plan.plan_id
    # The failpoints first, in order (each is reached within the first jobs), then the random
    # instants over the rest of the plan.
    schedule = FAILPOINTS + [None] * args.kills
    for fp in schedule:
        p = plan_state(jobs)
        if p.done:
            break
        if fp is None:  # a random instant
            time.sleep(rng.uniform(0.2, 2.5))
        else:  # the server kills itself at the failpoint (or the plan ends first)
            restart_env = {"GYROCAL_FAILPOINTS": fp}
            lab.kill_serve()
            restart(restart_env)
            deadline = time.time() + 120
            while lab.serve.poll() is None and time.time() < deadline:
                now = try_plan_state(jobs)
                if now is not None and now.done:
                    break
                time.sleep(0.1)
        p = try_plan_state(jobs) or p
        mid_step += any(j.state == jobs_pb2.JOB_STATE_RUNNING for j in p.jobs)
        lab.kill_serve()
        kills += 1
        restart()
        restarts += 1
    deadline = time.time() + PLAN_TIMEOUT_S
    p = plan_state(jobs)
    while not p.done and time.time() < deadline:
        time.sleep(0.2)
        p = plan_state(jobs)
    plan_s = time.time() - started
    assert p.done, f"the plan did not finish: {p.message}"
    for fp in FAILPOINTS:
        name = fp.split("=")[0]
        assert f"failpoint {name}: killing" in lab.log("serve"), f"{name} never fired"
    for j in p.jobs:
        assert j.state == jobs_pb2.JOB_STATE_COMPLETED, (j.job_id, j.spec.type, j.state, j.message)
    got = call(results.ListResults, results_pb2.ListResultsRequest(dut_id=dut, page_size=500), OP)
    per_job = {}
    for r in got.results:
        per_job.setdefault(r.job_id, []).append(r.result_id)
    for j in p.jobs:
        assert len(per_job.get(j.job_id, [])) == 1, (j.job_id, per_job.get(j.job_id))
    for s in stations:
        c = ModbusTcpClient("127.0.0.1", port=s.port)
        assert c.connect(), s.id
        mode = c.read_input_registers(200, 1, slave=1).registers[0]
        c.close()
        assert mode == 0, f"table {s.id} in mode {mode} at the end"
    channel.close()
    lab.kill_serve()  # the store as a crash leaves it; verify reads it as it is
    db = sqlite3.connect(os.path.join(lab.data_dir, "gyrocal.db"))
    left = db.execute("SELECT id, state FROM jobs WHERE state NOT IN ('completed')").fetchall()
    assert not left, left
    dup = db.execute("SELECT job_id, count(*) FROM results WHERE supersedes IS NULL "
                     "GROUP BY job_id HAVING count(*) > 1").fetchall()
    assert not dup, dup
    db.close()
    v = subprocess.run([args.binary, "verify", "--data-dir", lab.data_dir], capture_output=True,
                       text=True, env=lab.env, timeout=120)
    assert v.returncode == 0, v.stdout + v.stderr
    print(f"crash campaign: {kills} kills ({len(FAILPOINTS)} at failpoints, {mid_step} with a "
          f"job running), {restarts} restarts, 5 jobs completed once each, plan "
          f"{plan_s:.0f} s, seed {args.seed}: ok")
except BaseException:
    for name in ("sim", "serve"):
        sys.stderr.write(f"--- gyrocal {name} ---\n{lab.log(name)[-8000:]}\n")
    raise
finally:
    lab.stop()
