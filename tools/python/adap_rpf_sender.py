"""Pure-Python producer for the adap-rpf firmware's UDP wire format (version 1).

No dependencies beyond the standard library. Produces byte-for-byte the same datagrams as
the Rust ``adap_rpf::wire::Sender`` (checked by ``tests/wire_python.rs``). The layout is in
``docs/wire-format.md``.

Example::

    from adap_rpf_sender import Sender, Track, load_key
    s = Sender(load_key("/etc/adap-rpf/key"), ("192.168.1.10", 47800))
    s.send_tracks(robot=(x, y, theta), target_id=7,
                  tracks=[Track(7, 2.0, 0.1), Track(8, 3.5, -1.0, velocity=(0.5, 0.0), confidence=0.9)])

It also reads the firmware's telemetry (kind 3)::

    kind, seq, ts, t = decode_telemetry(key, datagram)   # t: dict, one key per field
"""

import hashlib
import hmac
import math
import socket
import struct
import time

MAGIC = b"RP"
VERSION = 1
KIND_TRACKS = 1
KIND_MAP = 2
KIND_TELEMETRY = 3
KIND_RESUME = 4
MAX_OPERATOR = 32
HEADER_LEN = 20
TAG_LEN = 32
MAX_DATAGRAM = 1472
MAX_PEOPLE = 32
MAP_SIDE = 64
MAP_BYTES = MAP_SIDE * MAP_SIDE // 8
MIN_KEY, MAX_KEY = 16, 64


class Track:
    """One tracked person: id (u32), position (m), optional velocity (m/s) and confidence [0, 1]."""

    __slots__ = ("id", "x", "y", "velocity", "confidence")

    def __init__(self, id, x, y, velocity=None, confidence=None):
        self.id, self.x, self.y = id, x, y
        self.velocity, self.confidence = velocity, confidence


def varint(n):
    """postcard / LEB128 unsigned varint."""
    if n < 0:
        raise ValueError("varint of a negative number")
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _f32(x, what):
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{what} must be finite, got {x!r}")
    b = struct.pack("<f", x)  # raises OverflowError beyond the f32 range
    if not math.isfinite(struct.unpack("<f", b)[0]):
        raise ValueError(f"{what} overflows f32")
    return b


def _u32(n, what):
    if not isinstance(n, int) or not 0 <= n <= 0xFFFFFFFF:
        raise ValueError(f"{what} must be an integer in [0, 2^32), got {n!r}")
    return varint(n)


def tracks_body(robot, target_id, tracks):
    """The postcard body of a tracks message."""
    if len(robot) != 3:
        raise ValueError("robot must be (x, y, theta)")
    out = bytearray()
    for v, name in zip(robot, ("robot.x", "robot.y", "robot.theta")):
        out += _f32(v, name)
    if target_id is None:
        out.append(0)
    else:
        out.append(1)
        out += _u32(target_id, "target_id")
    tracks = list(tracks)
    if len(tracks) > MAX_PEOPLE:
        raise ValueError(f"at most {MAX_PEOPLE} tracks, got {len(tracks)}")
    out += varint(len(tracks))
    for t in tracks:
        out += _u32(t.id, "track.id")
        out += _f32(t.x, "track.x") + _f32(t.y, "track.y")
        if t.velocity is None:
            out.append(0)
        else:
            vx, vy = t.velocity
            out.append(1)
            out += _f32(vx, "track.velocity") + _f32(vy, "track.velocity")
        if t.confidence is None:
            out.append(0)
        else:
            c = float(t.confidence)
            if not (math.isfinite(c) and 0.0 <= c <= 1.0):
                raise ValueError(f"track.confidence must be in [0, 1], got {c!r}")
            out.append(1)
            out += _f32(c, "track.confidence")
    return bytes(out)


def map_body(origin_x, origin_y, resolution, bits):
    """The postcard body of a local-map message: 64x64 cells, bit row*64+col, LSB first."""
    bits = bytes(bits)
    if len(bits) != MAP_BYTES:
        raise ValueError(f"bits must be exactly {MAP_BYTES} bytes")
    r = float(resolution)
    if not (math.isfinite(r) and 0.0 < r <= 10.0):
        raise ValueError("resolution must be in (0, 10] m")
    return (_f32(origin_x, "origin_x") + _f32(origin_y, "origin_y") + _f32(r, "resolution")
            + varint(MAP_BYTES) + bits)


