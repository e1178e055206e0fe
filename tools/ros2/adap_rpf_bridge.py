#!/usr/bin/env python3
"""``adap_rpf_bridge``: a ROS 2 node between a robot's ROS graph and the adap-rpf firmware.

In (ROS -> firmware, as authenticated UDP tracks datagrams through ``adap_rpf_sender``):

- ``odom`` (``nav_msgs/msg/Odometry``): the robot pose in the tracking frame (REP 105:
  ``odom``, child ``base_link``);
- ``people`` (``visualization_msgs/msg/MarkerArray`` by default: marker id = track id, pose =
  position), or any message type with a list of people having an id and a position (and
  optionally a confidence and a velocity), through the ``people_*`` field-mapping parameters;
- ``target_id`` (``std_msgs/msg/UInt32``) and the ``target_id`` parameter: whom to follow;
- ``resume`` (``std_msgs/msg/String``, the operator's name; empty = the ``operator``
  parameter): the authenticated resume message of the safety case.

Out (firmware telemetry -> ROS):

- ``diagnostics`` (``diagnostic_msgs/msg/DiagnosticArray``): the firmware's planner status,
  watchdog reaction, faults, control state and counters, and the bridge's own counters;
- ``~/command_sent`` (``geometry_msgs/msg/TwistStamped``, ``base_link``): the released command;
- ``~/goal_path``, ``~/optimal_path`` (``nav_msgs/msg/Path``, tracking frame): the goal
  trajectory and the MPPI optimal rollout;
- ``~/candidates`` (``visualization_msgs/msg/MarkerArray``): every candidate following point
  the planner evaluated this cycle (namespace ``candidates``, id = index: green to red by cost
  among the feasible ones, grey when infeasible, the chosen one larger), the chosen
  following point coloured by its total cost with its cost per critic, the target and the other
  people as the firmware saw them.

Bad input on the ROS side (non-finite numbers, more people than the firmware's capacity,
ids that are not u32, stale or future stamps, frames it cannot place, an unknown target id,
no fresh odometry) is dropped and counted, never forwarded. Everything is in
``tools/ros2/README.md``.
"""

import importlib
import math
import os
import socket
import sys
import time

try:
    import adap_rpf_sender as wire
except ImportError:  # run from the source tree: the sender module lives in tools/python
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
    import adap_rpf_sender as wire

#: Why a message from the ROS side was not forwarded (the keys of the bridge's counters).
DROP_REASONS = ("non_finite", "too_many_people", "bad_id", "stale", "future", "not_newer",
                "unknown_frame", "no_odometry", "unknown_target", "invalid", "rate_limited",
                "bad_type")
#: Why a telemetry datagram was not used.
TELEMETRY_REJECT_REASONS = ("tel_bad_datagram", "tel_stale", "tel_replayed")

DEFAULTS = {
    "firmware_address": "127.0.0.1:47800",
    "telemetry_listen": "127.0.0.1:47801",
    "key_file": "/etc/adap-rpf/key",
    "tracking_frame": "odom",
    "base_frame": "base_link",
    "target_id": -1,
    "operator": "",
    "max_age_ms": 250,
    "max_future_ms": 50,
    "odom_max_skew_ms": 200,
    "max_send_rate_hz": 30.0,
    "telemetry_poll_hz": 50.0,
    "telemetry_max_age_ms": 1000,
    "diagnostics_rate_hz": 1.0,
    "cost_color_max": 50.0,
    "people_type": "visualization_msgs/msg/MarkerArray",
    "people_list_field": "markers",
    "people_id_field": "id",
    "people_x_field": "pose.position.x",
    "people_y_field": "pose.position.y",
    "people_frame_field": "item.header.frame_id",
    "people_stamp_field": "item.header.stamp",
    "people_confidence_field": "",
    "people_vx_field": "",
    "people_vy_field": "",
    "marker_namespace": "",
}


