#!/usr/bin/env python3
"""Check exported JointTrajectory YAML files against the ROS 2 Humble message definitions.

Usage: scripts/check_ros2.py [--max-points N] FILE.yaml [FILE.yaml ...]

Each file (written by `raffaello robot`) is a YAML stream of one message per goal (approach,
run, return, sent in order). Every document is parsed with PyYAML and built, field by field, into
the `trajectory_msgs/msg/JointTrajectory` message class of the `rosbags` type store for ROS 2
Humble (`get_typestore(Stores.ROS2_HUMBLE)`): every field the definition names must be present
and no other; base types are checked against their range (int32, uint32) and kind (float64,
string); sequences of float64 become numpy arrays. The message is then serialised to CDR and
deserialised again, and the round trip must give the same values. Extra checks the type system
cannot state: every point's arrays have the joint count (effort may be empty), nanosec < 1e9,
time_from_start strictly increasing; across the goals of a file: each goal at most N points
(default 200, MotoROS2's limit), its first point at time_from_start 0, at rest where the goal
before ends (positions equal, velocities and accelerations zero). Prints one line per file;
exit status 1 if any fails.
"""

import sys

import numpy as np
import yaml
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_HUMBLE)
RANGES = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
}


class Bad(Exception):
    pass


def build(typename, value, path):
    """The rosbags message object of `typename` from the parsed YAML `value`."""
    if not isinstance(value, dict):
        raise Bad(f"{path}: expected a mapping for {typename}, got {type(value).__name__}")
    _, fields = TS.fielddefs[typename]
    names = [f[0] for f in fields]
    extra = set(value) - set(names)
    if extra:
        raise Bad(f"{path}: fields not in {typename}: {sorted(extra)}")
    missing = [n for n in names if n not in value]
    if missing:
        raise Bad(f"{path}: {typename} lacks {missing}")
    args = {}
    for name, (kind, detail) in fields:
        args[name] = field(kind, detail, value[name], f"{path}.{name}")
    return TS.types[typename](**args)


def base(btype, v, path):
    if btype == "string":
        if not isinstance(v, str):
            raise Bad(f"{path}: expected a string, got {v!r}")
        return v
    if btype in ("float64", "float32"):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise Bad(f"{path}: expected a number, got {v!r}")
        return float(v)
    if btype in RANGES:
        lo, hi = RANGES[btype]
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise Bad(f"{path}: expected {btype}, got {v!r}")
        return v
    raise Bad(f"{path}: base type {btype} not handled")


def field(kind, detail, v, path):
    k = kind.name
    if k == "BASE":
        return base(detail[0], v, path)
    if k == "NAME":
        return build(detail, v, path)
    if k in ("SEQUENCE", "ARRAY"):
        (ekind, edetail), count = detail
        if not isinstance(v, list):
            raise Bad(f"{path}: expected a list, got {type(v).__name__}")
        if k == "ARRAY" and len(v) != count:
            raise Bad(f"{path}: expected {count} entries, got {len(v)}")
        items = [field(ekind, edetail, x, f"{path}[{i}]") for i, x in enumerate(v)]
        if ekind.name == "BASE" and edetail[0] in ("float64", "float32"):
            return np.array(items, dtype=np.float64)
        return items
    raise Bad(f"{path}: node type {k} not handled")


def check_msg(doc, where):
    msg = build("trajectory_msgs/msg/JointTrajectory", doc, where)
    n = len(msg.joint_names)
    if n == 0 or len(set(msg.joint_names)) != n:
        raise Bad(f"{where}: joint_names empty or repeated")
    prev = None
    for i, p in enumerate(msg.points):
        for name in ("positions", "velocities", "accelerations", "effort"):
            a = getattr(p, name)
            if not (len(a) == n or (name in ("effort", "accelerations") and len(a) == 0)):
                raise Bad(f"{where}.points[{i}].{name}: {len(a)} entries for {n} joints")
        if p.time_from_start.nanosec >= 10**9:
            raise Bad(f"{where}.points[{i}].time_from_start.nanosec >= 1e9")
        t = p.time_from_start.sec * 10**9 + p.time_from_start.nanosec
        if prev is not None and t <= prev:
            raise Bad(f"{where}.points[{i}]: time_from_start does not increase")
        prev = t
    cdr = TS.serialize_cdr(msg, "trajectory_msgs/msg/JointTrajectory")
    back = TS.deserialize_cdr(cdr, "trajectory_msgs/msg/JointTrajectory")
    if back.joint_names != msg.joint_names or len(back.points) != len(msg.points):
        raise Bad(f"{where}: CDR round trip changed the message")
    for a, b in zip(msg.points, back.points):
        if not (np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
                and np.array_equal(a.accelerations, b.accelerations)
                and a.time_from_start.sec == b.time_from_start.sec
                and a.time_from_start.nanosec == b.time_from_start.nanosec):
            raise Bad(f"{where}: CDR round trip changed a point")
    return msg, len(cdr)


def check(path, max_points):
    with open(path, encoding="utf-8") as f:
        docs = [d for d in yaml.safe_load_all(f) if d is not None]
    if not docs:
        raise Bad("no message")
    total, cdr_bytes, last, dur = [], 0, None, 0.0
    for g, doc in enumerate(docs):
        msg, nbytes = check_msg(doc, f"goal[{g}]")
        cdr_bytes += nbytes
        pts = msg.points
        if len(pts) > max_points:
            raise Bad(f"goal[{g}]: {len(pts)} points, more than {max_points}")
        t0 = pts[0].time_from_start
        if t0.sec != 0 or t0.nanosec != 0:
            raise Bad(f"goal[{g}]: the first point is not at time_from_start 0")
        if last is not None:
            first = pts[0]
            if not (np.array_equal(first.positions, last.positions)
                    and not np.any(first.velocities) and not np.any(first.accelerations)
                    and not np.any(last.velocities) and not np.any(last.accelerations)):
                raise Bad(f"goal[{g}]: does not start at rest where goal[{g - 1}] ends")
        last = pts[-1]
        dur += last.time_from_start.sec + 1e-9 * last.time_from_start.nanosec
        total.append(len(pts))
    n = len(msg.joint_names)
    return (f"{n} joints, {len(docs)} goals of {'+'.join(map(str, total))} points, {dur:.3f} s, "
            f"{cdr_bytes} bytes of CDR")


def main(argv):
    args = argv[1:]
    max_points = 200
    if len(args) >= 2 and args[0] == "--max-points":
        max_points = int(args[1])
        args = args[2:]
    if not args:
        print(__doc__)
        return 2
    failed = 0
    for path in args:
        try:
            print(f"ok   {path}: {check(path, max_points)}")
        except (Bad, yaml.YAMLError, TypeError, ValueError) as e:
            failed += 1
            print(f"FAIL {path}: {e}")
    print(f"{len(args) - failed} of {len(args)} files are valid ROS 2 Humble "
          f"trajectory_msgs/msg/JointTrajectory goals (at most {max_points} points each)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
