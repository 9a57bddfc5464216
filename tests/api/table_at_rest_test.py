#!/usr/bin/env python3
"""Every end of a job leaves its table at rest: the five job types, each completed, cancelled
and failed, with the table's mode register read over Modbus afterwards.

Usage: table_at_rest_test.py GYROCAL_BINARY API_DIR
A lab of four simulated stations (tests/api/lab_fixture.py) and `gyrocal serve` with one try
per step. For each job type: a short job runs to COMPLETED; a longer one is cancelled while
it runs; another fails (the station holds its sample blocks back, so the window times out
and the one allowed attempt is used up). After each final state the test reads input
register 200 (mode, docs/modbus-register-map.md §4) of the job's table with pymodbus, a
client of its own: it must read 0 (idle) within 2 s of the final state.
"""
import os
import struct
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab, Station, python_stubs  # noqa: E402

binary, api_dir = sys.argv[1], sys.argv[2]
tmp = python_stubs(api_dir, "gyrocal_rest_")
import grpc  # noqa: E402
from gyrocal.v1 import catalog_pb2, catalog_pb2_grpc, jobs_pb2, jobs_pb2_grpc  # noqa: E402
from pymodbus.client import ModbusTcpClient  # noqa: E402

MODE_REGISTER = 200        # input register: the table's mode (0 idle)
DELAY_BLOCKS_S = 906       # holding registers 906-907 (f32): hold sample blocks (simulator)
REST_WITHIN_S = 2.0
FINAL = {jobs_pb2.JOB_STATE_COMPLETED, jobs_pb2.JOB_STATE_FAILED, jobs_pb2.JOB_STATE_CANCELLED}

pid = os.getpid()
rate = Station(f"rest_rt_{pid}", "rate_table", ("rate_scale_factor",), certificate="REST-RT")
# The IMU on the position table gives Allan its deg/s channel (gz).
position = Station(f"rest_pt_{pid}", "position_table", ("multiposition", "allan_variance"),
                   certificate="REST-PT", sample_rate_hz=250)
exciter = Station(f"rest_ve_{pid}", "vibration_exciter", ("frequency_response",),
                  certificate="REST-VE", sample_rate_hz=2000, block_samples=100)
shock = Station(f"rest_st_{pid}", "shock_table", ("shock_delay",), certificate="REST-ST",
                sample_rate_hz=5000, block_samples=250, server_extra="grating_pitch_deg = 0.1\n")

# Per type: its station, the params of a short job, and of one long enough to cancel and to
# fail while it runs (the table moving).
CASES = [
    ("rate_scale_factor", rate,
     {"rate_scale_factor": jobs_pb2.RateScaleFactorParams(rates_dps=[90], min_revolutions=1)},
     {"rate_scale_factor": jobs_pb2.RateScaleFactorParams(rates_dps=[10], min_revolutions=5)}),
    ("allan_variance", position,
     {"allan_variance": jobs_pb2.AllanVarianceParams(duration_s=20, channel="gz")},
     {"allan_variance": jobs_pb2.AllanVarianceParams(duration_s=3600, channel="gz")}),
    ("multiposition", position,
     {"multiposition": jobs_pb2.MultipositionParams(positions=8, dwell_s=2, settle_s=0.5)},
     {"multiposition": jobs_pb2.MultipositionParams(positions=16, dwell_s=60)}),
    ("frequency_response", exciter,
     {"frequency_response": jobs_pb2.FrequencyResponseParams(
         points=[jobs_pb2.SinePoint(frequency_hz=10, amplitude_deg=1),
                 jobs_pb2.SinePoint(frequency_hz=40, amplitude_deg=0.5)], periods=10)},
     {"frequency_response": jobs_pb2.FrequencyResponseParams(
         points=[jobs_pb2.SinePoint(frequency_hz=1, amplitude_deg=2),
                 jobs_pb2.SinePoint(frequency_hz=2, amplitude_deg=2)], periods=200)}),
    ("shock_delay", shock,
     {"shock_delay": jobs_pb2.ShockDelayParams(
         pulses=[jobs_pb2.ShockPoint(width_s=0.02, peak_dps2=5000)], repeats=1)},
     {"shock_delay": jobs_pb2.ShockDelayParams(
         pulses=[jobs_pb2.ShockPoint(width_s=0.02, peak_dps2=5000)], repeats=400)}),
]


def modbus(station):
    c = ModbusTcpClient("127.0.0.1", port=station.port)
    assert c.connect(), f"cannot connect to {station.id}"
    return c


def mode(station):
    c = modbus(station)
    try:
        r = c.read_input_registers(MODE_REGISTER, 1, slave=1)
        assert not r.isError(), r
        return r.registers[0]
    finally:
        c.close()


def hold_blocks(station, seconds):
    hi, lo = struct.unpack(">HH", struct.pack(">f", seconds))
    c = modbus(station)
    try:
        assert not c.write_registers(DELAY_BLOCKS_S, [hi, lo], slave=1).isError()
    finally:
        c.close()