def parse_address(text):
    """``host:port`` (IPv6 as ``[::1]:port``) -> (host, port); ValueError if malformed."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"address {text!r}: expected host:port")
    return host.strip("[]"), int(port)


def get_field(obj, path):
    """Follows a dotted path (``a.b.c``; ``a[0].b`` for a list element) from ``obj``."""
    for part in path.split("."):
        name, _, index = part.partition("[")
        if name:
            obj = getattr(obj, name)
        if index:
            obj = obj[int(index.rstrip("]"))]
    return obj


def stamp_ns(stamp):
    """``builtin_interfaces/Time`` -> ns since the epoch."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def yaw_of(q):
    """Yaw (rad, about +z) of a quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def track_id(value):
    """A person id as the wire's u32, from an int or a decimal string; None if it is not one."""
    if isinstance(value, bool):
        return None
    if isinstance(value, str):
        value = value.strip()
        if not value.isdigit():
            return None
        value = int(value)
    if isinstance(value, int) and 0 <= value <= 0xFFFFFFFF:
        return value
    return None


def to_tracking(robot, frame, x, y, tracking_frame, base_frame):
    """A position in ``frame`` expressed in the tracking frame (planar): the tracking frame
    itself, or the robot's base frame through the robot pose (x, y, theta); None otherwise."""
    if frame == tracking_frame:
        return x, y
    if frame == base_frame and robot is not None:
        rx, ry, th = robot
        c, s = math.cos(th), math.sin(th)
        return rx + c * x - s * y, ry + s * x + c * y
    return None


def velocity_to_tracking(robot, frame, vx, vy, tracking_frame, base_frame):
    """A person's velocity over the ground given in ``frame``'s axes, in the tracking frame's:
    unchanged in the tracking frame, rotated by the robot's heading in its base frame (the
    axes only: it is the person's own velocity, not relative to the moving robot); None
    otherwise."""
    if frame == tracking_frame:
        return vx, vy
    if frame == base_frame and robot is not None:
        c, s = math.cos(robot[2]), math.sin(robot[2])
        return c * vx - s * vy, s * vx + c * vy
    return None


def cost_color(total, scale):
    """Green (cost 0) to red (cost >= scale), as (r, g, b)."""
    f = 1.0 if not math.isfinite(total) else min(max(total / scale if scale > 0 else 1.0, 0.0), 1.0)
    return f, 1.0 - f, 0.0


#: Diameter (m) of a candidate's sphere in ``~/candidates``, and of the chosen candidate's.
CANDIDATE_SIZE, CHOSEN_CANDIDATE_SIZE = 0.1, 0.2
#: Colour of an infeasible candidate.
INFEASIBLE_GREY = (0.5, 0.5, 0.5)


def candidate_colors(candidates):
    """One (r, g, b) per telemetry candidate: the feasible ones from green (this cycle's
    cheapest) to red (its costliest), linearly in cost (all equal: green); infeasible grey."""
    costs = [c["cost"] for c in candidates if c["feasible"] and c["cost"] is not None]
    lo, hi = (min(costs), max(costs)) if costs else (0.0, 0.0)
    out = []
    for c in candidates:
        if not c["feasible"] or c["cost"] is None:
            out.append(INFEASIBLE_GREY)
        else:
            f = (c["cost"] - lo) / (hi - lo) if hi > lo else 0.0
            out.append((f, 1.0 - f, 0.0))
    return out


def chosen_candidate(candidates, point):
    """The index of the candidate that is the chosen following point ``point`` [x, y] (the
    nearest, if within 1 cm: candidates are in centimetres), or None."""
    if point is None:
        return None
    best, best_d = None, 0.01 + 1e-6
    for i, c in enumerate(candidates):
        d = math.hypot(c["x"] - point[0], c["y"] - point[1])
        if d <= best_d:
            best, best_d = i, d
    return best


