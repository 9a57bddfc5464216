#!/usr/bin/python3
"""A third-party Modbus client written from docs/modbus-register-map.md alone (pymodbus,
struct) — no gyrocal code. It reads the identity and limits, commands a rate step, waits
until the table reports it settled, checks the status values, and stops the table, all
without claiming the table (version-1 behaviour). Then it claims the table under an owner
id (§9), checks that a second owner and an unclaimed client are refused, commands and
stops the table as the owner, and releases it.

Usage: third_party_client.py PORT   (exit 0 = every check passed; messages on stderr)
"""
import random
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


def f32_regs(v):
    return list(struct.unpack(">2H", struct.pack(">f", v)))


def u64_regs(v):
    return list(struct.unpack(">4H", struct.pack(">Q", v)))


def u64(regs):
    return struct.unpack(">Q", regs_to_bytes(regs))[0]


def exception_03(r):
    return r.isError() and getattr(r, "exception_code", None) == 3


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
    check(ident[1] >= 2, "map version 2 or later (the owner lease)")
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

    owner_lease(c, rate)
    c.close()
    print("ok: %s, %d axes, settled at %.6f deg/s" % (model, axes, measured), file=sys.stderr)


def lease_block(owner, heartbeat, command, lease_s):
    # Holding 25..32: owner id, lease heartbeat, lease command, lease time (f32).
    return u64_regs(owner) + [heartbeat & 0xFFFF, command] + f32_regs(lease_s)


def owner_lease(c, rate):
    owner = random.getrandbits(63) | 1
    other = owner ^ 0x5A5A
    check(len(lease_block(owner, 0, 1, 3.0)) == 8, "lease block length")
    # Claim: a new epoch starts, the status names the owner.
    beat = 1
    check(not c.write_registers(25, lease_block(owner, beat, 1, 3.0), slave=1).isError(), "claim")
    st = c.read_input_registers(200, 88, slave=1).registers
    check(u64(st[32:36]) == owner, "owner_id names us, got 0x%x" % u64(st[32:36]))
    left = f32(st[36:38])
    check(0 < left <= 3.0, "lease_left_s %.3f in (0, 3]" % left)
    check(st[6] == 0, "command_seq_ack restarts at 0 in a new epoch, got %d" % st[6])

    # A second owner cannot claim; a client sending under no owner id cannot command or beat.
    r = c.write_registers(25, lease_block(other, 1, 1, 3.0), slave=1)
    check(exception_03(r), "second owner's claim refused with exception 03: %s" % r)
    st = c.read_input_registers(200, 88, slave=1).registers
    check(u64(st[32:36]) == owner, "still our lease after the other claim")
    anon = [2, 0] + f64_regs(-rate) + f64_regs(0.0) + f64_regs(0.0) + [1]
    r = c.write_registers(10, anon, slave=1)
    check(exception_03(r), "unclaimed block refused with exception 03: %s" % r)
    st = c.read_input_registers(200, 88, slave=1).registers
    check(st[3] == 7, "command_result not_owner (7), got %d" % st[3])
    check(st[6] == 0, "the refused block left command_seq_ack alone")
    r = c.write_register(0, 12345, slave=1)
    check(exception_03(r), "register 0 heartbeat refused while owned: %s" % r)

    # The owner commands with its id after the block (10..28), seq from 1.
    block = [2, 0] + f64_regs(rate) + f64_regs(0.0) + f64_regs(0.0) + [1] + u64_regs(owner)
    check(len(block) == 19, "owned block length")
    check(not c.write_registers(10, block, slave=1).isError(), "owner's hold_rate accepted")
    st = c.read_input_registers(200, 88, slave=1).registers
    check(st[0] == 2 and st[6] == 1, "rate mode, command_seq_ack 1 (mode %d, ack %d)" % (st[0], st[6]))
    # Renewals with a changed heartbeat keep the lease (and the watchdog) fed.
    for _ in range(3):
        beat += 1
        w = c.write_registers(25, lease_block(owner, beat, 3, 3.0), slave=1)
        check(not w.isError(), "renew accepted: %s" % w)
    st = c.read_input_registers(200, 88, slave=1).registers
    check(st[0] == 2 and st[1] == 0, "still in rate mode without a fault (mode %d)" % st[0])

    stop = [5, 0] + [0] * 12 + [2] + u64_regs(owner)
    check(not c.write_registers(10, stop, slave=1).isError(), "owner's stop accepted")
    st = c.read_input_registers(200, 88, slave=1).registers
    check(st[0] in (0, 5) and st[6] == 2, "stopping after the stop (mode %d, ack %d)" % (st[0], st[6]))
    beat += 1
    check(not c.write_registers(25, lease_block(owner, beat, 2, 3.0), slave=1).isError(), "release")
    st = c.read_input_registers(200, 88, slave=1).registers
    check(u64(st[32:36]) == 0 and f32(st[36:38]) == 0, "released: owner_id and lease_left_s read 0")
    # Free again: a client without an owner id drives the table as in version 1.
    free = [5, 0] + [0] * 12 + [(st[6] + 1) & 0xFFFF or 1]
    check(not c.write_registers(10, free, slave=1).isError(), "unclaimed stop accepted once free")


if __name__ == "__main__":
    main()
