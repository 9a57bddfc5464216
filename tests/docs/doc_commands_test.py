#!/usr/bin/python3
"""Runs the shell commands the documentation gives, as a new user would paste them.

    doc_commands_test.py SOURCE_DIR BUILD_DIR [FILE.md ...] [--keep]

Every fenced block tagged `sh` (or `bash`, `shell`) in README.md and docs/*.md is run with
bash (-e, -o pipefail) in a scratch copy of the repository whose `build/` is BUILD_DIR, with
a fresh machine's PATH (/usr/local/bin:/usr/bin:/bin) and DDS pinned to loopback. A block
that exits non-zero fails the test. An HTML comment right before a block changes how it
runs:

    <!-- doc-test: skip — REASON -->             not run (counted; the reason is required)
    <!-- doc-test: background until "REGEX" -->  started in the background; the blocks after
                                                 it run once its output matches REGEX; it is
                                                 stopped (SIGTERM to its process group) when
                                                 the next background block starts or at the
                                                 end of the file
    <!-- doc-test: service -->                   a background block that starts the simulated
                                                 lab and `gyrocal serve`: ready once it printed
                                                 "listening on" and every station it could not
                                                 reach at startup has been reported reachable
    <!-- doc-test: needs-service -->             starts README.md's service block first (in
                                                 this file's scratch copy) unless a service
                                                 block of this file is running

So that runs in parallel never meet, the scratch copy's deploy/*.toml and every block use
free ports instead of the fixed ones of the simulated lab (15020-15023, 50051) and
per-run station ids; deploy/demo/plan.json is replaced by a plan with the same five job
types and short records, so that the README's client block finishes in seconds.
"""
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

