"""A simulated lab and a gyrocal server for the API tests, on loopback only.

    with Lab(binary, tokens={"operator": "tok-op-1234"}) as lab:
        lab.address   # "127.0.0.1:PORT" of `gyrocal serve`

Writes a lab file and a server file to a temp dir, starts `gyrocal sim` (free Modbus
ports, `--speed`) and `gyrocal serve` (temp data dir, `127.0.0.1:0`), waits for their
ready lines, keeps draining their output (kept for diagnostics), and on exit sends
SIGTERM (SIGKILL after 10 s) and removes the temp dir. The caller sources deploy/env.sh
or sets CYCLONEDDS_URI; when it is unset the fixture pins DDS to loopback itself.
"""
import os
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time

# The value deploy/env.sh exports.
LOOPBACK_DDS = ('<General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>'
                '<AllowMulticast>false</AllowMulticast></General>'
                '<Discovery><ParticipantIndex>auto</ParticipantIndex></Discovery>')


def python_stubs(api_dir, prefix):
    """Python stubs of the gyrocal.v1 protos (Debian's protoc and grpc_python_plugin) in a new
    temp dir, put first on sys.path so that `from gyrocal.v1 import ...` finds them; returns
    the dir (the caller removes it)."""
    import sys
    tmp = tempfile.mkdtemp(prefix=prefix)
    subprocess.run(["protoc", "-I", api_dir, f"--python_out={tmp}", f"--grpc_out={tmp}",
                    "--plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin"]
                   + [os.path.join(api_dir, "gyrocal/v1", f) for f in
                      ("common.proto", "catalog.proto", "jobs.proto", "results.proto")],
                   check=True)
    sys.path.insert(0, tmp)
    return tmp


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Station:
    """One simulated station, configured identically in the lab and the server file."""

    def __init__(self, sid, kind="rate_table", job_types=("rate_scale_factor",),
                 certificate="CERT-1", sample_rate_hz=200, block_samples=50, server_extra="",
                 dut_model=None):
        self.id, self.kind, self.job_types = sid, kind, list(job_types)
        # "gyro" (a single-axis FOG, dut.out in mV) or "imu" (a tactical IMU: dut.ax ... dut.gz,
        # the gyros in deg/s); None: the kind's usual DUT (a gyro on the single-axis tables).
        self.dut_model = dut_model
        self.certificate, self.port = certificate, free_port()
        self.sample_rate_hz, self.block_samples = sample_rate_hz, block_samples
        # More keys of the station's [[station]] table in the server file, e.g.
        # 'grating_pitch_deg = 0.1\n'.
        self.server_extra = server_extra

    def lab_toml(self):
        model = self.dut_model or ("gyro" if self.kind in ("rate_table", "vibration_exciter",
                                                            "shock_table") else "imu")
        dut = ('[station.dut]\nmodel = "gyro"\npreset = "fog-analog"\n' if model == "gyro"
               else '[station.dut]\nmodel = "imu"\npreset = "tactical"\n')
        return (f'[[station]]\nid = "{self.id}"\nkind = "{self.kind}"\nport = {self.port}\n'
                f'sample_rate_hz = {self.sample_rate_hz}\nblock_samples = {self.block_samples}\n'
                + dut + "\n")

    def server_toml(self):
        types = ", ".join(f'"{t}"' for t in self.job_types)
        return (f'[[station]]\nid = "{self.id}"\nkind = "{self.kind}"\n'
                f'modbus = "127.0.0.1:{self.port}"\njob_types = [{types}]\n'
                + self.server_extra +
                f'[station.certificate]\nnumber = "{self.certificate}"\nissuer = "lab"\n'
                'calibrated_on = 2020-01-01\ndue_on = 2100-01-01\n'
                'relative_uncertainty = 1e-5\n\n')