class PeopleExtractor:
    """Turns a people message into [(id, x, y, frame, stamp_ns, confidence, velocity)]
    through the field mapping: ``list_field`` is the list of people in the message; id, x, y,
    confidence and the velocity's vx, vy are paths within one list element (confidence and
    velocity optional: ``""`` gives None; vx and vy both or neither, else ValueError at
    construction); frame and stamp are paths from the message, or within the element when
    they start with ``item.``. Raises ValueError (its text a reason from ``DROP_REASONS``) on
    bad input."""

    def __init__(self, list_field, id_field, x_field, y_field, frame_field, stamp_field,
                 confidence_field="", marker_namespace="", vx_field="", vy_field=""):
        self.list_field, self.id_field = list_field, id_field
        self.x_field, self.y_field = x_field, y_field
        self.frame_field, self.stamp_field = frame_field, stamp_field
        self.confidence_field, self.ns = confidence_field, marker_namespace
        if bool(vx_field) != bool(vy_field):
            raise ValueError("people_vx_field and people_vy_field: both or neither")
        self.vx_field, self.vy_field = vx_field, vy_field

    @staticmethod
    def _at(msg, item, path):
        if path.startswith("item."):
            return get_field(item, path[5:])
        return get_field(msg, path)

    def __call__(self, msg):
        out = []
        try:
            items = list(get_field(msg, self.list_field))
        except (AttributeError, IndexError, TypeError, ValueError):
            raise ValueError("bad_type")
        for item in items:
            # visualization_msgs/Marker: only ADD/MODIFY markers describe people; DELETE and
            # DELETEALL entries and other namespaces are not people
            if getattr(item, "action", 0) not in (0,) and hasattr(item, "ns"):
                continue
            if self.ns and getattr(item, "ns", self.ns) != self.ns:
                continue
            try:
                pid = track_id(get_field(item, self.id_field))
                x = float(get_field(item, self.x_field))
                y = float(get_field(item, self.y_field))
                frame = str(self._at(msg, item, self.frame_field))
                st = stamp_ns(self._at(msg, item, self.stamp_field))
                conf = (float(get_field(item, self.confidence_field))
                        if self.confidence_field else None)
                vel = ((float(get_field(item, self.vx_field)),
                        float(get_field(item, self.vy_field))) if self.vx_field else None)
            except (AttributeError, IndexError, TypeError, ValueError):
                raise ValueError("bad_type")
            if pid is None:
                raise ValueError("bad_id")
            if not (math.isfinite(x) and math.isfinite(y)):
                raise ValueError("non_finite")
            if conf is not None and not (math.isfinite(conf) and 0.0 <= conf <= 1.0):
                raise ValueError("non_finite")
            if vel is not None and not all(math.isfinite(v) for v in vel):
                raise ValueError("non_finite")
            out.append((pid, x, y, frame, st, conf, vel))
        return out