def resume_body(operator):
    """The postcard body of an operator resume message: who resumes (at most 32 bytes of
    UTF-8, no control characters; it goes into the firmware's log)."""
    raw = str(operator).encode("utf-8")
    if len(raw) > MAX_OPERATOR:
        raise ValueError(f"operator must be at most {MAX_OPERATOR} bytes of UTF-8")
    if any(unicodedata_is_control(c) for c in str(operator)):
        raise ValueError("operator must not contain control characters")
    return varint(len(raw)) + raw


def unicodedata_is_control(c):
    """True for the characters Rust's char::is_control refuses (general category Cc)."""
    o = ord(c)
    return o < 0x20 or 0x7F <= o < 0xA0


def datagram(key, kind, seq, timestamp_us, body):
    """Header + body + HMAC-SHA256 tag."""
    if not MIN_KEY <= len(key) <= MAX_KEY:
        raise ValueError(f"key must be {MIN_KEY} to {MAX_KEY} bytes")
    msg = MAGIC + bytes([VERSION, kind]) + struct.pack("<Qq", seq, timestamp_us) + body
    out = msg + hmac.new(key, msg, hashlib.sha256).digest()
    if len(out) > MAX_DATAGRAM:
        raise ValueError("datagram too long")
    return out


def load_key(path):
    """Reads a hex key file (as the firmware's --key-file)."""
    with open(path, "r", encoding="ascii") as f:
        key = bytes.fromhex(f.read().strip())
    if not MIN_KEY <= len(key) <= MAX_KEY:
        raise ValueError(f"key must be {MIN_KEY} to {MAX_KEY} bytes")
    return key


def now_us():
    """Wall clock, microseconds since the Unix epoch (what the firmware checks freshness against)."""
    return time.time_ns() // 1000


class Encoder:
    """Numbers and signs datagrams. Sequence numbers must increase across restarts: the
    default first number is the wall clock in microseconds."""

    def __init__(self, key, first_seq=None):
        self.key = bytes(key)
        self.seq = now_us() if first_seq is None else int(first_seq)

    def _next(self):
        s = self.seq
        self.seq = (self.seq + 1) & 0xFFFFFFFFFFFFFFFF
        return s

    def tracks(self, robot, target_id, tracks, timestamp_us=None):
        body = tracks_body(robot, target_id, tracks)
        ts = now_us() if timestamp_us is None else int(timestamp_us)
        return datagram(self.key, KIND_TRACKS, self._next(), ts, body)

    def map(self, origin_x, origin_y, resolution, bits, timestamp_us=None):
        body = map_body(origin_x, origin_y, resolution, bits)
        ts = now_us() if timestamp_us is None else int(timestamp_us)
        return datagram(self.key, KIND_MAP, self._next(), ts, body)

    def resume(self, operator, timestamp_us=None):
        """An operator resume: clears a latched stop once its cause is gone."""
        body = resume_body(operator)
        ts = now_us() if timestamp_us is None else int(timestamp_us)
        return datagram(self.key, KIND_RESUME, self._next(), ts, body)


class Sender(Encoder):
    """An Encoder with a UDP socket."""

    def __init__(self, key, address, first_seq=None):
        super().__init__(key, first_seq)
        self.address = address
        self.sock = socket.socket(socket.AF_INET6 if ":" in address[0] else socket.AF_INET,
                                  socket.SOCK_DGRAM)

    def send_tracks(self, robot, target_id, tracks, timestamp_us=None):
        self.sock.sendto(self.tracks(robot, target_id, tracks, timestamp_us), self.address)

    def send_map(self, origin_x, origin_y, resolution, bits, timestamp_us=None):
        self.sock.sendto(self.map(origin_x, origin_y, resolution, bits, timestamp_us), self.address)

    def send_resume(self, operator, timestamp_us=None):
        self.sock.sendto(self.resume(operator, timestamp_us), self.address)


def verify(key, data):
    """Checks a datagram's envelope and tag; returns (kind, seq, timestamp_us, body)."""
    if len(data) < HEADER_LEN + TAG_LEN or data[:2] != MAGIC or data[2] != VERSION:
        raise ValueError("not an adap-rpf v1 datagram")
    if not hmac.compare_digest(hmac.new(key, data[:-TAG_LEN], hashlib.sha256).digest(),
                               data[-TAG_LEN:]):
        raise ValueError("MAC does not verify")
    seq, ts = struct.unpack("<Qq", data[4:20])
    return data[3], seq, ts, data[HEADER_LEN:-TAG_LEN]


# ---------------------------------------------------------------- telemetry (kind 3), decoding

