#!/usr/bin/env python3
"""Decodes a candump log (`candump -L`) of the TbT board protocol, version 1, with nothing but
hw/PROTOCOL.md: an independent reading of the wire format, to prove the frames on the bus are what
the document says. Written from the document, not from the codec.

    check_wire_format.py LOG --servos N --sensors M --mode classic|fd [--summary FILE.json]

Every frame is checked: an 11-bit id the document lists, the exact length for it in this layout,
the frame format (FD with the bit-rate switch for the segments in FD mode, classic otherwise),
every field in range, no reserved code (a signed field's most negative value), unused bits 0;
HELLOs against the layout, heartbeat sequences +1 and echoes of what the peer sent, state cycles
complete, back to back, their counters +1 modulo 16 (a log that begins or ends inside a cycle is
fine; a broken cycle is reported once). Frames are read in the order of their timestamps (see
main()). Exit 0 when the whole log is valid, 1 with every violation
listed (at most 50) otherwise, 2 on a bad command line.

--summary writes what was decoded (counts per message, the HELLOs, every distinct command, the
last state, the emergency-stop frames, faults, board status, frames and payload bytes per stream,
the time span) as JSON, for the test to compare with what the processes published. --window
FROM:TO (seconds of the log's clock) counts frames per stream only in that window.
"""
import argparse
import json
import math
import re
import sys

# §3: ids.
EMERGENCY_STOP, FAULT, HELLO_HOST, HELLO_BOARD = 0x000, 0x001, 0x008, 0x009
HEARTBEAT_HOST, HEARTBEAT_BOARD = 0x010, 0x011
JOINT_COMMAND, COMPLIANCE, STATE, BOARD_STATUS = 0x100, 0x120, 0x200, 0x300
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)

LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]+)(#|##)([0-9A-Fa-fR]*)\s*$")


class Bits:
    """Bit i of a byte string is (b[i // 8] >> (i % 8)) & 1; fields LSB first (§1). Held as one
    little-endian integer, so bit i is (value >> i) & 1."""

    def __init__(self, data, offset=0):
        self.value = int.from_bytes(bytes(data), "little") >> offset

    def bit(self, i):
        return (self.value >> i) & 1

    def unsigned(self, at, width):
        return (self.value >> at) & ((1 << width) - 1)

    def signed(self, at, width):
        """Two's complement; None for the reserved most negative code."""
        v = self.unsigned(at, width)
        if v == 1 << (width - 1):
            return None
        return v - (1 << width) if v & (1 << (width - 1)) else v


def fd_length(n):
    return next(length for length in FD_LENGTHS if length >= n)


class Layout:
    def __init__(self, servos, sensors, fd):
        self.n, self.m, self.fd = servos, sensors, fd
        self.capacity = 508 if fd else 60  # §5: stream bits per segment
        self.tactile_bits = 12 if fd else 8
        self.imu_at = 35 + 32 * servos
        self.skin_at = self.imu_at + 160
        self.state_bits = 195 + 32 * servos + self.tactile_bits * sensors
        self.command_bits = 21 * servos
        self.compliance_len = 1 + math.ceil(2 * servos / 8)

    def segments(self, bits):
        """Lengths of the segments of a stream of `bits` bits (§5)."""
        count = math.ceil(bits / self.capacity)
        full = 64 if self.fd else 8
        last_bits = 4 + bits - (count - 1) * self.capacity
        last = math.ceil(last_bits / 8)
        return [full] * (count - 1) + [fd_length(last) if self.fd else last]


class Checker:
    def __init__(self, layout):
        self.layout = layout
        self.errors = []
        self.frames = 0
        self.counts = {}
        self.window_counts = {}
        self.first_ts = None
        self.last_ts = None
        self.hellos = {"host": [], "board": []}
        self.heartbeats = {"host": [], "board": []}
        self.commands = []
        self.command_count = 0
        self.states = 0
        self.last_state = None
        self.board_times = []
        self.cycle = {"state": None, "command": None}
        self.partial = {STATE: None, JOINT_COMMAND: None}
        self.last_counter = {STATE: None, JOINT_COMMAND: None}
        self.broken = {STATE: False, JOINT_COMMAND: False}
        self.estops = []
        self.faults = []
        self.status = []
        self.compliance = []
        self.drops = 0

    def error(self, where, what):
        self.errors.append(f"{where}: {what}")

    def count(self, stream, length, ts, window):
        c = self.counts.setdefault(stream, [0, 0])
        c[0] += 1
        c[1] += length
        if window and window[0] <= ts <= window[1]:
            w = self.window_counts.setdefault(stream, [0, 0])
            w[0] += 1
            w[1] += length

    # ---- one frame --------------------------------------------------------------------------
    def frame(self, where, ts, can_id, fd, brs, data, window):
        lay = self.layout
        self.frames += 1
        if self.first_ts is None:
            self.first_ts = ts
        self.last_ts = ts
        seg_state = STATE <= can_id < STATE + 32
        seg_command = JOINT_COMMAND <= can_id < JOINT_COMMAND + 32
        segmented = seg_state or seg_command
        # §1: segments are FD frames (with the bit-rate switch) in FD mode, classic frames in
        # classic mode; every other message is a classic frame in both modes.
        if segmented and lay.fd:
            if not fd or not brs:
                self.error(where, f"segment 0x{can_id:03X} not an FD frame with bit-rate switch")
        elif fd:
            self.error(where, f"0x{can_id:03X} sent as an FD frame")
        if seg_state:
            self.segment(where, ts, STATE, can_id - STATE, data, window)
        elif seg_command:
            self.segment(where, ts, JOINT_COMMAND, can_id - JOINT_COMMAND, data, window)
        elif can_id in (HELLO_HOST, HELLO_BOARD):
            self.count("hello", len(data), ts, window)
            self.hello(where, can_id, data)
        elif can_id in (HEARTBEAT_HOST, HEARTBEAT_BOARD):
            self.count("heartbeat_host" if can_id == HEARTBEAT_HOST else "heartbeat_board",
                       len(data), ts, window)
            self.heartbeat(where, can_id, data)
        elif can_id == EMERGENCY_STOP:
            self.count("emergency_stop", len(data), ts, window)
            self.emergency_stop(where, data)
        elif can_id == FAULT:
            self.count("fault", len(data), ts, window)
            self.fault(where, data)
        elif can_id == COMPLIANCE:
            self.count("compliance", len(data), ts, window)
            self.compliance_frame(where, data)
        elif can_id == BOARD_STATUS:
            self.count("board_status", len(data), ts, window)
            self.board_status(where, data)
        else:
            self.count("unknown", len(data), ts, window)
            self.error(where, f"id 0x{can_id:03X} is not in the protocol")

    def exact(self, where, what, data, length):
        if len(data) != length:
            self.error(where, f"{what}: {len(data)} bytes, the document says {length}")
            return False
        return True

    def hello(self, where, can_id, data):
        if not self.exact(where, "HELLO", data, 8):
            return
        if data[0:2] != b"Tb" or data[2] != 1:
            self.error(where, f"HELLO magic/version {data[0:3].hex()}, expected 54 62 01")
            return
        role = "host" if can_id == HELLO_HOST else "board"
        if data[3] != (0 if role == "host" else 1):
            self.error(where, f"HELLO on 0x{can_id:03X} says role {data[3]}")
        h = {"version": data[2], "mode": data[4], "servos": data[5], "sensors": data[6],
             "rate_hz": data[7] * 10}
        lay = self.layout
        if (h["mode"], h["servos"], h["sensors"]) != (1 if lay.fd else 0, lay.n, lay.m):
            self.error(where, f"HELLO layout {h}, this log's layout is "
                              f"{'fd' if lay.fd else 'classic'}, {lay.n} servos, {lay.m} sensors")
        self.hellos[role].append(h)

    def heartbeat(self, where, can_id, data):
        if not self.exact(where, "HEARTBEAT", data, 8):
            return
        me, peer = ("host", "board") if can_id == HEARTBEAT_HOST else ("board", "host")
        seq = data[0] | data[1] << 8
        echo = data[2] | data[3] << 8
        uptime = int.from_bytes(data[4:8], "little")
        mine = self.heartbeats[me]
        if mine:
            last = mine[-1]
            # +1 per heartbeat; a sender that restarted starts again (its uptime drops).
            if uptime >= last["uptime_ms"] and seq != (last["seq"] + 1) & 0xFFFF:
                self.error(where, f"{me} heartbeat seq {seq} after {last['seq']}")
            if uptime >= last["uptime_ms"] and echo != last["echo"] and \
                    (echo - last["echo"]) & 0xFFFF >= 0x8000:
                self.error(where, f"{me} heartbeat echo went back: {echo} after {last['echo']}")
        seen = {h["seq"] for h in self.heartbeats[peer]}
        if seen and echo not in seen:
            self.error(where, f"{me} heartbeat echoes {echo}, a seq the {peer} never sent")
        mine.append({"seq": seq, "echo": echo, "uptime_ms": uptime})

    def emergency_stop(self, where, data):
        if not self.exact(where, "EMERGENCY_STOP", data, 4):
            return
        action, source, key = data[0], data[1], data[2] | data[3] << 8
        if action not in (1, 2) or source > 2:
            self.error(where, f"EMERGENCY_STOP action {action} source {source}")
        if action == 2 and key != 0x5AA5:
            self.error(where, f"RELEASE with key 0x{key:04X}, not 0x5AA5")
        self.estops.append({"action": "stop" if action == 1 else "release", "source": source,
                            "key": key})

    def fault(self, where, data):
        if not self.exact(where, "FAULT", data, 8):
            return
        code, servo, active, reserved = data[0], data[1], data[2], data[3]
        if not 1 <= code <= 12 or (servo != 0xFF and servo >= self.layout.n) or \
                active not in (0, 1) or reserved != 0:
            self.error(where, f"FAULT {data.hex()}")
        self.faults.append({"code": code, "servo": servo, "active": active == 1,
                            "detail": data[4] | data[5] << 8, "count": data[6] | data[7] << 8})

    def compliance_frame(self, where, data):
        lay = self.layout
        if not self.exact(where, "COMPLIANCE", data, lay.compliance_len):
            return
        bits = Bits(data, 8)
        modes = [bits.unsigned(2 * i, 2) for i in range(lay.n)]
        if 3 in modes:
            self.error(where, f"COMPLIANCE mode 3 (reserved) in {data.hex()}")
        if bits.value >> (2 * lay.n):
            self.error(where, "COMPLIANCE: unused bits set")
        entry = {"seq": data[0], "modes": "".join("PCT?"[m] for m in modes)}
        if not self.compliance or self.compliance[-1] != entry:
            self.compliance.append(entry)

    def board_status(self, where, data):
        if not self.exact(where, "BOARD_STATUS", data, 8):
            return
        mode, fault = data[0], data[1]
        if mode > 4 or fault > 12:
            self.error(where, f"BOARD_STATUS mode {mode} fault {fault}")
        entry = {"mode": ["idle", "running", "holding", "estop", "fault"][min(mode, 4)],
                 "active_fault": fault, "fault_count": data[2] | data[3] << 8,
                 "rx_rejected": data[4] | data[5] << 8, "supply_v": data[6] / 10,
                 "temperature_c": data[7] - 256 if data[7] > 127 else data[7]}
        if not self.status or {k: v for k, v in self.status[-1].items() if k != "frames"} != entry:
            self.status.append(dict(entry, frames=0))
        self.status[-1]["frames"] += 1

    # ---- segmented streams (§5) -------------------------------------------------------------
    def segment(self, where, ts, base, k, data, window):
        lay = self.layout
        name = "state" if base == STATE else "joint_command"
        bits = lay.state_bits if base == STATE else lay.command_bits
        lengths = lay.segments(bits)
        self.count(name, len(data), ts, window)
        if k >= len(lengths):
            self.error(where, f"{name} segment {k}: the layout has {len(lengths)}")
            return
        if len(data) != lengths[k]:
            self.error(where, f"{name} segment {k}: {len(data)} bytes, the document says "
                              f"{lengths[k]}")
            return
        counter = data[0] & 0x0F
        p = self.partial[base]
        if k != 0 and p is None and (self.last_counter[base] is None or self.broken[base]):
            return  # the log began in the middle of a cycle, or this cycle is reported already
        if k == 0:
            self.broken[base] = False
            if p is not None:
                self.error(where, f"{name} cycle {p['counter']} left with segments "
                                  f"{len(p['segments'])} of {len(lengths)}")
            last = self.last_counter[base]
            if last is not None and counter != (last + 1) % 16:
                self.error(where, f"{name} cycle counter {counter} after {last}")
            self.partial[base] = p = {"counter": counter, "segments": []}
        elif p is None or len(p["segments"]) != k:
            # Sent back to back by one sender: nothing of another cycle in between.
            self.error(where, f"{name} segment {k} out of order")
            self.drop(base, counter)
            return
        elif counter != p["counter"]:
            self.error(where, f"{name} segment {k} of cycle {counter} inside cycle {p['counter']}")
            self.drop(base, p["counter"])
            return
        p["segments"].append(data)
        if len(p["segments"]) < len(lengths):
            return
        self.partial[base] = None
        self.last_counter[base] = counter
        stream = self.join(p["segments"], bits, where, name)
        if base == STATE:
            self.state(where, stream)
        else:
            self.command(where, stream)

    def drop(self, base, counter):
        """A cycle reported broken: the rest of it is not reported again."""
        self.partial[base] = None
        self.broken[base] = True
        self.last_counter[base] = counter

    def join(self, segments, bits, where, name):
        """The stream's bits from payload bit 4 on; unused bits after the stream must be 0."""
        cap = self.layout.capacity
        value = 0
        for k, seg in enumerate(segments):
            value |= (Bits(seg, 4).value & ((1 << cap) - 1)) << (k * cap)
        if value >> bits:
            self.error(where, f"{name}: unused bits after the stream are not 0")
        stream = Bits(b"")
        stream.value = value & ((1 << bits) - 1)
        return stream

    def field(self, where, what, bits, at, width, lsb):
        v = bits.signed(at, width)
        if v is None:
            self.error(where, f"{what}: the reserved code")
            return math.nan
        return v * lsb

    def state(self, where, s):
        lay = self.layout
        self.states += 1
        st = {"pedal": s.bit(0), "estop": s.bit(1), "fault": s.bit(2),
              "board_time_us": s.unsigned(3, 32), "position": [], "velocity": [], "load": []}
        for i in range(lay.n):
            at = 35 + 32 * i
            st["position"].append(self.field(where, f"servo {i} position", s, at, 14, 4e-4))
            st["velocity"].append(self.field(where, f"servo {i} velocity", s, at + 14, 10, 0.02))
            st["load"].append(self.field(where, f"servo {i} load", s, at + 24, 8, 0.02))
        i0 = lay.imu_at
        q = [self.field(where, "orientation", s, i0 + 16 * k, 16, 1 / 32767) for k in range(4)]
        st["orientation"] = q
        st["angular_velocity"] = [self.field(where, "angular velocity", s, i0 + 64 + 16 * k, 16,
                                             1e-3) for k in range(3)]
        st["linear_acceleration"] = [self.field(where, "acceleration", s, i0 + 112 + 16 * k, 16,
                                                5e-3) for k in range(3)]
        norm = math.sqrt(sum(x * x for x in q))
        if not 0.9 <= norm <= 1.1:
            self.error(where, f"orientation norm {norm:.4f} outside [0.9, 1.1]")
        full = (1 << lay.tactile_bits) - 1
        st["pressure"] = [s.unsigned(lay.skin_at + lay.tactile_bits * j, lay.tactile_bits) / full
                          for j in range(lay.m)]
        self.board_times.append(st["board_time_us"])
        self.last_state = st

    def command(self, where, s):
        lay = self.layout
        self.command_count += 1
        targets, speeds = [], []
        for i in range(lay.n):
            targets.append(self.field(where, f"servo {i} target", s, 21 * i, 14, 4e-4))
            speeds.append(s.unsigned(21 * i + 14, 7) * 0.05)  # 0 = the servo's own limit
        entry = {"target": targets, "max_speed": speeds}
        if not self.commands or self.commands[-1] != entry:
            self.commands.append(entry)

    def finish(self):
        for base, p in self.partial.items():
            if p is not None:
                # The log may end in the middle of a cycle (candump stopped then): not an error.
                self.partial[base] = None
        hb = self.heartbeats
        return {
            "frames": self.frames, "drops": self.drops,
            "span_s": (self.last_ts - self.first_ts) if self.frames else 0.0,
            "streams": {k: {"frames": v[0], "payload_bytes": v[1]} for k, v in self.counts.items()},
            "window_streams": {k: {"frames": v[0], "payload_bytes": v[1]}
                               for k, v in self.window_counts.items()},
            "hello_host": self.hellos["host"], "hello_board": self.hellos["board"],
            "heartbeats_host": len(hb["host"]), "heartbeats_board": len(hb["board"]),
            "states": self.states, "last_state": self.last_state,
            "board_time_steps_us": sorted({(b - a) & 0xFFFFFFFF for a, b in
                                           zip(self.board_times, self.board_times[1:])}),
            "joint_commands": self.command_count, "distinct_commands": self.commands,
            "compliance": self.compliance, "emergency_stop": self.estops, "faults": self.faults,
            "board_status": self.status,
        }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("log")
    ap.add_argument("--servos", type=int, required=True)
    ap.add_argument("--sensors", type=int, required=True)
    ap.add_argument("--mode", choices=("classic", "fd"), required=True)
    ap.add_argument("--summary")
    ap.add_argument("--window", help="FROM:TO, seconds of the log's clock")
    a = ap.parse_args()
    window = tuple(float(x) for x in a.window.split(":")) if a.window else None
    c = Checker(Layout(a.servos, a.sensors, a.mode == "fd"))
    frames = []
    with open(a.log, encoding="ascii", errors="replace") as f:
        for number, line in enumerate(f, 1):
            where = f"{a.log}:{number}"
            line = line.strip()
            if not line:
                continue
            if line.startswith("DROPCOUNT"):
                c.drops += 1
                c.error(where, "candump dropped frames: the log is not the whole traffic")
                continue
            m = LINE.match(line)
            if not m:
                c.error(where, f"not a candump -L line: {line[:80]}")
                continue
            ts, _, ident, sep, payload = m.groups()
            if len(ident) != 3:
                c.error(where, f"an extended (29-bit) id {ident}: the protocol has 11-bit ids only")
                continue
            if payload == "R" or payload.startswith("R"):
                c.error(where, f"a remote frame on 0x{ident}")
                continue
            fd = sep == "##"
            brs = False
            if fd:
                flags, payload = int(payload[0], 16), payload[1:]
                brs = bool(flags & 0x1)
            if len(payload) % 2:
                c.error(where, f"odd payload {payload}")
                continue
            data = bytes.fromhex(payload)
            if (not fd and len(data) > 8) or (fd and len(data) not in FD_LENGTHS):
                c.error(where, f"a length of {len(data)} bytes the frame format cannot have")
                continue
            frames.append((float(ts), where, int(ident, 16), fd, brs, data))
    # In the order of their timestamps, not of the log's lines: on a machine with several CPUs the
    # kernel hands two senders' frames to candump out of order (a host heartbeat echoing the
    # board's seq 299 was logged 4 ms before, and two lines above, the board's heartbeat 299 it
    # answered). One sender's frames keep their order (a stable sort).
    frames.sort(key=lambda f: f[0])
    for ts, where, ident, fd, brs, data in frames:
        c.frame(where, ts, ident, fd, brs, data, window)
    summary = c.finish()
    if a.summary:
        with open(a.summary, "w") as f:
            json.dump(summary, f, indent=1)
    print(f"check_wire_format: {c.frames} frames, {summary['states']} states, "
          f"{summary['joint_commands']} joint commands, {len(c.errors)} violations")
    for e in c.errors[:50]:
        print("  " + e)
    if c.frames == 0:
        print("check_wire_format: the log holds no frame")
        return 1
    return 1 if c.errors else 0


if __name__ == "__main__":
    sys.exit(main())
