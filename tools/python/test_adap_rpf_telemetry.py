"""Tests of the Python telemetry decoder (run by tools/track-sender/tests/python_telemetry.rs,
which also checks it against the firmware's own encoder)."""

import unittest

import adap_rpf_sender as s


class TelemetryDecoding(unittest.TestCase):
    # A minimal body: cycle 1, tick -1, status 0, reaction 0, faults 0x205, control 2,
    # planned/released/robot, no target, point (1, 2), critics, total, rollout critics (goal
    # 1.0 and map 2.5 as bfloat16, the rest, sight included, 0), no goals/optimal/people,
    # compute 7, lateness 8, overruns 9, rejected 10, latched 0x8 (e-stop), latency 1000 us,
    # candidates: (-0.01, 2.56) feasible cost 0.02; (327.67, -327.68) infeasible.
    CANDIDATES = (b"\x02" + b"\xff\xff\x00\x01\x01\x02\x00"
                  + b"\xff\x7f\x00\x80\x00\x00\x00")
    BODY = (b"\x01\x01\x00\x00\x85\x04\x02" + b"\x00" * 28 + b"\x00"
            + b"\x01" + s.struct.pack("<ff", 1.0, 2.0) + b"\x00" * 24
            + b"\x80\x3f" + b"\x00" * 8 + b"\x20\x40" + b"\x00\x00"
            + b"\x00\x00\x00" + b"\x07\x08\x09\x0a" + b"\x08" + b"\xe8\x07" + CANDIDATES)

    def test_fields(self):
        t = s.parse_telemetry(self.BODY)
        self.assertEqual((t["cycle"], t["tick_us"], t["faults"], t["control"]), (1, -1, 0x205, 2))
        self.assertEqual((t["target"], t["point"]), (None, [1.0, 2.0]))
        self.assertEqual(t["critics"], [0.0] * 5)
        self.assertEqual(t["rollout_critics"], [1.0, 0.0, 0.0, 0.0, 0.0, 2.5, 0.0])
        self.assertEqual((t["compute_us"], t["max_wake_late_us"], t["overruns"], t["rejected"]),
                         (7, 8, 9, 10))
        self.assertEqual((t["latched"], t["latency_us"]), (8, 1000))
        self.assertEqual(s.fault_names(0x205), ["no track frame", "no CAN feedback", "v1 firmware"])
        self.assertEqual(t["candidates"], [
            {"x": -0.01, "y": 2.56, "feasible": True, "cost": 0.02},
            {"x": 327.67, "y": -327.68, "feasible": False, "cost": None}])

    def test_malformed_candidates_are_refused(self):
        head = self.BODY[:-len(self.CANDIDATES)]
        too_many = b"\x33" + b"\x00" * 7 * 51                  # 51 candidates > 50
        for bad in [head + self.CANDIDATES[:-1],                 # truncated candidate
                    head + self.CANDIDATES[:5] + b"\x02" + self.CANDIDATES[6:],  # bool 2
                    head + too_many]:
            with self.assertRaises(ValueError):
                s.parse_telemetry(bad)
        self.assertEqual(s.parse_telemetry(head + b"\x00")["candidates"], [])

    def test_malformed_bodies_are_refused(self):
        for bad in [self.BODY[:-1],                      # truncated
                    self.BODY + b"\x00",                 # trailing byte
                    b"\xff\xff\xff\xff\xff\x01" + self.BODY[1:],   # cycle varint > u32
                    self.BODY[:36] + b"\x02" + self.BODY[37:],      # option tag 2
                    self.BODY[:70],                                 # truncated in a bfloat16
                    self.BODY[:83] + b"\x1f" + self.BODY[84:]]:     # 31 goals > 30
            with self.assertRaises(ValueError):
                s.parse_telemetry(bad)

    def test_kind_and_tag_are_checked(self):
        d = s.datagram(s.VECTOR_KEY, s.KIND_TELEMETRY, 3, 4, self.BODY)
        self.assertEqual(s.decode_telemetry(s.VECTOR_KEY, d)[:3], (3, 3, 4))
        with self.assertRaises(ValueError):
            s.decode_telemetry(s.VECTOR_KEY, s.datagram(s.VECTOR_KEY, s.KIND_TRACKS, 3, 4, self.BODY))
        with self.assertRaises(ValueError):
            s.decode_telemetry(bytes(32), d)


if __name__ == "__main__":
    unittest.main()
