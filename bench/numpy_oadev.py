#!/usr/bin/python3
"""A straightforward numpy implementation of the same OADEV formula (docs/methods.md §1),
the baseline the CLI is compared with in docs/performance.md.

usage: numpy_oadev.py IN.npy RATE_HZ          (octave taus, prints tau adev)
"""
import sys
import time

import numpy as np


def oadev_octave(y, rate):
    x = np.concatenate(([0.0], np.cumsum(y - y.mean())))  # phase, in samples
    m_max = (len(x) - 1) // 2
    out = []
    m = 1
    while m <= m_max:
        d = x[2 * m:] - 2.0 * x[m:-m] + x[:-2 * m]
        out.append((m / rate, np.sqrt(np.dot(d, d) / (2.0 * m * m * len(d)))))
        m *= 2
    return out


def main():
    t0 = time.perf_counter()
    y = np.load(sys.argv[1])
    res = oadev_octave(y, float(sys.argv[2]))
    dt = time.perf_counter() - t0
    for tau, dev in res:
        print(f"{tau:.6g} {dev:.10e}")
    print(f"# numpy oadev: {len(y)} samples, {len(res)} taus, {dt:.3f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
