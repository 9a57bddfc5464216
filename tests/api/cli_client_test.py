#!/usr/bin/env python3
"""The gyrocal client verbs (docs/cli.md) against `gyrocal sim` + `gyrocal serve`.

Usage: cli_client_test.py GYROCAL_BINARY
Runs the binary's verbs as subprocesses and checks their output and exit codes: models,
duts, stations, submit (job and plan), watch, jobs list/get/cancel, result, trend, verify
--server, and the error contract (exit 2 for the caller's mistakes, 1 when unreachable).
"""
import csv
import io
import json
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab, Station, free_port  # noqa: E402

binary = sys.argv[1]
TOKENS = {"operator": "cli-operator-token", "qa": "cli-qa-token", "admin": "cli-admin-token"}
failures = []


def check(cond, what, out=None):
    if not cond:
        failures.append(what)
        print("FAILED:", what, file=sys.stderr)
        if out is not None:
            print(f"  exit {out.returncode}\n  stdout: {out.stdout}\n  stderr: {out.stderr}",
                  file=sys.stderr)
    return cond


def gyrocal(lab, role, *args, server=None, timeout=60):
    env = dict(os.environ)
    env.pop("GYROCAL_SERVER", None)
    env.pop("GYROCAL_TOKEN", None)
    cmd = [binary] + list(args) + ["--server", server or lab.address]
    if role:
        cmd += ["--token", TOKENS.get(role, role)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)


def ok(lab, role, *args, **kw):
    out = gyrocal(lab, role, *args, **kw)
    check(out.returncode == 0, f"exit 0 from {' '.join(args)}", out)
    return out


def field(out, name):
    m = re.search(rf"^{name}: (\S+)$", out.stdout, re.M)
    return m.group(1) if m else ""