MAX_HORIZON = 30
NUM_CANDIDATES = 50
#: Planner status codes (telemetry ``status``).
STATUS_NAMES = {0: "following", 1: "target lost", 2: "no feasible candidate", 3: "holding",
                4: "invalid input", 255: "not planned in time (fallback)"}
#: Watchdog reaction codes (telemetry ``reaction``).
REACTION_NAMES = {0: "pass", 1: "fallback", 2: "decelerate", 3: "stop", 4: "zero"}
#: Watchdog fault bits (telemetry ``faults``), by bit number.
FAULT_NAMES = {0: "no track frame", 1: "target lost", 2: "no CAN feedback", 3: "e-stop",
               4: "exception", 5: "RC mode", 6: "not in CAN mode", 7: "planner overrun",
               8: "planner invalid input", 9: "v1 firmware", 10: "robot error",
               11: "motor driver fault", 12: "no feasible following point"}
#: Drive control states (telemetry ``control``).
CONTROL_NAMES = {0: "waiting for robot", 1: "enabling", 2: "in control", 3: "RC", 4: "serial",
                 5: "e-stop", 6: "exception", 9: "unrecognised", 10: "v1 refused"}
#: The sampler's critics (the chosen candidate's weighted cost terms), in telemetry order
#: (``critics``; src/critic.rs ``SampleCritic``).
SAMPLE_CRITIC_NAMES = ("occlusion", "proximity", "distance", "travel", "stickiness")
#: MPPI's critics (the optimal rollout's stage costs), in telemetry order
#: (``rollout_critics``; src/critic.rs ``MppiCritic``).
MPPI_CRITIC_NAMES = ("goal", "encroachment", "target_clearance", "collision", "effort", "map",
                     "sight")


def fault_names(bits):
    """The names of the fault bits set in ``bits`` (unknown bits as ``bit N``)."""
    return [FAULT_NAMES.get(i, f"bit {i}") for i in range(16) if bits >> i & 1]


class _Reader:
    """postcard reader over a body; every method raises ValueError on malformed input."""

    def __init__(self, data):
        self.d, self.i = bytes(data), 0

    def take(self, n):
        if self.i + n > len(self.d):
            raise ValueError("body truncated")
        b = self.d[self.i:self.i + n]
        self.i += n
        return b

    def u8(self):
        return self.take(1)[0]

    def varint(self, max_bits):
        n = shift = 0
        while True:
            b = self.u8()
            n |= (b & 0x7F) << shift
            shift += 7
            if not b & 0x80:
                break
            if shift >= max_bits:
                raise ValueError("varint too long")
        if n >> max_bits:
            raise ValueError("varint out of range")
        return n

    def i64(self):
        z = self.varint(64)
        return (z >> 1) ^ -(z & 1)

    def f32(self):
        return struct.unpack("<f", self.take(4))[0]

    def floats(self, n):
        return [self.f32() for _ in range(n)]

    def bf16(self):
        # bfloat16, fixed-width little-endian: the upper 16 bits of an f32.
        return struct.unpack("<f", b"\0\0" + self.take(2))[0]

    def fixed(self, fmt):
        return struct.unpack(fmt, self.take(struct.calcsize(fmt)))[0]

    def bool(self):
        b = self.u8()
        if b > 1:
            raise ValueError("bad bool")
        return b == 1

    def candidate(self):
        # x_cm, y_cm: fixed-width little-endian i16; feasible: bool; cost_centi: fixed u16.
        x, y = self.fixed("<h"), self.fixed("<h")
        feasible = self.bool()
        cost = self.fixed("<H")
        return {"x": x / 100, "y": y / 100, "feasible": feasible,
                "cost": cost / 100 if feasible else None}

    def option(self, read):
        tag = self.u8()
        if tag == 0:
            return None
        if tag == 1:
            return read()
        raise ValueError("bad option tag")

    def seq(self, limit, read):
        n = self.varint(32)
        if n > limit:
            raise ValueError(f"sequence of {n} > {limit}")
        return [read() for _ in range(n)]


