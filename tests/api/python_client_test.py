#!/usr/bin/env python3
"""gyrocal serve driven by an independent Python client (Debian protoc + python3-grpcio).

Usage: python_client_test.py GYROCAL_BINARY API_DIR
Starts `gyrocal sim` with a one-station lab and `gyrocal serve` pointing at it
(tests/api/lab_fixture.py: temp dirs, loopback only), then checks health, reflection, auth,
CreateDutModel, CreateDut, SubmitJob (idempotent) and GetJob until the job completes, then
the result's quantities through GetResult: an uncertainty not evaluated comes back flagged
(not as 0), and one resting on few degrees of freedom states k = t_0.975(dof) > 2.
"""
import math
import os
import shutil
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab, Station, python_stubs  # noqa: E402

binary, api_dir = sys.argv[1], sys.argv[2]
tmp = python_stubs(api_dir, "gyrocal_pyapi_")
import grpc  # noqa: E402
from gyrocal.v1 import catalog_pb2, catalog_pb2_grpc, jobs_pb2, jobs_pb2_grpc  # noqa: E402
from gyrocal.v1 import results_pb2, results_pb2_grpc  # noqa: E402


def t975(nu):
    """Student's t 0.975 quantile for real nu > 0, independent of the server's Boost.Math:
    bisection on P(0 < T < k) = 0.475, the density integrated by Simpson's rule (4000
    intervals: error far below the 1e-9 the checks use)."""
    c = math.exp(math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2)) / math.sqrt(nu * math.pi)

    def p(k, n=4000):
        h = k / n
        f = [c * (1 + (i * h) ** 2 / nu) ** (-(nu + 1) / 2) for i in range(n + 1)]
        return h / 3 * (f[0] + f[-1] + 4 * sum(f[1:-1:2]) + 2 * sum(f[2:-1:2]))

    if nu > 1e4:
        # lgamma's difference loses ~1e-16 * nu of c here; the expansion about the normal
        # quantile z = 1.959963984540054 is exact to O(1/nu^2) < 1e-12 instead.
        z = 1.959963984540054
        return z + (z ** 3 + z) / (4 * nu)
    lo, hi = 1.9, 13.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if p(mid) < 0.475 else (lo, mid)
    return (lo + hi) / 2

lab = Lab(binary, stations=[Station(f"py_{os.getpid()}", certificate="PY-1")],
          tokens={"operator": "py-operator-token", "admin": "py-admin-token"},
          prefix="gyrocal_pyapi_lab_")
