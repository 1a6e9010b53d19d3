"""softmpc.bridge: the served loop's wire protocol from Python (docs/realtime.md), with pyzmq.

The few lines a lab writes to put its own arm behind `softmpc serve`: a PlantBridge takes the
plant server's place (it binds the measurement and command endpoints and writes the endpoints
file `softmpc serve --endpoints-file` reads); the lab's motion-capture driver calls
publish_measurement() at its rate, its valve driver applies what receive_command() returns.

    bridge = PlantBridge(endpoints_file="ep.json")
    while True:
        bridge.publish_measurement(frames, pressures)      # 4x4 world poses, Pa
        cmd = bridge.receive_command(timeout_s=0.01)       # the newest accepted, or None
        if cmd is not None:
            valves.apply(cmd.chamber_pressures)
        elif bridge.command_age_s() > 0.25:                # the valve driver's watchdog
            valves.apply(safe_pressures)

The layout is realtime/wire.h's, byte for byte: a 48-byte little-endian header (magic "SMPC",
version, type, session, payload length, sequence, capture and send times in CLOCK_MONOTONIC ns,
CRC-32 of the message with its crc field zero), then the payload. Messages with a bad checksum,
magic, version, type or length, or a sequence not newer than the last accepted one of the
sender's session, are refused and counted (Receiver.counters), never returned. Only the standard
library, numpy and pyzmq (Debian: python3-zmq) are needed: this file can be copied on its own.
"""
import json
import os
import random
import struct
import time
import zlib
from types import SimpleNamespace

import numpy as np
import zmq

MAGIC = 0x43504D53  # b"SMPC"
VERSION = 1
MEASUREMENT, COMMAND = 1, 2
HOLD = 1  # command flag: the controller's watchdog holds its last command
_HEADER = struct.Struct("<IHHIIQqqII")
HEADER_BYTES = _HEADER.size  # 48
_CRC_AT = 40
MAX_FRAMES, MAX_CHAMBERS, MAX_Q = 64, 64, 256


class WireError(ValueError):
    """A refused message; .status is the C++ decoder's name (bad_checksum, stale, ...)."""

    def __init__(self, status):
        super().__init__(status)
        self.status = status


def monotonic_ns():
    """CLOCK_MONOTONIC (ns): the clock of every capture and send time on the wire."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def _seal(header_fields, payload):
    msg = bytearray(_HEADER.pack(*header_fields) + payload)
    struct.pack_into("<I", msg, _CRC_AT, zlib.crc32(bytes(msg)) & 0xFFFFFFFF)
    return bytes(msg)


def encode(msg_type, session, sequence, capture_ns, send_ns, payload):
    """A message as bytes: the header (msg_type MEASUREMENT or COMMAND, the sender's session,
    its sequence number, capture_ns and send_ns in CLOCK_MONOTONIC ns, the CRC-32) and the
    payload bytes (measurement_payload() or command_payload())."""
    return _seal((MAGIC, VERSION, msg_type, session, len(payload), sequence, capture_ns, send_ns,
                  0, 0), payload)


def decode_header(data):
    """The header of the message `data` (bytes) as a namespace: type, session, sequence,
    capture_ns, send_ns. Raises WireError as realtime/wire.h DecodeHeader refuses (too_short,
    bad_magic, bad_version, bad_checksum, bad_type, bad_length)."""
    if len(data) < HEADER_BYTES:
        raise WireError("too_short")
    (magic, version, msg_type, session, payload_len, sequence, capture_ns, send_ns, crc,
     _) = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise WireError("bad_magic")
    if version != VERSION:
        raise WireError("bad_version")
    zeroed = bytearray(data)
    zeroed[_CRC_AT:_CRC_AT + 4] = b"\0\0\0\0"
    if zlib.crc32(bytes(zeroed)) & 0xFFFFFFFF != crc:
        raise WireError("bad_checksum")
    if msg_type not in (MEASUREMENT, COMMAND):
        raise WireError("bad_type")
    if payload_len != len(data) - HEADER_BYTES:
        raise WireError("bad_length")
    return SimpleNamespace(type=msg_type, session=session, sequence=sequence,
                           capture_ns=capture_ns, send_ns=send_ns)


def _quaternion(r):
    """(w, x, y, z) of a rotation matrix."""
    t = np.trace(r)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        return (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s)
    i = int(np.argmax(np.diag(r)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[0] = (r[k, j] - r[j, k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (r[j, i] + r[i, j]) / s
    q[1 + k] = (r[k, i] + r[i, k]) / s
    return tuple(q)


def _rotation(w, x, y, z):
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def measurement_payload(frames, pressures, plant_time_s=0.0, q_true=None, dq_true=None,
                        tip_true=None, contacts=0):
    """A measurement's payload bytes. frames: 4x4 world poses (m; base first, the tip last);
    pressures: the measured chamber pressures (Pa); plant_time_s: the plant's time (s); q_true,
    dq_true, tip_true, contacts: the plant's truth if known (rad, rad/s, m, a count), for the
    controller's logs."""
    frames = [np.asarray(f, dtype=float) for f in frames]
    p = np.asarray(pressures, dtype=float).ravel()
    q = np.zeros(0) if q_true is None else np.asarray(q_true, dtype=float).ravel()
    dq = np.zeros(len(q)) if dq_true is None else np.asarray(dq_true, dtype=float).ravel()
    tip = (np.full(3, np.nan) if tip_true is None else np.asarray(tip_true, dtype=float).ravel())
    out = [struct.pack("<dIIII", plant_time_s, len(frames), len(p), len(q), contacts),
           struct.pack("<3d", *tip)]
    for f in frames:
        out.append(struct.pack("<7d", *f[:3, 3], *_quaternion(f[:3, :3])))
    out.append(p.astype("<f8").tobytes())
    out.append(q.astype("<f8").tobytes())
    out.append(dq.astype("<f8").tobytes())
    return b"".join(out)


