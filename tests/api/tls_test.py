#!/usr/bin/env python3
"""gyrocal serve over TLS: a self-signed certificate for 127.0.0.1 in the server config.

Usage: tls_test.py GYROCAL_BINARY
The client with the certificate as its root (--ca-cert) is served; a plaintext client and
a client trusting another root are refused (UNAVAILABLE: the handshake fails), exit 1.
"""
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_fixture import Lab  # noqa: E402

binary = sys.argv[1]


def gyrocal(lab, *args, ca=None):
    env = dict(lab.env, GYROCAL_SERVER=lab.address, GYROCAL_TOKEN="lab-operator-token")
    env.pop("GYROCAL_CA_CERT", None)
    extra = ["--ca-cert", ca] if ca else []
    return subprocess.run([binary, *args, *extra, "--timeout", "5"], capture_output=True,
                          text=True, env=env, timeout=30)


with Lab(binary, prefix="gyrocal_tls_", tls=True) as lab:
    assert "(TLS," in lab.log("serve"), lab.log("serve")
    ok = gyrocal(lab, "stations", ca=lab.ca_cert)
    assert ok.returncode == 0 and lab.stations[0].id in ok.stdout, (ok.stdout, ok.stderr)
    plain = gyrocal(lab, "stations")
    assert plain.returncode == 1 and "UNAVAILABLE" in plain.stderr, (plain.stdout, plain.stderr)
    # A root that did not sign the server's certificate.
    other = os.path.join(lab.tmp, "other.pem")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2",
                    "-subj", "/CN=other", "-keyout", os.path.join(lab.tmp, "other-key.pem"),
                    "-out", other], check=True, capture_output=True)
    wrong = gyrocal(lab, "stations", ca=other)
    assert wrong.returncode == 1 and "UNAVAILABLE" in wrong.stderr, (wrong.stdout, wrong.stderr)
print("tls: ok")