def main(argv=None):
    """Runs the node (``--ros-args`` as usual)."""
    import rclpy
    import rclpy.executors
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rcl_interfaces.msg import SetParametersResult
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from nav_msgs.msg import Odometry, Path
    from std_msgs.msg import String, UInt32
    from visualization_msgs.msg import Marker, MarkerArray

    def ros_time(us):
        return Time(sec=us // 1_000_000, nanosec=(us % 1_000_000) * 1000)

    class Bridge(Node):
        """The bridge node (see the module documentation)."""

        def __init__(self):
            super().__init__("adap_rpf_bridge")
            for name, value in DEFAULTS.items():
                self.declare_parameter(name, value)
            p = self.get_parameter
            self.tracking_frame = p("tracking_frame").value
            self.base_frame = p("base_frame").value
            self.max_age_ns = int(p("max_age_ms").value) * 1_000_000
            self.max_future_ns = int(p("max_future_ms").value) * 1_000_000
            self.odom_skew_ns = int(p("odom_max_skew_ms").value) * 1_000_000
            rate = float(p("max_send_rate_hz").value)
            self.min_period_ns = int(1e9 / rate) if rate > 0 else 0
            self.tel_max_age_us = int(p("telemetry_max_age_ms").value) * 1000
            self.cost_scale = float(p("cost_color_max").value)
            self.operator = p("operator").value
            self.counters = {k: 0 for k in DROP_REASONS + TELEMETRY_REJECT_REASONS}
            self.counters.update(sent=0, telemetry=0, resume_sent=0, resume_failed=0)
            key = wire.load_key(p("key_file").value)
            self.key = key
            self.sender = wire.Sender(key, parse_address(p("firmware_address").value))
            self.target = None
            tid = int(p("target_id").value)
            if tid >= 0:
                if track_id(tid) is None:
                    raise ValueError(f"target_id {tid} is not a u32")
                self.target = tid
            self.robot = None          # (x, y, theta) in the tracking frame
            self.robot_ns = None       # its stamp
            self.last_sent_ns = None   # stamp of the last forwarded tracks message
            self.last_send_wall = 0
            self.last_ids = (0, set())  # (wall ns, ids of the last forwarded message)
            self.extract = PeopleExtractor(
                p("people_list_field").value, p("people_id_field").value,
                p("people_x_field").value, p("people_y_field").value,
                p("people_frame_field").value, p("people_stamp_field").value,
                p("people_confidence_field").value, p("marker_namespace").value,
                p("people_vx_field").value, p("people_vy_field").value)
            pkg, _, name = p("people_type").value.replace("/msg/", "/").partition("/")
            people_cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            self.add_on_set_parameters_callback(self._on_params)
            # best effort (matches reliable and best-effort publishers), a few messages deep
            sensor = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                                history=HistoryPolicy.KEEP_LAST, depth=20)
            self.create_subscription(Odometry, "odom", self._on_odom, sensor)
            self.create_subscription(people_cls, "people", self._on_people, sensor)
            self.create_subscription(UInt32, "target_id", self._on_target, 10)
            self.create_subscription(String, "resume", self._on_resume, 10)
            self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
            self.pub_cmd = self.create_publisher(TwistStamped, "~/command_sent", 10)
            self.pub_goal = self.create_publisher(Path, "~/goal_path", 10)
            self.pub_opt = self.create_publisher(Path, "~/optimal_path", 10)
            self.pub_cand = self.create_publisher(MarkerArray, "~/candidates", 10)
            self.tel = None
            self.last_tel = None       # (timestamp_us, telemetry dict)
            self.last_tel_ts = None
            listen = p("telemetry_listen").value
            if listen:
                host, port = parse_address(listen)
                self.tel = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET,
                                         socket.SOCK_DGRAM)
                self.tel.bind((host, port))
                self.tel.setblocking(False)
                self.create_timer(1.0 / float(p("telemetry_poll_hz").value), self._poll_telemetry)
            self.create_timer(1.0 / float(p("diagnostics_rate_hz").value), self._publish_diagnostics)
            self.get_logger().info(
                f"adap_rpf_bridge: tracks to {p('firmware_address').value}, telemetry on "
                f"{listen or 'off'}, tracking frame {self.tracking_frame}, target "
                f"{self.target if self.target is not None else 'none'}")

        # ------------------------------------------------------------ ROS -> firmware
        def _drop(self, reason, detail=""):
            self.counters[reason] += 1
            self.get_logger().warning(f"dropped ({reason}){': ' + detail if detail else ''}",
                                   throttle_duration_sec=1.0)

        def _check_stamp(self, st, now):
            if st < now - self.max_age_ns:
                return "stale"
            if st > now + self.max_future_ns:
                return "future"
            return None

        def _on_odom(self, msg):
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            vals = (p.x, p.y, q.x, q.y, q.z, q.w)
            if not all(math.isfinite(v) for v in vals):
                return self._drop("non_finite", "odometry")
            if msg.header.frame_id != self.tracking_frame:
                return self._drop("unknown_frame", f"odometry in {msg.header.frame_id!r}")
            st = stamp_ns(msg.header.stamp)
            bad = self._check_stamp(st, time.time_ns())
            if bad:
                return self._drop(bad, "odometry")
            self.robot = (p.x, p.y, yaw_of(q))
            self.robot_ns = st

        def _on_people(self, msg):
            now = time.time_ns()
            try:
                people = self.extract(msg)
            except ValueError as e:
                return self._drop(str(e) if str(e) in self.counters else "bad_type")
            if len(people) > wire.MAX_PEOPLE:
                return self._drop("too_many_people", f"{len(people)} > {wire.MAX_PEOPLE}")
            st = min((q[4] for q in people), default=now)
            bad = self._check_stamp(st, now) or self._check_stamp(
                max((q[4] for q in people), default=now), now)
            if bad:
                return self._drop(bad, "people")
            if self.last_sent_ns is not None and st <= self.last_sent_ns:
                return self._drop("not_newer", "people stamp not newer than the last one")
            for q in people:
                if q[3] not in (self.tracking_frame, self.base_frame):
                    return self._drop("unknown_frame", f"person {q[0]} in {q[3]!r}")
            if self.robot is None or abs(st - self.robot_ns) > self.odom_skew_ns:
                return self._drop("no_odometry")
            tracks = []
            for pid, x, y, frame, _, conf, vel in people:
                xy = to_tracking(self.robot, frame, x, y, self.tracking_frame, self.base_frame)
                if vel is not None:
                    vel = velocity_to_tracking(self.robot, frame, vel[0], vel[1],
                                               self.tracking_frame, self.base_frame)
                tracks.append(wire.Track(pid, xy[0], xy[1], velocity=vel, confidence=conf))
            if self.min_period_ns and now - self.last_send_wall < self.min_period_ns:
                return self._drop("rate_limited")
            try:
                self.sender.send_tracks(self.robot, self.target, tracks, timestamp_us=st // 1000)
            except (ValueError, OverflowError) as e:
                return self._drop("invalid", str(e))
            except OSError as e:
                self.get_logger().error(f"send: {e}", throttle_duration_sec=1.0)
                return
            self.counters["sent"] += 1
            self.last_sent_ns, self.last_send_wall = st, now
            self.last_ids = (now, {t.id for t in tracks})

        def _valid_target(self, tid):
            seen_at, ids = self.last_ids
            return tid in ids and time.time_ns() - seen_at < 1_000_000_000

        def _on_target(self, msg):
            if not self._valid_target(msg.data):
                return self._drop("unknown_target", f"id {msg.data} is not among the tracked people")
            self.target = msg.data
            self.get_logger().info(f"following {self.target}")

        def _on_params(self, params):
            for prm in params:
                if prm.name == "target_id":
                    v = prm.value
                    if v is not None and v >= 0 and not self._valid_target(v):
                        self.counters["unknown_target"] += 1
                        return SetParametersResult(successful=False,
                                                   reason=f"id {v} is not among the tracked people")
                    self.target = v if v is not None and v >= 0 else None
                elif prm.name == "operator":
                    self.operator = prm.value
            return SetParametersResult(successful=True)

        def _on_resume(self, msg):
            who = msg.data or self.operator
            try:
                self.sender.send_resume(who)
            except (ValueError, OverflowError) as e:   # e.g. a name over 32 bytes
                self.counters["resume_failed"] += 1
                self.get_logger().error(f"resume refused: {e}")
                return
            except OSError as e:
                self.counters["resume_failed"] += 1
                self.get_logger().error(f"resume: send: {e}")
                return
            self.counters["resume_sent"] += 1
            self.get_logger().info(f"resume sent (operator {who!r})")

        # ------------------------------------------------------------ firmware -> ROS
        def _poll_telemetry(self):
            for _ in range(64):
                try:
                    data = self.tel.recv(wire.MAX_DATAGRAM + 16)
                except BlockingIOError:
                    return
                except OSError:
                    return
                try:
                    _, _, ts, t = wire.decode_telemetry(self.key, data)
                except ValueError:
                    self.counters["tel_bad_datagram"] += 1
                    continue
                if ts < wire.now_us() - self.tel_max_age_us:
                    self.counters["tel_stale"] += 1
                    continue
                if self.last_tel_ts is not None and ts <= self.last_tel_ts:
                    self.counters["tel_replayed"] += 1
                    continue
                self.last_tel_ts = ts
                self.counters["telemetry"] += 1
                self.last_tel = (ts, t)
                self._publish_telemetry(ts, t)

        def _publish_telemetry(self, ts, t):
            stamp = ros_time(ts)
            cmd = TwistStamped()
            cmd.header.stamp, cmd.header.frame_id = stamp, self.base_frame
            cmd.twist.linear.x, cmd.twist.angular.z = float(t["released"][0]), float(t["released"][1])
            self.pub_cmd.publish(cmd)
            for pub, pts in ((self.pub_goal, t["goals"]), (self.pub_opt, t["optimal"])):
                path = Path()
                path.header.stamp, path.header.frame_id = stamp, self.tracking_frame
                for pt in pts:
                    ps = PoseStamped()
                    ps.header = path.header
                    ps.pose.position.x, ps.pose.position.y = float(pt[0]), float(pt[1])
                    th = pt[2] if len(pt) > 2 else 0.0
                    ps.pose.orientation.z, ps.pose.orientation.w = math.sin(th / 2), math.cos(th / 2)
                    path.poses.append(ps)
                pub.publish(path)
            self.pub_cand.publish(self._candidate_markers(stamp, t))
            if self._diag_level(t) != getattr(self, "_last_level", None):
                self._publish_diagnostics()   # state changes are published at once

        def _candidate_markers(self, stamp, t):
            arr = MarkerArray()
            clear = Marker(action=Marker.DELETEALL)
            clear.header.stamp, clear.header.frame_id = stamp, self.tracking_frame
            arr.markers.append(clear)

            def marker(ns, mid, mtype, x, y, size, rgb, text=""):
                m = Marker(ns=ns, id=mid, type=mtype, action=Marker.ADD, text=text)
                m.header.stamp, m.header.frame_id = stamp, self.tracking_frame
                m.pose.position.x, m.pose.position.y = float(x), float(y)
                m.pose.orientation.w = 1.0
                m.scale.x = m.scale.y = m.scale.z = size
                m.color.r, m.color.g, m.color.b = rgb
                m.color.a = 1.0
                arr.markers.append(m)
                return m

            if t["point"] is not None:
                x, y = t["point"]
                marker("chosen_point", 0, Marker.SPHERE, x, y, 0.3,
                       cost_color(t["total"], self.cost_scale))
                terms = " ".join(f"{n} {v:.2f}"
                                 for n, v in zip(wire.SAMPLE_CRITIC_NAMES, t["critics"]))
                m = marker("chosen_point", 1, Marker.TEXT_VIEW_FACING, x, y, 0.15,
                           (1.0, 1.0, 1.0), f"cost {t['total']:.2f}: {terms}")
                m.pose.position.z = 0.5
            # every candidate, by cost among this cycle's feasible ones; the chosen one larger
            cands = t.get("candidates", [])
            chosen = chosen_candidate(cands, t["point"])
            for i, (c, rgb) in enumerate(zip(cands, candidate_colors(cands))):
                m = marker("candidates", i, Marker.SPHERE, c["x"], c["y"],
                           CHOSEN_CANDIDATE_SIZE if i == chosen else CANDIDATE_SIZE, rgb)
                m.color.a = 0.9 if c["feasible"] else 0.6
            if t["target"] is not None:
                m = marker("target", 0, Marker.CYLINDER, *t["target"], 0.5, (0.1, 0.4, 1.0))
                m.scale.z = 1.7
            for i, (x, y) in enumerate(t["people"]):
                m = marker("people", i, Marker.CYLINDER, x, y, 0.5, (0.6, 0.6, 0.6))
                m.scale.z = 1.7
            return arr

        def _diag_level(self, t):
            if t is None:
                return DiagnosticStatus.STALE
            if t["reaction"] >= 3 or t["faults"] & ~0b11 or t["latched"]:
                return DiagnosticStatus.ERROR
            if t["reaction"] != 0 or t["faults"] or t["status"] != 0:
                return DiagnosticStatus.WARN
            return DiagnosticStatus.OK

        def _publish_diagnostics(self):
            arr = DiagnosticArray()
            arr.header.stamp = self.get_clock().now().to_msg()
            fw = DiagnosticStatus(name="adap_rpf: firmware", hardware_id="scout_mini")
            t = None
            if self.last_tel is not None and wire.now_us() - self.last_tel[0] <= self.tel_max_age_us:
                ts, t = self.last_tel
            fw.level = self._diag_level(t)
            self._last_level = fw.level
            if t is None:
                fw.message = "no telemetry"
            else:
                status = wire.STATUS_NAMES.get(t["status"], str(t["status"]))
                reaction = wire.REACTION_NAMES.get(t["reaction"], str(t["reaction"]))
                faults = wire.fault_names(t["faults"])
                latched = wire.fault_names(t["latched"])
                fw.message = (f"{status}; watchdog {reaction}"
                              + (f"; {', '.join(faults)}" if faults else "")
                              + (f"; latched until an operator resume: {', '.join(latched)}"
                                 if latched else ""))
                kv = {"cycle": t["cycle"], "timestamp_us": ts, "status": status,
                      "reaction": reaction, "faults": ", ".join(faults) or "none",
                      "fault_bits": f"0x{t['faults']:04x}",
                      "latched": ", ".join(latched) or "none",
                      "latched_bits": f"0x{t['latched']:04x}",
                      "latency_us": t["latency_us"],
                      "control": wire.CONTROL_NAMES.get(t["control"], str(t["control"])),
                      "planned_v": t["planned"][0], "planned_omega": t["planned"][1],
                      "released_v": t["released"][0], "released_omega": t["released"][1],
                      "robot_x": t["robot"][0], "robot_y": t["robot"][1],
                      "robot_theta": t["robot"][2],
                      "target": "none" if t["target"] is None else f"{t['target'][0]!r} {t['target'][1]!r}",
                      "people": len(t["people"]), "cost_total": t["total"],
                      "compute_us": t["compute_us"], "max_wake_late_us": t["max_wake_late_us"],
                      "overruns": t["overruns"], "rejected": t["rejected"]}
                for n, v in zip(wire.SAMPLE_CRITIC_NAMES, t["critics"]):
                    kv[f"cost_{n}"] = v
                for n, v in zip(wire.MPPI_CRITIC_NAMES, t["rollout_critics"]):
                    kv[f"rollout_cost_{n}"] = v
                fw.values = [KeyValue(key=k, value=str(v)) for k, v in kv.items()]
            br = DiagnosticStatus(name="adap_rpf: bridge", hardware_id="scout_mini")
            dropped = sum(self.counters[k] for k in DROP_REASONS)
            # rate limiting is expected with a fast tracker: it does not make the level WARN
            bad = dropped - self.counters["rate_limited"]
            br.level = DiagnosticStatus.OK if bad == 0 else DiagnosticStatus.WARN
            br.message = f"{self.counters['sent']} tracks messages sent, {dropped} dropped"
            br.values = [KeyValue(key="target_id", value=str(self.target))] + [
                KeyValue(key=k, value=str(v)) for k, v in self.counters.items()]
            arr.status = [fw, br]
            self.pub_diag.publish(arr)

    rclpy.init(args=argv)
    try:
        node = Bridge()
    except (ValueError, OSError) as e:
        print(f"adap_rpf_bridge: {e}", file=sys.stderr)
        rclpy.shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