def decode_measurement(data):
    """The measurement message `data` (bytes) as decode_header()'s namespace with .measurement:
    plant_time_s (s), frames (4x4, m), chamber_pressures (Pa), q_true (rad), dq_true (rad/s),
    tip_true (m), contacts. Raises WireError (wrong_type, bad_length, or the header's)."""
    h = decode_header(data)
    if h.type != MEASUREMENT:
        raise WireError("wrong_type")
    body = data[HEADER_BYTES:]
    if len(body) < 48:
        raise WireError("bad_length")
    plant_time_s, nf, nc, nq, contacts = struct.unpack_from("<dIIII", body)
    if nf > MAX_FRAMES or nc > MAX_CHAMBERS or nq > MAX_Q or \
            len(body) != 48 + 8 * (7 * nf + nc + 2 * nq):
        raise WireError("bad_length")
    tip = np.array(struct.unpack_from("<3d", body, 24))
    at = 48
    frames = []
    for _ in range(nf):
        x, y, z, qw, qx, qy, qz = struct.unpack_from("<7d", body, at)
        at += 56
        f = np.eye(4)
        f[:3, :3] = _rotation(qw, qx, qy, qz)
        f[:3, 3] = (x, y, z)
        frames.append(f)
    values = np.frombuffer(body, dtype="<f8", offset=at, count=nc + 2 * nq)
    h.measurement = SimpleNamespace(plant_time_s=plant_time_s, frames=frames,
                                    chamber_pressures=values[:nc].copy(),
                                    q_true=values[nc:nc + nq].copy(),
                                    dq_true=values[nc + nq:].copy(), tip_true=tip,
                                    contacts=contacts)
    return h


def command_payload(pressures, measurement_seq=0, flags=0):
    """A command's payload bytes: the chamber pressures (Pa), the sequence number of the
    measurement it answers (measurement_seq) and flags (HOLD: the controller's watchdog holds)."""
    p = np.asarray(pressures, dtype=float).ravel()
    return struct.pack("<QII", measurement_seq, flags, len(p)) + p.astype("<f8").tobytes()


def decode_command(data):
    """The command message `data` (bytes) as decode_header()'s namespace with .command:
    measurement_seq, flags, hold, chamber_pressures (Pa). Raises WireError (wrong_type,
    bad_length, or the header's)."""
    h = decode_header(data)
    if h.type != COMMAND:
        raise WireError("wrong_type")
    body = data[HEADER_BYTES:]
    if len(body) < 16:
        raise WireError("bad_length")
    measurement_seq, flags, nc = struct.unpack_from("<QII", body)
    if nc > MAX_CHAMBERS or len(body) != 16 + 8 * nc:
        raise WireError("bad_length")
    h.command = SimpleNamespace(measurement_seq=measurement_seq, flags=flags,
                                hold=bool(flags & HOLD),
                                chamber_pressures=np.frombuffer(body, "<f8", nc, 16).copy())
    return h