LANGUAGES = {"sh", "bash", "shell"}
DIRECTIVE = re.compile(r"^<!--\s*doc-test:\s*(.*?)\s*-->$")
FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([^\s`]*)")
BLOCK_TIMEOUT_S = 120
READY_TIMEOUT_S = 60
LAB_PORTS = (15020, 15021, 15022, 15023, 50051)
LAB_STATIONS = ("rate_table", "position_table", "vibration_exciter", "shock_table")
# The value deploy/env.sh exports: no test may send DDS traffic off the host.
LOOPBACK_DDS = ('<General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>'
                '<AllowMulticast>false</AllowMulticast></General>'
                '<Discovery><ParticipantIndex>auto</ParticipantIndex></Discovery>')
# deploy/demo/plan.json with the same five job types and short records.
QUICK_PLAN = """{
  "jobs": [
    {"type": "JOB_TYPE_MULTIPOSITION",
     "multiposition": {"positions": 16, "dwell_s": 2, "settle_s": 0.5}},
    {"type": "JOB_TYPE_RATE_SCALE_FACTOR",
     "rate_scale_factor": {"rates_dps": [30, 100], "min_revolutions": 1, "channel": "gz"}},
    {"type": "JOB_TYPE_FREQUENCY_RESPONSE",
     "frequency_response": {"points": [{"frequency_hz": 10, "amplitude_deg": 1},
                                       {"frequency_hz": 40, "amplitude_deg": 0.5}],
                            "periods": 10, "channel": "gz"}},
    {"type": "JOB_TYPE_SHOCK_DELAY",
     "shock_delay": {"pulses": [{"width_s": 0.02, "peak_dps2": 5000}], "repeats": 1,
                     "channel": "gz"}},
    {"type": "JOB_TYPE_ALLAN_VARIANCE",
     "allan_variance": {"duration_s": 60, "taus": "octave", "channel": "gz"}}
  ]
}
"""


class Block:
    def __init__(self, path, line, lang, text, directive):
        self.path, self.line, self.lang, self.text, self.directive = (
            path, line, lang, text, directive)

    def where(self):
        return f"{self.path}:{self.line}"


def parse(path, rel):
    """The fenced blocks of a Markdown file, each with the directive right before it."""
    blocks = []
    lines = open(path, encoding="utf-8").read().split("\n")
    i = 0
    last_comment = None  # the directive of the last non-blank line, if it was one
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            stripped = lines[i].strip()
            if stripped:
                d = DIRECTIVE.match(stripped)
                last_comment = d.group(1) if d else None
            i += 1
            continue
        fence, lang, start = m.group(2), m.group(3).lower(), i + 1
        body = []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence):
            body.append(lines[i])
            i += 1
        blocks.append(Block(rel, start, lang, "\n".join(body) + "\n", last_comment))
        last_comment = None
        i += 1
    return blocks


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Rewriter:
    """Free ports and per-run station ids instead of the simulated lab's fixed ones."""

    def __init__(self):
        self.ports = {p: free_port() for p in LAB_PORTS}
        self.suffix = f"_doc{os.getpid()}"

    def ports_in(self, text):
        return re.sub(r"\b(%s)\b" % "|".join(map(str, LAB_PORTS)),
                      lambda m: str(self.ports[int(m.group(1))]), text)

    def toml(self, text):
        text = self.ports_in(text)
        return re.sub(r'^(\s*id\s*=\s*")(%s)(")' % "|".join(LAB_STATIONS),
                      lambda m: m.group(1) + m.group(2) + self.suffix + m.group(3), text,
                      flags=re.M)

    def block(self, text):
        text = self.ports_in(text)
        return re.sub(r"(--station\s+)(%s)\b" % "|".join(LAB_STATIONS),
                      lambda m: m.group(1) + m.group(2) + self.suffix, text)


def make_sandbox(source, build, rewriter):
    root = tempfile.mkdtemp(prefix="gyrocal-doctest-")
    for name in os.listdir(source):
        if name in ("build", "deploy", ".git") or name.startswith("build-"):
            continue
        os.symlink(os.path.join(source, name), os.path.join(root, name))
    os.symlink(build, os.path.join(root, "build"))
    shutil.copytree(os.path.join(source, "deploy"), os.path.join(root, "deploy"), symlinks=True)
    for dirpath, _, files in os.walk(os.path.join(root, "deploy")):
        for f in files:
            if f.endswith(".toml"):
                p = os.path.join(dirpath, f)
                text = open(p, encoding="utf-8").read()
                open(p, "w", encoding="utf-8").write(rewriter.toml(text))
    with open(os.path.join(root, "deploy", "demo", "plan.json"), "w", encoding="utf-8") as f:
        f.write(QUICK_PLAN)
    return root


def environment(root):
    env = {
        "PATH": "/usr/local/bin:/usr/bin:/bin",
        "HOME": os.environ.get("HOME", root),
        "LANG": "C.UTF-8",
        "TMPDIR": os.environ.get("TMPDIR", "/tmp"),
        "CYCLONEDDS_URI": os.environ.get("CYCLONEDDS_URI", LOOPBACK_DDS),
    }
    for k in ("CCACHE_DIR", "TERM"):
        if k in os.environ:
            env[k] = os.environ[k]
    return env


def tail(path, n=40):
    try:
        lines = open(path, encoding="utf-8", errors="replace").read().splitlines()
    except OSError:
        return ""
    return "\n".join(lines[-n:])


class Background:
    def __init__(self, block, root, env, script, log):
        self.block, self.log = block, log
        self.proc = subprocess.Popen(
            ["bash", "--noprofile", "--norc", "-e", "-o", "pipefail", script], cwd=root, env=env,
            stdout=open(log, "w"), stderr=subprocess.STDOUT, start_new_session=True)

    def wait_for(self, pattern, stations=False):
        deadline = time.time() + READY_TIMEOUT_S
        regex = re.compile(pattern)
        while time.time() < deadline:
            text = open(self.log, encoding="utf-8", errors="replace").read()
            if regex.search(text):
                if not stations:
                    return None
                pending = set(re.findall(r"station (\S+): cannot read capabilities", text))
                pending -= set(re.findall(r"gyrocal serve: station (\S+) \(", text))
                if not pending:
                    return None
            if self.proc.poll() is not None:
                return f"exited with status {self.proc.returncode} before it was ready"
            time.sleep(0.1)
        return f"not ready within {READY_TIMEOUT_S} s"

    def stop(self):
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        # Children the shell left behind (a `&` job whose parent already exited).
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


class Runner:
    def __init__(self, source, build, keep):
        self.source, self.build, self.keep = source, build, keep
        self.rewriter = Rewriter()
        self.ran = self.skipped = 0
        self.failures = []
        self.service_block = None

    def fail(self, block, why, log=None):
        msg = f"FAILED {block.where()}: {why}"
        if log:
            msg += "\n" + "\n".join("    " + l for l in tail(log).splitlines())
        print(msg, flush=True)
        self.failures.append(block.where())

    def run_file(self, rel, blocks):
        root = make_sandbox(self.source, self.build, self.rewriter)
        env = environment(root)
        background = None
        service_running = False
        try:
            for n, b in enumerate(blocks):
                if b.lang not in LANGUAGES:
                    if b.directive is not None:
                        self.fail(b, f"a doc-test directive on a '{b.lang or 'untagged'}' block")
                    continue
                d = b.directive or ""
                kind, arg = self.classify(b, d)
                if kind is None:
                    continue
                if kind == "skip":
                    self.skipped += 1
                    print(f"skipped {b.where()}: {arg}", flush=True)
                    continue
                if kind == "needs-service" and not service_running:
                    if background:
                        background.stop()
                    print(f"starting the service for {b.where()}", flush=True)
                    background = self.start_background(self.service_block, root, env, n,
                                                       "listening on", True)
                    if background is None:
                        self.fail(b, "the service it needs did not start")
                        continue
                    service_running = True
                if kind in ("background", "service"):
                    if background:
                        background.stop()
                    background = self.start_background(b, root, env, n, arg,
                                                       kind == "service")
                    service_running = background is not None and kind == "service"
                    if background is not None:
                        self.ran += 1
                    continue
                self.run_block(b, root, env, n)
        finally:
            if background:
                background.stop()
            if self.keep:
                print(f"kept {root}", flush=True)
            else:
                shutil.rmtree(root, ignore_errors=True)

    def classify(self, b, d):
        if not d:
            return "run", None
        if d.startswith("skip"):
            reason = d[4:].strip().lstrip("—–-:").strip()
            if not reason:
                self.fail(b, "a skipped block must say why (<!-- doc-test: skip — REASON -->)")
                return None, None
            return "skip", reason
        m = re.fullmatch(r'background until "(.+)"', d)
        if m:
            return "background", m.group(1)
        if d == "service":
            return "service", "listening on"
        if d == "needs-service":
            if self.service_block is None:
                self.fail(b, "needs-service, but README.md has no <!-- doc-test: service --> block")
                return None, None
            return "needs-service", None
        self.fail(b, f"unknown doc-test directive '{d}'")
        return None, None

    def script(self, b, root, n):
        path = os.path.join(root, f".doc-block-{n}.sh")
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.rewriter.block(b.text))
        return path

    def start_background(self, b, root, env, n, pattern, stations):
        log = os.path.join(root, f".doc-block-{n}.log")
        t0 = time.time()
        bg = Background(b, root, env, self.script(b, root, n), log)
        why = bg.wait_for(pattern, stations)
        if why:
            self.fail(b, f"background block {why}", log)
            bg.stop()
            return None
        print(f"ok {b.where()} (background, ready after {time.time() - t0:.1f} s)", flush=True)
        return bg

    def run_block(self, b, root, env, n):
        log = os.path.join(root, f".doc-block-{n}.log")
        t0 = time.time()
        with open(log, "w") as out:
            p = subprocess.Popen(
                ["bash", "--noprofile", "--norc", "-e", "-o", "pipefail", self.script(b, root, n)],
                cwd=root, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
            try:
                rc = p.wait(timeout=BLOCK_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
                rc = None
        try:
            os.killpg(p.pid, signal.SIGKILL)  # nothing a block started may outlive it
        except (ProcessLookupError, PermissionError):
            pass
        self.ran += 1
        if rc != 0:
            why = f"timed out after {BLOCK_TIMEOUT_S} s" if rc is None else f"exit status {rc}"
            self.fail(b, why, log)
            return
        print(f"ok {b.where()} ({time.time() - t0:.1f} s)", flush=True)


def main(argv):
    keep = "--keep" in argv
    args = [a for a in argv if a != "--keep"]
    if len(args) < 2:
        sys.exit(__doc__)
    source, build = os.path.realpath(args[0]), os.path.realpath(args[1])
    if not os.access(os.path.join(build, "cli", "gyrocal"), os.X_OK):
        sys.exit(f"no gyrocal binary in {build}/cli: build first")
    files = args[2:] or (["README.md"] + sorted(
        os.path.join("docs", f) for f in os.listdir(os.path.join(source, "docs"))
        if f.endswith(".md")))
    runner = Runner(source, build, keep)
    readme = parse(os.path.join(source, "README.md"), "README.md")
    services = [b for b in readme if b.directive == "service"]
    runner.service_block = services[0] if services else None
    total = 0
    for rel in files:
        blocks = parse(os.path.join(source, rel), rel)
        total += sum(1 for b in blocks if b.lang in LANGUAGES)
        runner.run_file(rel, blocks)
    print(f"doc commands: {total} shell blocks in {len(files)} files: {runner.ran} run, "
          f"{runner.skipped} skipped (marked), {len(runner.failures)} failed", flush=True)
    if total == 0:
        print("no shell blocks found: wrong SOURCE_DIR?")
        return 1
    return 1 if runner.failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