def parse_telemetry(body):
    """Decodes a telemetry body into a dict with one key per field (docs/wire-format.md,
    kind 3): ``cycle``, ``tick_us``, ``status``, ``reaction``, ``faults``, ``control``,
    ``planned`` [v, w], ``released`` [v, w], ``robot`` [x, y, theta], ``target`` [x, y] or
    None, ``point`` [x, y] or None, ``critics`` (the chosen candidate's weighted cost per
    critic, 5 floats, order ``SAMPLE_CRITIC_NAMES``), ``total`` (their sum),
    ``rollout_critics`` (the optimal MPPI rollout's cost per critic, 7 floats from bfloat16,
    about 3 significant digits, order ``MPPI_CRITIC_NAMES``),
    ``goals`` [[x, y]...], ``optimal`` [[x, y, theta]...], ``people`` [[x, y]...],
    ``compute_us``, ``max_wake_late_us``, ``overruns``, ``rejected``, ``latched`` (fault bits
    of latched stops awaiting an operator resume), ``latency_us`` (the newest planned-from tracks
    timestamp to the release of the command), ``candidates`` (this cycle's evaluated candidate
    following points: ``[{"x", "y" (m, 0.01 resolution), "feasible", "cost" (weighted total,
    0.01 resolution, saturated at 655.35; None when infeasible)}...]``). Raises ValueError on a
    malformed body (truncated, trailing bytes, over-long sequences, out-of-range integers)."""
    r = _Reader(body)
    t = {"cycle": r.varint(32), "tick_us": r.i64(), "status": r.u8(), "reaction": r.u8(),
         "faults": r.varint(16), "control": r.u8(), "planned": r.floats(2),
         "released": r.floats(2), "robot": r.floats(3),
         "target": r.option(lambda: r.floats(2)), "point": r.option(lambda: r.floats(2)),
         "critics": r.floats(len(SAMPLE_CRITIC_NAMES)), "total": r.f32(),
         "rollout_critics": [r.bf16() for _ in MPPI_CRITIC_NAMES],
         "goals": r.seq(MAX_HORIZON, lambda: r.floats(2)),
         "optimal": r.seq(MAX_HORIZON + 1, lambda: r.floats(3)),
         "people": r.seq(MAX_PEOPLE, lambda: r.floats(2)),
         "compute_us": r.varint(32), "max_wake_late_us": r.varint(32),
         "overruns": r.varint(32), "rejected": r.varint(32), "latched": r.varint(16),
         "latency_us": r.varint(32),
         "candidates": r.seq(NUM_CANDIDATES, r.candidate)}
    if r.i != len(r.d):
        raise ValueError("trailing bytes after the telemetry body")
    return t


def decode_telemetry(key, data):
    """Verifies a telemetry datagram (envelope, tag, kind 3) and decodes its body; returns
    (kind, seq, timestamp_us, telemetry dict). Raises ValueError on anything else."""
    kind, seq, ts, body = verify(key, data)
    if kind != KIND_TELEMETRY:
        raise ValueError(f"kind {kind} is not telemetry")
    return kind, seq, ts, parse_telemetry(body)


# Test vectors shared with tests/wire_python.rs (floats exactly representable in f32).
VECTOR_KEY = bytes(range(32))


def vectors():
    e = Encoder(VECTOR_KEY, first_seq=1000)
    yield e.tracks((0.0, 0.0, 0.0), None, [], timestamp_us=1_700_000_000_000_000)
    yield e.tracks((1.5, -2.25, 0.125), 7, [Track(7, 3.0, 4.0)], timestamp_us=1_700_000_000_100_000)
    yield e.tracks((-0.5, 0.25, -3.0), 300,
                   [Track(300, 1.0, -1.0, velocity=(0.5, -0.75), confidence=0.875),
                    Track(1, 2.5, 0.0, confidence=1.0),
                    Track(0xFFFFFFFF, -8.0, 16.0, velocity=(0.0, 0.0))],
                   timestamp_us=1_700_000_000_200_000)
    yield e.tracks((0.0, 0.0, 0.0), 0,
                   [Track(i, i * 0.5, -(i * 0.25)) for i in range(MAX_PEOPLE)],
                   timestamp_us=1_700_000_000_300_000)
    bits = bytearray(MAP_BYTES)
    bits[0] = 0x01      # cell (0, 0)
    bits[8] = 0x02      # cell (1, 1)
    bits[-1] = 0x80     # cell (63, 63)
    yield e.map(-3.2, -1.5, 0.125, bytes(bits), timestamp_us=1_700_000_000_400_000)
    yield e.resume("operator \u00e9", timestamp_us=1_700_000_000_500_000)


if __name__ == "__main__":
    import sys
    if sys.argv[1:] == ["--vectors"]:
        for d in vectors():
            print(d.hex())
    else:
        print("usage: adap_rpf_sender.py --vectors", file=sys.stderr)
        sys.exit(2)