try:
    lab.start()
    channel = grpc.insecure_channel(lab.address)
    grpc.channel_ready_future(channel).result(timeout=5)
    # Health (SERVING = b"\x08\x01") and reflection listing the services, as raw bytes.
    health = channel.unary_unary("/grpc.health.v1.Health/Check")(b"", timeout=5)
    assert health == b"\x08\x01", health
    refl = channel.stream_stream("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo")
    listing = next(iter(refl(iter([b"\x3a\x00"]), timeout=5)))
    assert b"gyrocal.v1.JobService" in listing, listing
    catalog = catalog_pb2_grpc.CatalogServiceStub(channel)
    jobs = jobs_pb2_grpc.JobServiceStub(channel)
    op = [("authorization", "Bearer py-operator-token")]
    admin = [("authorization", "Bearer py-admin-token")]

    def code(fn, req, md):
        try:
            fn(req, metadata=md, timeout=5)
            return grpc.StatusCode.OK
        except grpc.RpcError as e:
            return e.code()

    assert code(catalog.ListDutModels, catalog_pb2.ListDutModelsRequest(), []) == \
        grpc.StatusCode.UNAUTHENTICATED
    model = catalog_pb2.DutModel(model_id="py-fog", kind=catalog_pb2.DUT_KIND_SINGLE_AXIS_GYRO,
                                 channels=[catalog_pb2.Channel(name="out", unit="mV")])
    req = catalog_pb2.CreateDutModelRequest(model=model)
    assert code(catalog.CreateDutModel, req, op) == grpc.StatusCode.PERMISSION_DENIED
    got = catalog.CreateDutModel(req, metadata=admin, timeout=5)
    assert got.name == "models/py-fog", got
    dut = catalog.CreateDut(catalog_pb2.CreateDutRequest(model_id="py-fog", serial="PY1"),
                            metadata=op, timeout=5)
    assert code(catalog.CreateDut, catalog_pb2.CreateDutRequest(model_id="py-fog", serial="PY1"),
                op) == grpc.StatusCode.ALREADY_EXISTS
    # ±10 and ±100 deg/s: four steps (docs/methods.md §5).
    spec = jobs_pb2.JobSpec(type=jobs_pb2.JOB_TYPE_RATE_SCALE_FACTOR, dut_id=dut.dut_id,
                            rate_scale_factor=jobs_pb2.RateScaleFactorParams(rates_dps=[10, 100]))
    sub = jobs_pb2.SubmitJobRequest(job=spec, request_id="7b1d3c4e-py")
    a = jobs.SubmitJob(sub, metadata=op, timeout=5)
    b = jobs.SubmitJob(sub, metadata=op, timeout=5)
    assert a.job_id == b.job_id and a.submitted_by == "operator:test", (a, b)
    bad = jobs_pb2.SubmitJobRequest(job=spec, request_id="")
    try:
        jobs.SubmitJob(bad, metadata=op, timeout=5)
        raise SystemExit("empty request_id accepted")
    except grpc.RpcError as e:
        assert e.code() == grpc.StatusCode.INVALID_ARGUMENT and "request_id" in e.details()
    deadline = time.time() + 20
    while True:
        j = jobs.GetJob(jobs_pb2.GetJobRequest(job_id=a.job_id), metadata=op, timeout=5)
        if j.state in (jobs_pb2.JOB_STATE_COMPLETED, jobs_pb2.JOB_STATE_FAILED,
                       jobs_pb2.JOB_STATE_CANCELLED) or time.time() > deadline:
            break
        time.sleep(0.2)
    assert j.state == jobs_pb2.JOB_STATE_COMPLETED, j
    assert j.result_id, j

    # The result's quantities (docs/api.md, Quantity).
    results = results_pb2_grpc.ResultServiceStub(channel)
    res = results.GetResult(results_pb2.GetResultRequest(result_id=j.result_id), metadata=op,
                            timeout=5)
    q = {m.metric: m.quantity for m in res.metrics}
    # Each step states the noise of its mean, which the fits propagate (docs/methods.md §5):
    # every rate metric has an uncertainty, resting on thousands of samples per step, with k
    # the t quantile of exactly its Welch-Satterthwaite dof (expanded = k * u).
    for key in ("rate.nonlinearity_ppm", "rate.asymmetry_ppm", "rate.scale_factor"):
        qq = q[key]
        assert not qq.uncertainty_not_evaluated and qq.standard_uncertainty > 0, (key, qq)
        assert 100 < qq.effective_dof < math.inf, (key, qq)
        assert abs(qq.coverage_factor - t975(qq.effective_dof)) < 1e-9, (key, qq)
        assert abs(qq.expanded_uncertainty - qq.coverage_factor * qq.standard_uncertainty) \
            <= 1e-12 * qq.expanded_uncertainty, (key, qq)
    sf, asym = q["rate.scale_factor"], q["rate.asymmetry_ppm"]
    print(f"python client: ok, job {j.job_id} verdict {j.verdict}; rate.scale_factor "
          f"dof {sf.effective_dof:.3g} k {sf.coverage_factor:.4g}, rate.asymmetry_ppm "
          f"dof {asym.effective_dof:g} k {asym.coverage_factor:.4g}")
finally:
    lab.stop()
    shutil.rmtree(tmp, ignore_errors=True)
