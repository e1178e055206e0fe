"""Unit tests of the bridge's conversions (no ROS needed: plain objects stand in for messages)."""

import math
import os
import sys
import unittest
from types import SimpleNamespace as O

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import adap_rpf_bridge as b  # noqa: E402


def stamp(ns):
    return O(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class Helpers(unittest.TestCase):
    def test_fields_ids_frames(self):
        m = O(a=[O(b=O(c=5))])
        self.assertEqual(b.get_field(m, "a[0].b.c"), 5)
        self.assertEqual([b.track_id(v) for v in (7, "12", " 3 ", -1, 2**32, "p7", True, 1.5)],
                         [7, 12, 3, None, None, None, None, None])
        self.assertEqual(b.to_tracking(None, "odom", 1.0, 2.0, "odom", "base_link"), (1.0, 2.0))
        x, y = b.to_tracking((1.0, -0.5, math.pi / 2), "base_link", 1.0, 0.5, "odom", "base_link")
        self.assertAlmostEqual(x, 0.5)
        self.assertAlmostEqual(y, 0.5)
        self.assertIsNone(b.to_tracking((0, 0, 0), "map", 1.0, 2.0, "odom", "base_link"))
        self.assertEqual(b.parse_address("127.0.0.1:47800"), ("127.0.0.1", 47800))
        self.assertEqual(b.parse_address("[::1]:5"), ("::1", 5))
        for bad in ("nohost", ":5", "h:0", "h:x", "h:70000"):
            with self.assertRaises(ValueError):
                b.parse_address(bad)
        self.assertEqual(b.cost_color(0.0, 50.0), (0.0, 1.0, 0.0))
        self.assertEqual(b.cost_color(100.0, 50.0), (1.0, 0.0, 0.0))
        self.assertEqual(b.cost_color(math.nan, 50.0), (1.0, 0.0, 0.0))

    def test_candidate_colors_and_the_chosen_one(self):
        c = [{"x": 1.0, "y": 0.0, "feasible": True, "cost": 4.0},
             {"x": 2.0, "y": 0.0, "feasible": False, "cost": None},
             {"x": 3.0, "y": -1.5, "feasible": True, "cost": 2.0},
             {"x": 4.0, "y": 0.0, "feasible": True, "cost": 3.0}]
        self.assertEqual(b.candidate_colors(c), [(1.0, 0.0, 0.0), b.INFEASIBLE_GREY,
                                                 (0.0, 1.0, 0.0), (0.5, 0.5, 0.0)])
        self.assertEqual(b.candidate_colors(c[:1]), [(0.0, 1.0, 0.0)])
        self.assertEqual(b.candidate_colors(c[1:2]), [b.INFEASIBLE_GREY])
        self.assertEqual(b.candidate_colors([]), [])
        self.assertEqual(b.chosen_candidate(c, [3.004, -1.496]), 2)
        self.assertIsNone(b.chosen_candidate(c, [3.02, -1.5]))
        self.assertIsNone(b.chosen_candidate(c, None))
        self.assertIsNone(b.chosen_candidate([], [1.0, 0.0]))


class FieldMapping(unittest.TestCase):
    def markers(self, *items):
        return O(markers=[O(id=i, ns=ns, action=a, pose=O(position=O(x=x, y=y)),
                            header=O(frame_id="odom", stamp=stamp(5)))
                          for i, ns, a, x, y in items])

    def test_marker_array(self):
        ex = b.PeopleExtractor("markers", "id", "pose.position.x", "pose.position.y",
                               "item.header.frame_id", "item.header.stamp")
        got = ex(self.markers((7, "p", 0, 1.0, 2.0), (8, "p", 2, 0, 0), (9, "p", 3, 0, 0)))
        self.assertEqual(got, [(7, 1.0, 2.0, "odom", 5, None, None)])   # DELETE, DELETEALL skipped
        ns = b.PeopleExtractor("markers", "id", "pose.position.x", "pose.position.y",
                               "item.header.frame_id", "item.header.stamp", marker_namespace="p")
        self.assertEqual(len(ns(self.markers((7, "p", 0, 1, 2), (7, "label", 0, 1, 2)))), 1)
        for items, reason in [(((7, "p", 0, math.nan, 2.0),), "non_finite"),
                              (((7, "p", 0, 1.0, math.inf),), "non_finite"),
                              (((-3, "p", 0, 1.0, 2.0),), "bad_id")]:
            with self.assertRaises(ValueError) as cm:
                ex(self.markers(*items))
            self.assertEqual(str(cm.exception), reason)

    def test_detection3d_array_like(self):
        # vision_msgs/Detection3DArray: header on the message, string ids, bbox centres
        msg = O(header=O(frame_id="base_link", stamp=stamp(9)),
                detections=[O(id="4", bbox=O(center=O(position=O(x=2.0, y=-1.0)))),
                            O(id="5", bbox=O(center=O(position=O(x=3.0, y=1.0))))])
        ex = b.PeopleExtractor("detections", "id", "bbox.center.position.x",
                               "bbox.center.position.y", "header.frame_id", "header.stamp")
        self.assertEqual(ex(msg), [(4, 2.0, -1.0, "base_link", 9, None, None),
                                   (5, 3.0, 1.0, "base_link", 9, None, None)])
        msg.detections[0].id = "person-4"
        with self.assertRaises(ValueError) as cm:
            ex(msg)
        self.assertEqual(str(cm.exception), "bad_id")
        with self.assertRaises(ValueError) as cm:
            b.PeopleExtractor("nothing", "id", "x", "y", "f", "s")(msg)
        self.assertEqual(str(cm.exception), "bad_type")

    def test_velocity_fields(self):
        # people_msgs/Person-like: position and velocity per person, header on the message
        msg = O(header=O(frame_id="base_link", stamp=stamp(9)),
                people=[O(name="4", position=O(x=2.0, y=-1.0), velocity=O(x=0.5, y=0.25))])
        ex = b.PeopleExtractor("people", "name", "position.x", "position.y",
                               "header.frame_id", "header.stamp",
                               vx_field="velocity.x", vy_field="velocity.y")
        self.assertEqual(ex(msg), [(4, 2.0, -1.0, "base_link", 9, None, (0.5, 0.25))])
        msg.people[0].velocity.y = math.nan
        with self.assertRaises(ValueError) as cm:
            ex(msg)
        self.assertEqual(str(cm.exception), "non_finite")
        msg.people[0].velocity = None
        with self.assertRaises(ValueError) as cm:
            ex(msg)
        self.assertEqual(str(cm.exception), "bad_type")
        with self.assertRaises(ValueError):
            b.PeopleExtractor("people", "name", "position.x", "position.y",
                              "header.frame_id", "header.stamp", vx_field="velocity.x")
        # the axes of the base frame turn with the robot; the tracking frame's do not
        vx, vy = b.velocity_to_tracking((5.0, 5.0, math.pi / 2), "base_link", 1.0, 0.0,
                                        "odom", "base_link")
        self.assertAlmostEqual(vx, 0.0)
        self.assertAlmostEqual(vy, 1.0)
        self.assertEqual(b.velocity_to_tracking((0, 0, 1.0), "odom", 1.0, 2.0, "odom",
                                                "base_link"), (1.0, 2.0))
        self.assertIsNone(b.velocity_to_tracking((0, 0, 0), "map", 1.0, 2.0, "odom",
                                                 "base_link"))


if __name__ == "__main__":
    unittest.main()