def main():
    station = Station(f"cli_{os.getpid()}", job_types=("rate_scale_factor", "allan_variance"),
                      certificate="CLI-CERT-1")
    # A fixed server port, so that the address survives the restart at the end.
    with Lab(binary, stations=[station], tokens=TOKENS, prefix="gyrocal_cli_",
             server_port=free_port()) as lab:
        tmp = lab.tmp
        # Models: from flags (with limits that any sane gyro meets: its verdict is PASS) and
        # from a file.
        out = ok(lab, "admin", "models", "create", "--model-id", "cli-fog", "--kind", "gyro",
                 "--channel", "out:mV", "--manufacturer", "ACME",
                 "--limit", "rate.nonlinearity_ppm::1e9:ppm",
                 "--limit", "rate.scale_factor:::mV/(deg/s)")
        check("model_id: cli-fog" in out.stdout and "rate.nonlinearity_ppm" in out.stdout,
              "models create prints the model", out)
        with open(os.path.join(tmp, "model.json"), "w") as f:
            json.dump({"model_id": "cli-imu", "kind": "DUT_KIND_IMU",
                       "channels": [{"name": "gx", "unit": "deg/s"}],
                       "spec_limits": [{"metric": "rate.bias", "unit": "deg/s", "upper": 1,
                                        "decision_rule": "guard_band",
                                        "guard_band_multiple": 2}]}, f)
        out = ok(lab, "admin", "models", "create", "--file", os.path.join(tmp, "model.json"),
                 "--json")
        check(json.loads(out.stdout).get("model_id") == "cli-imu", "models create --file", out)
        out = ok(lab, "qa", "models", "list")
        check("cli-fog" in out.stdout and "cli-imu" in out.stdout, "models list", out)
        out = ok(lab, "qa", "models", "get", "cli-fog")
        check("manufacturer: ACME" in out.stdout and "channel: out [mV]" in out.stdout,
              "models get prints the stored manufacturer and channel with its unit", out)
        out = ok(lab, "qa", "models", "get", "cli-imu")
        check(re.search(r"^limit: rate\.bias \[-inf, 1\] deg/s guard_band r=2$", out.stdout, re.M)
              and re.search(r"^limits_revision: 1 \(\S+ by admin:test", out.stdout, re.M),
              "a model file's short decision rule; models get prints the rule and revision", out)
        out = gyrocal(lab, "admin", "models", "create", "--model-id", "x", "--kind", "gyro",
                      "--channel", "out:mV", "--limit", "rate.bias::1:mV:guarded")
        check(out.returncode == 2 and "simple_acceptance or guard_band" in out.stderr
              and len(out.stderr.strip().splitlines()) == 1,
              "an unknown decision rule in --limit: one line, exit 2", out)
        out = ok(lab, "qa", "models", "get", "cli-fog", "--json")
        got = json.loads(out.stdout)
        check(got.get("kind") == "DUT_KIND_SINGLE_AXIS_GYRO" and len(got["spec_limits"]) == 2,
              "models get --json", out)
        out = gyrocal(lab, "operator", "models", "create", "--model-id", "x", "--kind", "gyro",
                      "--channel", "out:mV")
        check(out.returncode == 2 and "PERMISSION_DENIED" in out.stderr,
              "operator creating a model: PERMISSION_DENIED, exit 2", out)

        # DUTs.
        out = ok(lab, "operator", "duts", "create", "--model", "cli-fog", "--serial", "SN-1")
        dut = field(out, "dut_id")
        check(dut.isdigit(), "duts create prints dut_id: N", out)
        out = gyrocal(lab, "operator", "duts", "create", "--model", "cli-fog", "--serial", "SN-1")
        check(out.returncode == 2 and "gyrocal: error: ALREADY_EXISTS:" in out.stderr
              and len(out.stderr.strip().splitlines()) == 1,
              "duplicate serial: one line ALREADY_EXISTS, exit 2", out)
        out = ok(lab, "operator", "duts", "list", "--model", "cli-fog", "--json")
        check([d["serial"] for d in json.loads(out.stdout)["duts"]] == ["SN-1"], "duts list", out)

        # Stations.
        out = ok(lab, "operator", "stations", "list")
        check(station.id in out.stdout and "CLI-CERT-1 due 2100-01-01" in out.stdout,
              "stations list shows the certificate", out)

        # Errors: wrong token, wrong role, unreachable server.
        out = gyrocal(lab, "not-a-token", "jobs", "list")
        check(out.returncode == 2 and "UNAUTHENTICATED" in out.stderr,
              "wrong token: UNAUTHENTICATED, exit 2", out)
        rate = '{"rates_dps":[100],"min_revolutions":1}'
        out = gyrocal(lab, "qa", "submit", "--dut", dut, "--type", "rate_scale_factor",
                      "--params", rate)
        check(out.returncode == 2 and "PERMISSION_DENIED" in out.stderr,
              "qa submitting: PERMISSION_DENIED, exit 2", out)
        dead = f"127.0.0.1:{free_port()}"
        out = gyrocal(lab, "operator", "jobs", "list", server=dead)
        check(out.returncode == 1 and "UNAVAILABLE" in out.stderr and dead in out.stderr,
              "unreachable server: UNAVAILABLE naming the address, exit 1", out)
        out = gyrocal(lab, "operator", "jobs", "list", "--ca-cert",
                      os.path.join(tmp, "no-such-ca.pem"))
        check(out.returncode == 2 and "--ca-cert" in out.stderr, "unreadable --ca-cert: exit 2",
              out)
        out = gyrocal(lab, "operator", "submit", "--dut", dut, "--type", "rate_scale_factor",
                      "--params", '{"rates_dps": "fast"}')
        check(out.returncode == 2 and "--params" in out.stderr, "bad --params: exit 2", out)

        # A job, a plan and a job to cancel, in this order on the one station (FIFO), so the
        # last one is still queued when it is cancelled.
        out = ok(lab, "operator", "submit", "--dut", dut, "--type", "rate_scale_factor",
                 "--params", rate)
        job = field(out, "job_id")
        request_id = field(out, "request_id")
        check(job.isdigit() and re.fullmatch(r"[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-"
                                             r"[89ab][0-9a-f]{3}-[0-9a-f]{12}", request_id),
              "submit prints job_id and a UUID v4 request_id", out)
        out = ok(lab, "operator", "submit", "--dut", dut, "--type", "rate_scale_factor",
                 "--params", rate, "--request-id", request_id)
        check(field(out, "job_id") == job, "submit with the same --request-id: same job", out)
        with open(os.path.join(tmp, "plan.json"), "w") as f:
            json.dump({"jobs": [
                {"type": "rate_scale_factor",
                 "rate_scale_factor": {"rates_dps": [50], "min_revolutions": 1}},
                {"type": "JOB_TYPE_RATE_SCALE_FACTOR",
                 "rate_scale_factor": {"rates_dps": [100, 200], "min_revolutions": 1}}]}, f)
        out = ok(lab, "operator", "submit", "--dut", dut, "--plan",
                 os.path.join(tmp, "plan.json"))
        plan = field(out, "plan_id")
        plan_jobs = re.findall(r"^job_id: (\d+) (\S+)$", out.stdout, re.M)
        check(plan and [t for _, t in plan_jobs] == ["rate_scale_factor", "rate_scale_factor"],
              "submit --plan prints plan_id and one line per job", out)
        out = ok(lab, "operator", "submit", "--dut", dut, "--type", "allan_variance",
                 "--params", '{"duration_s": 60}', "--json")
        victim = json.loads(out.stdout)["job_id"]
        out = ok(lab, "operator", "jobs", "cancel", victim, "--reason", "test")
        out = ok(lab, "operator", "jobs", "get", victim, "--json")
        check(json.loads(out.stdout)["state"] == "JOB_STATE_CANCELLED",
              "a queued job is cancelled", out)

        # Watch: the job, then the plan (exit 0: all COMPLETED), then the cancelled job (3).
        out = ok(lab, "operator", "watch", job)
        lines = out.stdout.strip().splitlines()
        check(lines and re.match(rf"\d\d:\d\d:\d\d job {job} rate_scale_factor COMPLETED",
                                 lines[-1]), "watch ends with the COMPLETED line", out)
        # The job may be running, analysing or already done when the watch starts.
        check(any(re.search(r" (RUNNING|ANALYZING) step ", ln) for ln in lines) or len(lines) == 1,
              "watch shows the steps", out)
        out = ok(lab, "operator", "watch", "--plan", plan)
        check(re.search(rf"^plan {re.escape(plan)}: verdict PASS \(2 completed, 0 failed",
                        out.stdout, re.M), "watch --plan prints the plan verdict", out)
        out = gyrocal(lab, "operator", "watch", victim)
        check(out.returncode == 3 and "CANCELLED" in out.stdout, "watch a cancelled job: 3", out)

        # Results.
        out = ok(lab, "qa", "result", "--job", job)
        for key in ("result_id", "serial", "model_id", "station_id", "reference_certificate",
                    "software_version", "raw_data_sha256", "created"):
            check(re.search(rf"^{key}: ", out.stdout, re.M), f"result shows {key}", out)
        check(field(out, "serial") == "SN-1" and "rate.scale_factor" in out.stdout
              and re.search(r"^verdict: (PASS|FAIL)$", out.stdout, re.M),
              "result human form: serial, metrics, verdict", out)
        # ±100 deg/s alone: the line passes through both steps, so the nonlinearity is 0
        # whatever the noise and its uncertainty is not evaluated; the table says so instead
        # of printing 0. K's is the steps' noise and the certificate (docs/methods.md §5).
        check(re.search(r"^rate\.nonlinearity_ppm +\S+ +not evaluated ", out.stdout, re.M)
              and not re.search(r"^rate\.scale_factor +\S+ +not evaluated ", out.stdout, re.M),
              "result: an uncertainty not evaluated reads 'not evaluated'", out)
        out = ok(lab, "qa", "result", "--job", job, "--json")
        res = json.loads(out.stdout)
        metrics = {m["metric"]: m for m in res.get("metrics", [])}
        check("rate.scale_factor" in metrics and res.get("verdict") == "VERDICT_PASS"
              and metrics["rate.nonlinearity_ppm"]["verdict"] == "VERDICT_PASS",
              "result --json: metrics and verdicts", out)
        out = ok(lab, "qa", "result", "--plan", plan, "--json")
        both = json.loads(out.stdout)
        check(both["plan"]["plan_id"] == plan and len(both["results"]) == 2,
              "result --plan --json: the plan and both results", out)

        # Trend: the three rate results of the model (the job and the plan's two).
        out = ok(lab, "qa", "trend", "--model", "cli-fog", "--metric", "rate.scale_factor",
                 "--csv")
        rows = list(csv.reader(io.StringIO(out.stdout)))
        check(rows and ",".join(rows[0]) ==
              "time,dut_id,serial,result_id,value,unit,standard_uncertainty,verdict,"
              "coverage_factor,effective_dof,uncertainty_not_evaluated",
              "trend --csv header: the first columns as ever, new ones at the end", out)
        check(len(rows) == 4 and all(r[2] == "SN-1" and float(r[4]) != 0 for r in rows[1:]),
              "trend --csv: one row per rate result", out)
        # Every one states the steps' noise (N − 1 dof per step of thousands of samples) and
        # the certificate (docs/methods.md §5): dof in the thousands, k just above 1.95996.
        flagged = [r for r in rows[1:] if r[10] == "1"]
        stated = [r for r in rows[1:] if r[10] == "0"]
        check(not flagged and len(stated) == 3
              and all(float(r[9]) >= 1000 and 1.95996 < float(r[8]) < 1.97 for r in stated),
              "trend --csv: not evaluated flagged, k and dof of the evaluated one", out)
        out = ok(lab, "qa", "trend", "--model", "cli-fog", "--metric", "rate.scale_factor")
        check(re.search(r"^n: 3$", out.stdout, re.M) and "std_dev:" in out.stdout,
              "trend table with statistics", out)

        # Revisable limits and a guard band (docs/cli.md "models revise-limits"): revision 2
        # holds the scale factor within ±1 % of this job's under a guard band of r = 1000.
        # The job judged against it runs two rate magnitudes, so u(K) is evaluated (from two
        # steps it is not, and a guard band then says NOT_EVALUATED, docs/methods.md §10).
        # u(K) is never below the certificate's relative 1e-5 (docs/methods.md §5, "Budget
        # of K") and k never below 1.96 (t_0.975 of any dof is at least the normal one), so
        # w = 1000·U >= 1000·1.96e-5·K = 1.96 % of K, wider than half the tolerance, which
        # leaves no PASS, while the same DUT's K lies far inside ±1 %: CONDITIONAL_PASS.
        k = metrics["rate.scale_factor"]["quantity"]["value"]
        guarded_limit = f"rate.scale_factor:{0.99 * k!r}:{1.01 * k!r}:mV/(deg/s):guard_band:1000"
        revise = ["models", "revise-limits", "cli-fog", "--limit", "rate.nonlinearity_ppm::1e9:ppm",
                  "--limit", guarded_limit]
        out = gyrocal(lab, "admin", *revise)
        check(out.returncode == 2 and "--reason" in out.stderr,
              "revise-limits without --reason: exit 2", out)
        out = gyrocal(lab, "operator", *revise, "--reason", "tighter")
        check(out.returncode == 2 and "PERMISSION_DENIED" in out.stderr,
              "an operator revising limits: PERMISSION_DENIED, exit 2", out)
        out = ok(lab, "admin", *revise, "--reason", "guard band after the audit",
                 "--base-revision", "1")
        check(re.search(r"^limits_revision: 2 \(\S+ by admin:test: guard band after the audit\)$",
                        out.stdout, re.M)
              and re.search(r"^limit: rate\.scale_factor \[\S+, \S+\] mV/\(deg/s\) "
                            r"guard_band r=1000$", out.stdout, re.M),
              "revise-limits prints the model at revision 2 with its rule", out)
        out = gyrocal(lab, "admin", *revise, "--reason", "again", "--base-revision", "1")
        check(out.returncode == 2 and "FAILED_PRECONDITION" in out.stderr,
              "revise-limits on a stale --base-revision: FAILED_PRECONDITION, exit 2", out)
        out = ok(lab, "qa", "models", "get", "cli-fog", "--revision", "1")
        check(re.search(r"^limits_revision: 1 ", out.stdout, re.M) and "guard_band" not in out.stdout,
              "models get --revision 1: the limits as created", out)
        out = ok(lab, "operator", "submit", "--dut", dut, "--type", "rate_scale_factor",
                 "--params", '{"rates_dps":[100,200],"min_revolutions":1}')
        guarded = field(out, "job_id")
        ok(lab, "operator", "watch", guarded)
        out = ok(lab, "qa", "result", "--job", guarded)
        check(field(out, "limits_revision") == "2"
              and re.search(r"^rate\.scale_factor .* CONDITIONAL_PASS +guard_band r=1000 w=\S+$",
                            out.stdout, re.M)
              and re.search(r"^verdict: CONDITIONAL_PASS$", out.stdout, re.M),
              "result: judged against revision 2, the rule and w beside the verdict", out)
        out = ok(lab, "qa", "result", "--job", job)
        check(field(out, "limits_revision") == "1"
              and re.search(r"^rate\.scale_factor .* PASS +simple_acceptance$", out.stdout, re.M),
              "the first result keeps revision 1 and its simple acceptance", out)

        # Job listing filters.
        out = ok(lab, "qa", "jobs", "list", "--plan", plan, "--json")
        check(len(json.loads(out.stdout)["jobs"]) == 2, "jobs list --plan", out)
        out = ok(lab, "qa", "jobs", "list", "--state", "cancelled", "--json")
        check([j["job_id"] for j in json.loads(out.stdout)["jobs"]] == [victim],
              "jobs list --state cancelled", out)
        out = ok(lab, "qa", "jobs", "list", "--state", "completed", "--limit", "2")
        check(len(out.stdout.strip().splitlines()) == 3, "jobs list --limit 2: header + 2", out)
        out = gyrocal(lab, "qa", "jobs", "list", "--state", "bogus")
        check(out.returncode == 2, "jobs list --state bogus: exit 2", out)

        # Records, through the server.
        out = ok(lab, "qa", "verify")
        check(re.search(r"^verify: .*all \d+ checks passed$", out.stdout, re.M),
              "verify --server", out)
        # A server restart under a watch: the stream ends UNAVAILABLE and watch reconnects and
        # follows the job to a final state. 3 revolutions at 10 deg/s are 108 simulated s per
        # direction: ~4 wall s at --speed 50, long enough to restart in. Whether the job then
        # resumes or fails is the engine's business (the table may have latched a heartbeat
        # fault meanwhile); the watch must report it with the matching exit status.
        out = ok(lab, "operator", "submit", "--dut", dut, "--type", "rate_scale_factor",
                 "--params", '{"rates_dps":[10],"min_revolutions":3}')
        slow = field(out, "job_id")
        watcher = subprocess.Popen([binary, "watch", slow, "--server", lab.address, "--token",
                                    TOKENS["operator"], "--reconnect-s", "20"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        first = watcher.stdout.readline()  # the stream is open
        lab.restart_serve()
        rest, err = watcher.communicate(timeout=40)
        final = re.search(rf"job {slow} rate_scale_factor (COMPLETED|FAILED)", rest)
        check(final and watcher.returncode == {"COMPLETED": 0, "FAILED": 3}[final.group(1)],
              f"watch follows the job across a server restart (exit {watcher.returncode}):\n"
              f"{first}{rest}{err}")
        print("across the restart the job ended", final.group(1) if final else "unknown")
        if failures:
            print("serve log:\n" + lab.log("serve"), file=sys.stderr)
    if failures:
        raise SystemExit(f"{len(failures)} check(s) failed")
    print("cli client: ok")


main()