class Receiver:
    """One stream's receiving end, as realtime/wire.h's Receiver: accept() returns the decoded
    message only if it is well formed and newer than every one accepted from its sender's
    session, else raises WireError; every message is counted once in `counters`. decode:
    decode_measurement or decode_command."""

    def __init__(self, decode):
        self._decode = decode
        self._session = None
        self.last_sequence = 0
        self.counters = {"received": 0, "accepted": 0, "gaps": 0, "sessions": 0}

    def accept(self, data):
        """The decoded message `data` (bytes) if it is well formed and newer than the last one
        accepted from its sender's session; else raises WireError (its .status counted)."""
        self.counters["received"] += 1
        try:
            h = self._decode(data)
            if h.session != self._session:
                self._session, self.last_sequence = h.session, 0
                self.counters["sessions"] += 1
            if h.sequence <= self.last_sequence:
                raise WireError("stale")
        except WireError as e:
            self.counters[e.status] = self.counters.get(e.status, 0) + 1
            raise
        if self.last_sequence > 0:
            self.counters["gaps"] += h.sequence - self.last_sequence - 1
        self.last_sequence = h.sequence
        self.counters["accepted"] += 1
        return h


def _session():
    return random.randint(1, 0xFFFFFFFF)


class PlantBridge:
    """The plant side (what `softmpc plant-server` does): binds a PUB for measurements and a
    SUB for commands (the endpoints; tcp://127.0.0.1:* picks free ports) and writes
    `endpoints_file` (if given) for `softmpc serve --endpoints-file`. context: a zmq.Context
    (default the shared instance). Use it as a context manager, or close() it."""

    def __init__(self, measurements="tcp://127.0.0.1:*", commands="tcp://127.0.0.1:*",
                 endpoints_file=None, context=None):
        self._ctx = context or zmq.Context.instance()
        self._pub = self._ctx.socket(zmq.PUB)
        self._pub.setsockopt(zmq.LINGER, 0)
        self._pub.bind(measurements)
        self._sub = self._ctx.socket(zmq.SUB)
        self._sub.setsockopt(zmq.LINGER, 0)
        self._sub.setsockopt(zmq.SUBSCRIBE, b"")
        self._sub.bind(commands)
        self.endpoints = {
            "measurements": self._pub.getsockopt_string(zmq.LAST_ENDPOINT),
            "commands": self._sub.getsockopt_string(zmq.LAST_ENDPOINT)}
        if endpoints_file:
            tmp = f"{endpoints_file}.tmp-{os.getpid()}"
            with open(tmp, "w") as f:
                json.dump(self.endpoints, f)
            os.replace(tmp, endpoints_file)
        self._session = _session()
        self.sequence = 0
        self.commands = Receiver(decode_command)
        self._last_command_ns = None

    def publish_measurement(self, frames, pressures, plant_time_s=0.0, capture_ns=None,
                            **truth):
        """Sends one measurement: frames (4x4 world poses, m; base first, tip last), the
        measured chamber pressures (Pa), plant_time_s (s), capture_ns (when it was taken,
        CLOCK_MONOTONIC ns; default now). `truth`: q_true, dq_true, tip_true, contacts (for the
        controller's logs, optional). Returns its sequence number."""
        self.sequence += 1
        now = monotonic_ns()
        payload = measurement_payload(frames, pressures, plant_time_s, **truth)
        self._pub.send(encode(MEASUREMENT, self._session, self.sequence,
                              now if capture_ns is None else capture_ns, now, payload))
        return self.sequence

    def receive_command(self, timeout_s=0.0):
        """The newest accepted command that arrived (waiting up to timeout_s for the first),
        or None; refused messages are counted in self.commands.counters."""
        newest = None
        timeout_ms = int(max(0.0, timeout_s) * 1000)
        while self._sub.poll(timeout_ms):
            timeout_ms = 0
            try:
                newest = self.commands.accept(self._sub.recv())
                self._last_command_ns = monotonic_ns()
            except WireError:
                pass
        return None if newest is None else newest.command

    def command_age_s(self):
        """Seconds since the last accepted command (inf before the first)."""
        if self._last_command_ns is None:
            return float("inf")
        return (monotonic_ns() - self._last_command_ns) * 1e-9

    def close(self):
        """Closes both sockets (at once, nothing lingers)."""
        self._pub.close(0)
        self._sub.close(0)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
