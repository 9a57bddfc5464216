#!/usr/bin/python3
"""A third-party Modbus client written from docs/modbus-register-map.md alone (pymodbus,
struct) — no gyrocal code. It reads the identity and limits, commands a rate step, waits
until the table reports it settled, checks the status values, and stops the table.

Usage: third_party_client.py PORT   (exit 0 = every check passed; messages on stderr)
"""
import struct
import sys
import time

from pymodbus.client import ModbusTcpClient


def regs_to_bytes(regs):
    return b"".join(struct.pack(">H", r) for r in regs)


def f32(regs):  # ABCD: high word first, high byte first
    return struct.unpack(">f", regs_to_bytes(regs))[0]


def f64(regs):
    return struct.unpack(">d", regs_to_bytes(regs))[0]


def text(regs):
    return regs_to_bytes(regs).split(b"\0", 1)[0].decode("ascii")


def f64_regs(v):
    return list(struct.unpack(">4H", struct.pack(">d", v)))


def check(cond, what):
    if not cond:
        print("FAIL: " + what, file=sys.stderr)
        sys.exit(1)


def main():
    port = int(sys.argv[1])
    c = ModbusTcpClient("127.0.0.1", port=port)
    check(c.connect(), "connect")
    ident = c.read_input_registers(0, 64, slave=1).registers
    check(ident[0] == 0x4743, "magic 0x4743, got 0x%04X" % ident[0])
    check(ident[1] == 1, "map version 1")
    axes = ident[2]
    check(axes >= 1, "axis count")
    check(ident[3] & 0b10, "rate mode supported")
    model = text(ident[24:40])
    lim = c.read_input_registers(100, 96, slave=1).registers
    max_rate = f32(lim[0:2])
    max_accel = f32(lim[2:4])
    check(max_rate > 0 and max_accel > 0, "limits")

    st = c.read_input_registers(200, 88, slave=1).registers
    seq = (st[6] + 1) & 0xFFFF or 1
    rate = min(25.0, max_rate / 2)
    # Command block: holding 10..24 in one write-multiple request.
    block = [2, 0] + f64_regs(rate) + f64_regs(0.0) + f64_regs(0.0) + [seq]
    check(len(block) == 15, "block length")
    w = c.write_registers(10, block, slave=1)
    check(not w.isError(), "hold_rate accepted: %s" % w)

    beat = 0
    deadline = time.time() + 10
    settled = False
    while time.time() < deadline:
        beat = (beat + 1) & 0xFFFF
        c.write_register(0, beat, slave=1)  # heartbeat
        st = c.read_input_registers(200, 88, slave=1).registers
        if st[0] == 2 and st[2] & 1:
            settled = True
            break
        time.sleep(0.05)
    check(settled, "rate mode settled (mode=%d settled_bits=%d)" % (st[0], st[2]))
    check(st[6] == seq, "command_seq_ack = %d, expected %d" % (st[6], seq))
    check(st[7] == beat, "client_heartbeat_seen echoes the heartbeat")
    measured = f64(st[44:48])
    target = f64(st[48:52])
    check(abs(measured - rate) < 0.01, "axis 0 rate %.6f deg/s vs %.6f" % (measured, rate))
    check(target == rate, "axis 0 target")
    check(f64(st[8:12]) > 0, "station time advances")

    # Beyond the limit: the controller answers exception 03 and says why in register 203.
    bad = [2, 0] + f64_regs(max_rate * 2) + f64_regs(0.0) + f64_regs(0.0) + [(seq + 1) & 0xFFFF or 1]
    r = c.write_registers(10, bad, slave=1)
    check(r.isError() and getattr(r, "exception_code", None) == 3, "exception 03 for %s" % r)
    st = c.read_input_registers(200, 88, slave=1).registers
    check(st[3] == 3, "command_result out_of_limits (3), got %d" % st[3])

    stop = [5, 0] + [0] * 12 + [(seq + 2) & 0xFFFF or 1]
    check(not c.write_registers(10, stop, slave=1).isError(), "stop accepted")
    c.close()
    print("ok: %s, %d axes, settled at %.6f deg/s" % (model, axes, measured), file=sys.stderr)


if __name__ == "__main__":
    main()