def assert_rest(station, what):
    """Mode 0 within REST_WITHIN_S of now (the job's final state was just seen), and the
    server's GetStation says so too."""
    deadline = time.time() + REST_WITHIN_S
    m = mode(station)
    while m != 0 and time.time() < deadline:
        time.sleep(0.05)
        m = mode(station)
    assert m == 0, f"{what}: table {station.id} in mode {m} {REST_WITHIN_S} s after the end"
    st = catalog.GetStation(catalog_pb2.GetStationRequest(station_id=station.id), metadata=op,
                            timeout=10)
    assert st.table_reachable and st.table_mode == "idle" and st.table_at_rest, (what, st)


lab = Lab(binary, stations=[rate, position, exciter, shock],
          tokens={"operator": "rest-operator-token", "admin": "rest-admin-token"},
          speed=20, prefix="gyrocal_rest_lab_",
          server_extra="[site]\nlatitude_deg = 52.3\n[retry]\nmax_attempts = 1\n")
try:
    lab.start()
    channel = grpc.insecure_channel(lab.address)
    grpc.channel_ready_future(channel).result(timeout=10)
    catalog = catalog_pb2_grpc.CatalogServiceStub(channel)
    jobs = jobs_pb2_grpc.JobServiceStub(channel)
    op = [("authorization", "Bearer rest-operator-token")]
    admin = [("authorization", "Bearer rest-admin-token")]
    channels = [catalog_pb2.Channel(name=n, unit=u) for n, u in
                [("out", "mV"), ("ax", "m/s^2"), ("ay", "m/s^2"), ("az", "m/s^2"),
                 ("gx", "deg/s"), ("gy", "deg/s"), ("gz", "deg/s")]]
    catalog.CreateDutModel(catalog_pb2.CreateDutModelRequest(model=catalog_pb2.DutModel(
        model_id="rest-unit", kind=catalog_pb2.DUT_KIND_IMU, channels=channels)),
        metadata=admin, timeout=10)
    dut = catalog.CreateDut(catalog_pb2.CreateDutRequest(model_id="rest-unit", serial="R1"),
                            metadata=op, timeout=10).dut_id
    n = 0

    def submit(type_name, params):
        global n
        n += 1
        spec = jobs_pb2.JobSpec(type=jobs_pb2.JobType.Value("JOB_TYPE_" + type_name.upper()),
                                dut_id=dut, **params)
        return jobs.SubmitJob(jobs_pb2.SubmitJobRequest(job=spec, request_id=f"rest-{pid}-{n}"),
                              metadata=op, timeout=10).job_id

    def get(job):
        return jobs.GetJob(jobs_pb2.GetJobRequest(job_id=job), metadata=op, timeout=10)

    def wait(job, until, what, timeout_s=90):
        deadline = time.time() + timeout_s
        j = get(job)
        while not until(j) and time.time() < deadline:
            time.sleep(0.05)
            j = get(job)
        assert until(j), f"{what}: job {job} is {jobs_pb2.JobState.Name(j.state)}: {j.message}"
        return j

    def running_and_moving(station, moves):
        """Running its first step; for a type that holds a motion (rate, position, sine), with
        the table in that motion (not idle, not stopping)."""
        return lambda j: (j.state == jobs_pb2.JOB_STATE_RUNNING and j.progress.step >= 1
                          and (not moves or mode(station) not in (0, 5)))

    for type_name, station, short, long in CASES:
        moves = type_name in ("rate_scale_factor", "multiposition", "frequency_response")
        # Completed.
        j = wait(submit(type_name, short), lambda j: j.state in FINAL, f"{type_name} completes")
        assert j.state == jobs_pb2.JOB_STATE_COMPLETED, (type_name, j.message)
        assert_rest(station, f"{type_name} completed")
        # Cancelled while it runs.
        job = submit(type_name, long)
        wait(job, running_and_moving(station, moves), f"{type_name} runs")
        jobs.CancelJob(jobs_pb2.CancelJobRequest(job_id=job, reason="test"), metadata=op,
                       timeout=10)
        j = wait(job, lambda j: j.state in FINAL, f"{type_name} is cancelled")
        assert j.state == jobs_pb2.JOB_STATE_CANCELLED, (type_name, j.message)
        assert_rest(station, f"{type_name} cancelled")
        # Failed while it runs: the station holds its blocks back, the window times out.
        job = submit(type_name, long)
        wait(job, running_and_moving(station, moves), f"{type_name} runs again")
        hold_blocks(station, 3600)
        try:
            j = wait(job, lambda j: j.state in FINAL, f"{type_name} fails")
        finally:
            hold_blocks(station, 0)
        assert j.state == jobs_pb2.JOB_STATE_FAILED, (type_name, j.message)
        assert "DEADLINE_EXCEEDED" in j.message, j.message
        assert_rest(station, f"{type_name} failed")
        print(f"{type_name}: completed, cancelled and failed, each with its table at rest")
except BaseException:
    for name in ("sim", "serve"):
        sys.stderr.write(f"--- gyrocal {name} ---\n{lab.log(name)[-6000:]}\n")
    raise
finally:
    lab.stop()
print("table at rest: ok")
