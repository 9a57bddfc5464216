#!/usr/bin/env bash
# The gRPC API as a contract for third-party clients: Python stubs generated from
# api/gyrocal/v1/*.proto with Debian's protoc and grpc_python_plugin import with Debian's
# python3-grpcio, and every service and method of docs/api.md is present.
# Usage: python_stubs.sh API_DIR
set -euo pipefail
api=$1
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
protoc -I "$api" --python_out="$out" --grpc_out="$out" \
  --plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin "$api"/gyrocal/v1/*.proto
cd "$out"
/usr/bin/python3 - <<'PY'
import importlib, sys
sys.path.insert(0, ".")
expected = {
    "catalog": ("CatalogService", ["CreateDutModel", "GetDutModel", "ListDutModels", "CreateDut",
                                   "GetDut", "ListDuts", "GetStation", "ListStations",
                                   "AddReferenceStandard", "ReviseSpecLimits"]),
    "jobs": ("JobService", ["SubmitJob", "SubmitPlan", "CancelJob", "GetJob", "ListJobs", "GetPlan",
                         "WatchJob"]),
    "results": ("ResultService", ["GetResult", "ListResults", "QueryTrend"]),
}
for mod, (service, methods) in expected.items():
    pb2 = importlib.import_module(f"gyrocal.v1.{mod}_pb2")
    grpc_mod = importlib.import_module(f"gyrocal.v1.{mod}_pb2_grpc")
    desc = pb2.DESCRIPTOR.services_by_name[service]
    names = [m.name for m in desc.methods]
    assert names == methods, (service, names)
    assert hasattr(grpc_mod, service + "Stub"), service
results = importlib.import_module("gyrocal.v1.results_pb2")
assert [m.name for m in results.DESCRIPTOR.services_by_name["AuditService"].methods] == ["VerifyRecords"]
jobs = importlib.import_module("gyrocal.v1.jobs_pb2")
# Enum numbers are part of the contract (add-only).
assert jobs.JOB_STATE_INTERRUPTED == 7 and jobs.JOB_TYPE_SHOCK_DELAY == 5
common = importlib.import_module("gyrocal.v1.common_pb2")
assert common.VERDICT_NOT_EVALUATED == 3 and common.VERDICT_CONDITIONAL_PASS == 4
assert common.VERDICT_CONDITIONAL_FAIL == 5 and common.DECISION_RULE_GUARD_BAND == 2
spec = jobs.JobSpec(type=jobs.JOB_TYPE_RATE_SCALE_FACTOR, dut_id="d1",
                    rate_scale_factor=jobs.RateScaleFactorParams(rates_dps=[10, 100]))
assert jobs.JobSpec.FromString(spec.SerializeToString()) == spec
print("python stubs ok")
PY