class Lab:
    def __init__(self, binary, stations=None, tokens=None, speed=50, prefix="gyrocal_lab_",
                 server_port=0, tls=False, server_extra="", seed=None):
        self.binary = binary
        self.stations = stations or [Station(f"st_{os.getpid()}")]
        # role -> token (8+ characters); the audit user is "<role>:test".
        self.tokens = tokens or {"operator": "lab-operator-token"}
        self.speed = speed
        # The simulator's --seed (None: its default).
        self.seed = seed
        # 0: ephemeral; a fixed port keeps the address across restart_serve().
        self.server_port = server_port
        # True: a self-signed certificate for 127.0.0.1 (openssl), served with TLS only;
        # clients verify it with self.ca_cert.
        self.tls = tls
        self.ca_cert = None
        # More tables of the server file, e.g. '[site]\nlatitude_deg = 52\n'.
        self.server_extra = server_extra
        self.tmp = tempfile.mkdtemp(prefix=prefix)
        self.data_dir = os.path.join(self.tmp, "data")
        self.address = None
        self.procs = []
        self.logs = {}
        self.env = dict(os.environ)
        self.env.setdefault("CYCLONEDDS_URI", LOOPBACK_DDS)

    def __enter__(self):
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc):
        self.stop()
        return False

    def start(self):
        lab = os.path.join(self.tmp, "lab.toml")
        with open(lab, "w") as f:
            f.write('[lab]\nname = "test"\n\n' + "".join(s.lab_toml() for s in self.stations))
        server = os.path.join(self.tmp, "server.toml")
        with open(server, "w") as f:
            f.write(f'[server]\naddress = "127.0.0.1:{self.server_port}"\n'
                    f'data_dir = "{self.data_dir}"\n')
            if self.tls:
                self.ca_cert = os.path.join(self.tmp, "cert.pem")
                subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes",
                                "-days", "2", "-subj", "/CN=127.0.0.1", "-addext",
                                "subjectAltName=IP:127.0.0.1", "-keyout",
                                os.path.join(self.tmp, "key.pem"), "-out", self.ca_cert],
                               check=True, capture_output=True)
                # Relative to the config file's folder (docs/server.md).
                f.write('tls_cert = "cert.pem"\ntls_key = "key.pem"\n')
            f.write("\n" + self.server_extra + "\n")
            for role, token in self.tokens.items():
                f.write(f'[[token]]\ntoken = "{token}"\nuser = "{role}:test"\nrole = "{role}"\n')
            f.write("\n" + "".join(s.server_toml() for s in self.stations))
        self.start_sim()
        self._start_serve()

    def start_sim(self):
        lab = os.path.join(self.tmp, "lab.toml")
        seed = [] if self.seed is None else ["--seed", str(self.seed)]
        self._start("sim", ["sim", "--config", lab, "--speed", str(self.speed)] + seed, r"ready")
        self.sim = self.procs[-1]

    def stop_sim(self):
        """SIGTERM the simulated lab (its stations stop answering Modbus)."""
        self.sim.send_signal(signal.SIGTERM)
        self.sim.wait(timeout=10)
        self.procs.remove(self.sim)

    def kill_serve(self):
        """SIGKILL the server (as a crash would) and reap it; a server that already died (a
        failpoint) is only reaped."""
        if self.serve.poll() is None:
            self.serve.kill()
        self.serve.wait(timeout=10)
        self.procs.remove(self.serve)

    def start_serve(self, env_extra=None):
        """Starts the server again on the same data directory, with more environment."""
        self._start_serve(env_extra)

    def _start_serve(self, env_extra=None):
        server = os.path.join(self.tmp, "server.toml")
        m = self._start("serve", ["serve", "--config", server], r"listening on (\S+)",
                        env_extra=env_extra)
        self.address = m.group(1)
        self.serve = self.procs[-1]

    def restart_serve(self):
        """SIGTERM the server, wait for it to exit, start it again on the same data directory."""
        self.serve.send_signal(signal.SIGTERM)
        self.serve.wait(timeout=10)
        self.procs.remove(self.serve)
        self._start_serve()

    def _start(self, name, args, pattern, timeout_s=15, env_extra=None):
        env = dict(self.env, **(env_extra or {}))
        p = subprocess.Popen([self.binary] + args, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, env=env)
        self.procs.append(p)
        log = self.logs.setdefault(name, [])
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            line = p.stdout.readline()
            if not line:
                break
            log.append(line)
            m = re.search(pattern, line)
            if m:
                # Keep reading so that a full pipe never blocks the process.
                threading.Thread(target=lambda: log.extend(p.stdout), daemon=True).start()
                return m
        raise RuntimeError(f"gyrocal {name} did not start (exit {p.poll()}):\n" + "".join(log))

    def stop(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        self.procs = []
        shutil.rmtree(self.tmp, ignore_errors=True)

    def log(self, name):
        return "".join(self.logs.get(name, []))

    def client(self, role, *args):
        """Runs a client verb of the binary against the server with `role`'s token."""
        env = dict(self.env, GYROCAL_SERVER=self.address, GYROCAL_TOKEN=self.tokens[role])
        return subprocess.run([self.binary, *args, "--timeout", "10"], capture_output=True,
                              text=True, env=env, timeout=60)

    def make_dut(self, model_id, serial):
        """A one-channel gyro model (admin token) and a DUT of it (operator); its dut_id."""
        out = self.client("admin", "models", "create", "--model-id", model_id, "--kind", "gyro",
                          "--channel", "out:mV")
        assert out.returncode == 0, out.stderr
        out = self.client("operator", "duts", "create", "--model", model_id, "--serial", serial)
        assert out.returncode == 0, out.stderr
        return next(l.split()[1] for l in out.stdout.splitlines() if l.startswith("dut_id:"))
