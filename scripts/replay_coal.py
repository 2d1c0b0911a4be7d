#!/usr/bin/env python3
"""Outside replay of every exported run of a `raffaello robot` folder with pinocchio + coal.

For every run (piece) that ROBOT_DIR/summary.json lists, this script takes the coordinated
JointTrajectory goal(s) the program wrote (one or more YAML files or YAML documents whose
joint_names cover every joint of the per-piece URDF, consecutive in time), the per-piece URDF
`ID.urdf` and the run's facility file (`[margins]`, `[motion]`), and replays the run as
ros2_controllers' joint_trajectory_controller would:

- interpolation per axis between consecutive points (p, v, a) at t_k, t_k+1 (T = t_k+1 - t_k):
  quintic Hermite when both points carry accelerations, cubic Hermite when they carry velocities
  only, linear otherwise (the coefficients of ros2_controllers'
  joint_trajectory_controller/src/trajectory.cpp, `Trajectory::interpolate_between_points`);
  the last point holds after the end; goals after the first start where the previous one ends
  (a goal's first point at the previous goal's last time is the same point), and the joint
  between goals is reported (position jump: a problem; speed at a goal's end: counted);
- controller steps at RATE Hz (default 250) from 0 to the end, plus every trigger time of
  `ID_run.json` and every goal boundary (as the program's own rehearsal does);
- FK with pinocchio (PyPI `pin`, urdfdom parser) of the per-piece URDF at every step;
- distances with coal (through pinocchio's GeometryModel of the URDF's collision shapes, the
  planner's capsules written as cylinder + end spheres) between every pair of bodies the
  program's verdict judges: robot 1 x robot 2 (6 x 6 capsules: base, turret, upper arm, forearm,
  wrist, payload), robot x cage walls (the 5 moving capsules of each robot x 6 walls) and
  robot x lamp (6 capsules of each robot). A cage wall is the half-space beyond the inner face
  of its URDF box (coal.Halfspace; the boxes are 2 cm thick, and a body pushed through a wall
  would look outside its box). The mockup plug and the rail beam are not judged by the verdict
  and are not judged here. The rows are those of the verdict:
  robot-robot `m_r - dist`, cage and lamp `m_d - dist` (m_r = [margins] robot, m_d = [margins]
  distance; <= 0 holds); dist < 0 is a penetration.
- limits: joint positions against the URDF's [lower, upper], speeds against the URDF's velocity
  (the rail, r1_rail or r2_rail when it carries robot 2, also against [motion] rail_max_speed),
  accelerations and jerks against [motion] max_acceleration / max_jerk (rail:
  rail_max_acceleration / rail_max_jerk). The peaks are exact per segment (roots of the next
  derivative of each polynomial), not only at the steps.
- agreement with the program's rehearsal (`ID_rehearsal.json`, else the summary's
  `rehearsal`): per part and group, the worst row the replay finds against the one the
  rehearsal reports, for the collision groups (robot_robot, robot_cage, robot_lamp, in m; the
  1e-4 m tolerance of issue #37) and, as information, joint_angle (with [margins]
  joint_angle_deg), joint_speed (with [margins] joint_speed, and the chord speed between steps
  as the verdict takes it) and reach (shoulder -> wrist centre against the arm's window over
  joint 3's range, found on the URDF, with [margins] distance).

Exact distances of all ~600 shape pairs cost about 1 ms per step, so coal is asked where a
distance can matter. Each body (the shapes of one verdict capsule: a cylinder and its end
spheres, over one or two links) has a bounding capsule, the axis of its longest shape with the
least radius that holds all its shapes at every step (for the URDF's cylinder + end spheres:
the capsule itself). For every body pair at every step a lower bound of the distance follows
from the two axes (segment-segment distance less both radii; for a cage wall, the signed
distance of the axis to the wall's inner plane less the radius, the wall lying beyond that
plane). Per part and group, coal then computes the body pairs in the order of their bounds
(the distance of a body pair is the least coal distance over its shape pairs), until the bound
reaches the least distance found less TIE = 1e-9 m and the margin: the reported minima are
coal's own within 1e-9 m, and every step inside the margin (so every penetration) is computed.
An audit (--audit K, default every 250 steps = 1 s of replay) computes every shape pair with
coal and reports the largest amount by which a bound exceeds coal's distance (above 1e-8 m, ten
times coal's GJK tolerance: a problem of this script, reported). --audit 1 is the brute force (coal on every pair at every
step).

Frames and units: the URDF's world = facility frame F, metres, radians, seconds of
time_from_start. Files are found through summary.json (`files`, `folder`, `goals` when given),
relative to ROBOT_DIR, its piece folder, or anywhere below ROBOT_DIR by name, so that refused
runs in a folder of their own are found too. The facility file is taken from --facility, else
ROBOT_DIR/<folder>/facility.toml, ROBOT_DIR/<ID>_facility.toml, or MAP_DIR/legs/<folder>/
facility.toml (--map, or the summary's `map` / `map_dir`).

Usage: scripts/replay_coal.py ROBOT_DIR [--map MAP_DIR] [--facility FILE] [--rate 250]
           [--tol 1e-4] [--breach-tol 1e-9] [--audit 250] [--max-points 200] [--only ID ...]
           [--json OUT.json]
       scripts/replay_coal.py --self-test   (this script's arithmetic against brute force and coal)
Prints one line per run and a total. A run passes when it has no penetration, no limit
violation, no clearance inside the facility's margin (a row above --breach-tol, default 1e-9 m:
coal and the verdict agree to ~2e-11 m) and agrees with the rehearsal's collision margins within
--tol. Goals longer than --max-points
(MotoROS2's 200 per FollowJointTrajectory goal) are counted and printed, not judged.
Exit status 1 when a run the program calls runnable does not pass (or cannot be read), 2 when
ROBOT_DIR/summary.json cannot be read, 0 otherwise.
"""

import argparse
import json
import math
import sys
import time
import tomllib
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import yaml

try:
    Loader = yaml.CSafeLoader
except AttributeError:  # PyYAML without libyaml
    Loader = yaml.SafeLoader

CAPSULES = ["base", "turret", "upper_arm", "forearm", "wrist", "payload"]
CAGE_PLANES = ["floor", "ceiling", "wall_xmin", "wall_xmax", "wall_ymin", "wall_ymax"]
GROUPS = ["robot_robot", "robot_cage", "robot_lamp"]
INFO_GROUPS = ["joint_angle", "joint_speed", "reach"]
# URDF link -> verdict capsule (robot prefix stripped); links not named here are not judged.
# The verdict capsule of each arm link, by the link's place in the chain: `base_link`, then the
# child links of joints 1-6 (found on the URDF, so any arm's link names work).
CHAIN_CAPSULES = ["turret", "upper_arm", "forearm", "forearm", "wrist", "wrist"]
TIE = 1e-9  # a bound within this of the least distance found does not send the pair to coal [m]


class Bad(Exception):
    """Input that cannot be read: the message names the file and the field."""


# ---------------------------------------------------------------- reading the folder


def find_file(root, folder, name, index):
    """The path of an exported file named `name` (possibly with a folder part)."""
    for c in (root / name, root / folder / name if folder else None):
        if c is not None and c.is_file():
            return c
    hits = index.get(Path(name).name, [])
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        near = [h for h in hits if folder and folder in h.parts]
        if len(near) == 1:
            return near[0]
        raise Bad(f"{root}: {len(hits)} files named {Path(name).name}: {[str(h) for h in hits]}")
    return None


def goal_files(piece, root, index):
    """The YAML files that may hold the run's goals, in the summary's order."""
    names = []
    g = piece.get("goals")
    if isinstance(g, list):
        for x in g:
            names.append(x.get("file") if isinstance(x, dict) else x)
    names += [f for f in piece.get("files", []) if str(f).endswith((".yaml", ".yml"))]
    out, seen = [], set()
    for n in names:
        if not n:
            continue
        p = find_file(root, piece.get("folder"), n, index)
        if p is not None and p not in seen:
            seen.add(p)
            out.append(p)
    if not out:  # a summary without file lists: the coordinated file by the piece's name
        for n in (f"{piece['leg']}.yaml",):
            p = find_file(root, piece.get("folder"), n, index)
            if p is not None:
                out.append(p)
    return out


def ns(stamp, where):
    try:
        sec, nsec = stamp["sec"], stamp["nanosec"]
    except (KeyError, TypeError):
        try:  # ROS 1
            sec, nsec = stamp["secs"], stamp["nsecs"]
        except (KeyError, TypeError):
            raise Bad(f"{where}: time_from_start has no sec/nanosec") from None
    return int(sec) * 10**9 + int(nsec)


def read_goals(paths, joints):
    """The coordinated goals among the YAML documents of `paths`: list of dicts with t [s],
    positions, velocities, accelerations (points x joints, model order; None when absent)."""
    goals = []
    for path in paths:
        try:
            docs = list(yaml.load_all(path.read_text(encoding="utf-8"), Loader=Loader))
        except yaml.YAMLError as e:
            raise Bad(f"{path}: not YAML: {e}") from None
        for di, doc in enumerate(docs):
            if not isinstance(doc, dict):
                continue
            msg = doc.get("trajectory", doc)  # a FollowJointTrajectory goal or a bare message
            names = msg.get("joint_names") if isinstance(msg, dict) else None
            if not names or not set(joints) <= set(names):
                continue  # a per-robot message, or not a JointTrajectory
            col = [names.index(j) for j in joints]
            pts = msg.get("points") or []
            where = f"{path} document {di + 1}"
            if len(pts) < 1:
                raise Bad(f"{where}: no points")

            def arr(key, k, p, n=len(names)):
                a = p.get(key)
                if a is None or len(a) == 0:
                    return None
                if len(a) != n:
                    raise Bad(f"{where}: points[{k}].{key} has {len(a)} entries for {n} joints")
                return [float(a[c]) for c in col]

            t, P, V, A = [], [], [], []
            for k, p in enumerate(pts):
                t.append(ns(p.get("time_from_start"), f"{where}: points[{k}]") * 1e-9)
                pos = arr("positions", k, p)
                if pos is None:
                    raise Bad(f"{where}: points[{k}].positions empty")
                P.append(pos)
                V.append(arr("velocities", k, p))
                A.append(arr("accelerations", k, p))
            if any(b <= a for a, b in zip(t, t[1:])):
                raise Bad(f"{where}: time_from_start does not increase")
            goals.append({"file": str(path), "doc": di, "t": np.array(t), "P": np.array(P),
                          "V": V, "A": A, "points": len(pts)})
    return goals


def chain(goals):
    """One timeline from consecutive goals. A goal whose first time is at or after the previous
    goal's end is taken as absolute; otherwise it is shifted to start where the previous one
    ends (each goal's time_from_start counts from its own start). Returns the points and the
    boundary report (jump of positions, velocities at the joint between goals)."""
    t_all, P, V, A, bounds = [], [], [], [], []
    end = 0.0
    for gi, g in enumerate(goals):
        t = g["t"]
        off = 0.0 if (gi == 0 or t[0] >= end - 1e-9 and t[0] > 0) else end - t[0]
        t = t + off
        g["offset"] = off
        k0 = 0
        if gi > 0:
            jump = float(np.max(np.abs(g["P"][0] - P[-1])))
            v_end = 0.0 if V[-1] is None else float(np.max(np.abs(V[-1])))
            v_start = 0.0 if g["V"][0] is None else float(np.max(np.abs(g["V"][0])))
            bounds.append({"goal": gi, "t": float(t[0]), "position_jump": jump,
                           "end_speed": v_end, "start_speed": v_start,
                           "gap_s": float(t[0] - end)})
            if abs(t[0] - end) < 1e-9:
                k0 = 1  # the same point at the same time: one point of the timeline
        for k in range(k0, len(t)):
            t_all.append(float(t[k]))
            P.append(g["P"][k])
            V.append(g["V"][k])
            A.append(g["A"][k])
        end = float(t[-1])
    return np.array(t_all), P, V, A, bounds


# ---------------------------------------------------------------- interpolation


def coefficients(t, P, V, A):
    """Per segment and axis, polynomial coefficients c0..c5 in local time s in [0, T]
    (joint_trajectory_controller: quintic with accelerations, cubic with velocities, linear
    otherwise). Returns (C [segments x axes x 6], T [segments], kinds)."""
    n, na = len(t), len(P[0])
    C = np.zeros((n - 1, na, 6))
    T = np.diff(t)
    kinds = []
    for k in range(n - 1):
        h = T[k]
        p0, p1 = P[k], P[k + 1]
        C[k, :, 0] = p0
        if V[k] is not None and V[k + 1] is not None:
            v0, v1 = np.array(V[k]), np.array(V[k + 1])
            if A[k] is not None and A[k + 1] is not None:
                a0, a1 = np.array(A[k]), np.array(A[k + 1])
                C[k, :, 1] = v0
                C[k, :, 2] = 0.5 * a0
                C[k, :, 3] = (-20 * p0 + 20 * p1 - 3 * a0 * h**2 + a1 * h**2 - 12 * v0 * h - 8 * v1 * h) / (2 * h**3)
                C[k, :, 4] = (30 * p0 - 30 * p1 + 3 * a0 * h**2 - 2 * a1 * h**2 + 16 * v0 * h + 14 * v1 * h) / (2 * h**4)
                C[k, :, 5] = (-12 * p0 + 12 * p1 - a0 * h**2 + a1 * h**2 - 6 * v0 * h - 6 * v1 * h) / (2 * h**5)
                kinds.append("quintic")
            else:
                C[k, :, 1] = v0
                C[k, :, 2] = (-3 * p0 + 3 * p1 - 2 * v0 * h - v1 * h) / h**2
                C[k, :, 3] = (2 * p0 - 2 * p1 + v0 * h + v1 * h) / h**3
                kinds.append("cubic")
        else:
            C[k, :, 1] = (p1 - p0) / h
            kinds.append("linear")
    return C, T, kinds


def derivative(C):
    """Coefficients of d/ds of polynomials C[..., 0..5] (same shape, top coefficient 0)."""
    D = np.zeros_like(C)
    for i in range(1, 6):
        D[..., i - 1] = i * C[..., i]
    return D


def evaluate(C, T, t_pts, times):
    """Position, velocity, acceleration, jerk of every axis at `times` ([4 x steps x axes])."""
    k = np.clip(np.searchsorted(t_pts, times, side="right") - 1, 0, len(T) - 1)
    s = np.clip(times - t_pts[k], 0.0, T[k])[:, None]
    out = []
    c = C[k]
    for _ in range(4):
        v = c[..., 5]
        for i in (4, 3, 2, 1, 0):
            v = v * s + c[..., i]
        out.append(v)
        c = derivative(c)
    return np.array(out)


def real_roots_in(c, T):
    """Real roots in (0, T) of the polynomials c[n, 0..deg] (ascending), per row: an array
    [n x deg] with NaN where there is none. Rows are grouped by their actual degree and the
    roots are the eigenvalues of the companion matrices (numpy.roots, batched)."""
    n, m = c.shape
    out = np.full((n, m - 1), np.nan)
    scale = np.max(np.abs(c), axis=1)
    deg = np.zeros(n, dtype=int)
    for i in range(m):
        deg = np.where(np.abs(c[:, i]) > 1e-14 * scale, i, deg)
    for d in range(1, m):
        rows = np.nonzero(deg == d)[0]
        if len(rows) == 0:
            continue
        lead = c[rows, d]
        comp = np.zeros((len(rows), d, d))
        comp[:, 0, :] = -c[rows, d - 1::-1][:, :d] / lead[:, None]
        if d > 1:
            comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
        r = np.linalg.eigvals(comp)
        h = T[rows][:, None]
        ok = (np.abs(r.imag) <= 1e-9 * np.maximum(1.0, np.abs(r.real))) & (r.real > 0) & (r.real < h)
        out[rows, :d] = np.where(ok, r.real, np.nan)
    return out


def polyval_rows(c, s):
    """Polynomials c[n, 0..] (ascending) at s[n, k]."""
    v = np.zeros_like(s)
    for i in range(c.shape[1] - 1, -1, -1):
        v = v * s + c[:, i : i + 1]
    return v


def peaks(C, T):
    """Exact max |x^(d)| per segment and axis for d = 0..3, and the position minimum/maximum
    (extremes at the segment ends and at the real roots of the next derivative in (0, T))."""
    ns_, na = C.shape[:2]
    Ds = [C.reshape(ns_ * na, 6)]
    for _ in range(4):
        Ds.append(derivative(Ds[-1]))
    Tr = np.repeat(T, na)
    out = np.zeros((4, ns_, na))
    for d in range(4):
        cand = np.concatenate([np.zeros((ns_ * na, 1)), Tr[:, None], real_roots_in(Ds[d + 1], Tr)], axis=1)
        vals = polyval_rows(Ds[d], np.nan_to_num(cand, nan=0.0))
        vals = np.where(np.isnan(cand), np.nan, vals)
        out[d] = np.nanmax(np.abs(vals), axis=1).reshape(ns_, na)
        if d == 0:
            pmin = np.nanmin(vals, axis=1).reshape(ns_, na)
            pmax = np.nanmax(vals, axis=1).reshape(ns_, na)
    return out, pmin, pmax


# ---------------------------------------------------------------- geometry


def seg_seg(a0, a1, b0, b1):
    """Distance between segments a0-a1 and b0-b1, row-wise over arrays [n x 3] (Ericson,
    Real-Time Collision Detection 5.1.9, clamped; degenerate segments handled)."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    eps = 1e-18
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1), 0, 1), 0.0)
        s = np.where(a <= eps, 0.0, s)
        tt = np.where(e > eps, (b * s + f) / np.where(e > eps, e, 1), 0.0)
        # t outside [0, 1]: clamp it and recompute s for the clamped t
        t_c = np.clip(tt, 0, 1)
        s2 = np.where(a > eps, np.clip((t_c * b - c) / np.where(a > eps, a, 1), 0, 1), 0.0)
        s = np.where((tt < 0) | (tt > 1) | (e <= eps), s2, s)
        tt = t_c
    p = a0 + d1 * s[:, None]
    q = b0 + d2 * tt[:, None]
    return np.linalg.norm(p - q, axis=1)


class Cell:
    """The per-piece URDF in pinocchio, its collision shapes sorted into the verdict's bodies,
    the judged shape pairs registered as collision pairs."""

    def __init__(self, urdf):
        self.model = pin.buildModelFromUrdf(str(urdf))
        self.gm = pin.buildGeomFromUrdf(self.model, str(urdf), pin.COLLISION)
        self.data = self.model.createData()
        m = self.model
        self.joints = [m.names[j] for j in range(1, m.njoints)]
        for j in range(1, m.njoints):
            if m.joints[j].nq != 1:
                raise Bad(f"{urdf}: joint {m.names[j]} has {m.joints[j].nq} coordinates")
        self.idx_q = [m.joints[j].idx_q for j in range(1, m.njoints)]
        self.lower = np.array([m.lowerPositionLimit[i] for i in self.idx_q])
        self.upper = np.array([m.upperPositionLimit[i] for i in self.idx_q])
        self.velocity = np.array([m.velocityLimit[i] for i in self.idx_q])
        # bodies: (robot, capsule) for robots, ("cage", plane), ("lamp", None)
        self.shapes = []  # (object index, body, kind, radius, half length, box)
        # The rail's prismatic joint: r1_rail, or r2_rail when the rail carries robot 2.
        rails = [n for n in self.joints if n.endswith("_rail")]
        if len(rails) != 1:
            raise Bad(f"{urdf}: {len(rails)} rail joints (*_rail), expected 1: {rails}")
        self.rail = rails[0]
        # Each robot's revolute joints in chain order (the rail is prismatic) and the capsule of
        # each joint's child link.
        self.arm_joints = {}
        self.axis_of = {}
        link_capsule = {}
        for r in (1, 2):
            revs = [j for j in range(1, m.njoints)
                    if m.names[j].startswith(f"r{r}_") and m.names[j] != self.rail]
            if len(revs) != 6:
                raise Bad(f"{urdf}: robot {r} has {len(revs)} revolute joints, expected 6")
            self.arm_joints[r] = revs
            for k, j in enumerate(revs):
                self.axis_of[m.names[j]] = k
            link_capsule[f"r{r}_base_link"] = "base"
            for k, j in enumerate(revs):
                kids = [f.name for f in m.frames if f.type == pin.FrameType.BODY
                        and m.frames[f.parentFrame].name == m.names[j]]
                if len(kids) != 1:
                    raise Bad(f"{urdf}: joint {m.names[j]} has child links {kids}")
                link_capsule[kids[0]] = CHAIN_CAPSULES[k]
        # The lab robot that carries the camera (the facility's [roles] camera: r1_camera, or
        # r2_camera when robot 2 does); the other carries the mockup. The verdict's pair rows
        # name the camera robot first.
        cams = sorted({int(f.name[1]) for f in m.frames if f.name in ("r1_camera", "r2_camera")})
        if len(cams) != 1:
            raise Bad(f"{urdf}: {len(cams)} camera frames (r1_camera, r2_camera), expected 1")
        self.cam_robot = cams[0]
        self.mockup_robot = 3 - self.cam_robot
        payloads = ((self.cam_robot, "tool0"), (self.mockup_robot, "mockup"))
        cage = []
        for i, o in enumerate(self.gm.geometryObjects):
            link = m.frames[o.parentFrame].name
            body = None
            if link.startswith(("r1_", "r2_")):
                rob, rest = int(link[1]), link[3:]
                if link in link_capsule:
                    body = (rob, link_capsule[link])
                elif (rob, rest) in payloads:
                    body = (rob, "payload")
            elif link == "lamp":
                body = ("lamp", None)
            elif link == "cage":
                cage.append(i)
                continue
            if body is None:
                continue  # plug, rail beam: not judged by the verdict
            g = o.geometry
            kind = type(g).__name__
            if kind == "Cylinder":
                rad, half = g.radius, g.halfLength
            elif kind == "Sphere":
                rad, half = g.radius, 0.0
            elif kind == "Capsule":
                rad, half = g.radius, g.halfLength
            else:
                raise Bad(f"{urdf}: collision shape {o.name} of {link} is a {kind}")
            self.shapes.append({"i": i, "body": body, "kind": kind, "r": rad, "h": half})
        # cage walls: boxes just outside the cage planes; the inner face is the plane
        if len(cage) != 6:
            raise Bad(f"{urdf}: {len(cage)} cage boxes, expected 6")
        centres = []
        for i in cage:
            o = self.gm.geometryObjects[i]
            centres.append(np.array(o.placement.translation))
        mid = np.mean(centres, axis=0)
        self.walls = []
        for i, c in zip(cage, centres):
            o = self.gm.geometryObjects[i]
            if type(o.geometry).__name__ != "Box":
                raise Bad(f"{urdf}: cage shape {o.name} is not a box")
            R = np.array(o.placement.rotation)
            hs = np.array(o.geometry.halfSide)
            ax = int(np.argmin(hs))
            n = R[:, ax] * (1.0 if R[:, ax] @ (mid - c) > 0 else -1.0)
            k = int(np.argmax(np.abs(n)))
            name = {(2, 1): "floor", (2, -1): "ceiling", (0, 1): "wall_xmin", (0, -1): "wall_xmax",
                    (1, 1): "wall_ymin", (1, -1): "wall_ymax"}[(k, int(np.sign(n[k])))]
            off = float(n @ c + hs[ax])  # inner face: n . x >= off inside
            self.walls.append({"i": i, "plane": name, "n": n, "off": off})
        if sorted(w["plane"] for w in self.walls) != sorted(CAGE_PLANES):
            raise Bad(f"{urdf}: cage boxes {[w['plane'] for w in self.walls]}, expected one per plane {CAGE_PLANES}")
        # Judged body pairs of the verdict: (group, row name, body a, body b or wall), each with
        # the collision pairs of its shapes (registered in the GeometryModel, computed by coal).
        by = {}
        for s in self.shapes:
            by.setdefault(s["body"], []).append(s)
        missing = [(r, c) for r in (1, 2) for c in CAPSULES if (r, c) not in by]
        if missing or ("lamp", None) not in by:
            raise Bad(f"{urdf}: no collision shapes for {missing or 'the lamp'}")
        self.bodies = by
        self.bpairs = []
        for ca in CAPSULES:
            for cb in CAPSULES:
                c, mk = self.cam_robot, self.mockup_robot
                self.bpairs.append({"group": "robot_robot", "row": f"robots.robot{c}.{ca}.robot{mk}.{cb}",
                                    "a": (c, ca), "b": (mk, cb)})
        for r in (1, 2):
            for c in CAPSULES[1:]:
                for w in self.walls:
                    self.bpairs.append({"group": "robot_cage", "row": f"cage.{w['plane']}.robot{r}.{c}",
                                        "a": (r, c), "wall": w})
        for r in (1, 2):
            for c in CAPSULES:
                self.bpairs.append({"group": "robot_lamp", "row": f"lamp.robot{r}.{c}",
                                    "a": (r, c), "b": ("lamp", None)})
        # A cage wall is the half-space beyond its box's inner face (coal.Halfspace, the
        # verdict's plane): the URDF's boxes are 2 cm thick, and a body through a wall would
        # look outside its box. Robot and lamp pairs are pinocchio collision pairs.
        for w in self.walls:
            w["hs"] = coal.Halfspace(np.array(w["n"], dtype=float), float(w["off"]))
        n = 0
        self.n_shape_pairs = 0
        for bp in self.bpairs:
            bp["sp"] = []
            for sa in by[bp["a"]]:
                if "wall" in bp:
                    bp["sp"].append((sa["i"], bp["wall"]["hs"]))
                else:
                    for sb in by[bp["b"]]:
                        self.gm.addCollisionPair(pin.CollisionPair(sa["i"], sb["i"]))
                        bp["sp"].append(n)
                        n += 1
                self.n_shape_pairs += 1 if "wall" in bp else len(by[bp["b"]])
        self.gd = pin.GeometryData(self.gm)
        for req in self.gd.distanceRequests:
            req.gjk_tolerance = 1e-9
            req.enable_signed_distance = True
        # reach: shoulder (joint 2's origin) -> wrist centre (joint 5's origin)
        self.reach_j = {r: (self.arm_joints[r][1], self.arm_joints[r][4]) for r in (1, 2)}

    def q(self, x):
        q = pin.neutral(self.model)
        for i, v in zip(self.idx_q, x):
            q[i] = v
        return q

    def reach_window(self):
        """The arm's shoulder -> wrist centre distance over joint 3's URDF range (it depends on q3
        only): min and max on a fine grid refined by golden section."""
        j3 = self.joints.index(self.model.names[self.arm_joints[1][2]])
        lo, hi = self.lower[j3], self.upper[j3]
        a, b = self.reach_j[1]

        def d(q3):
            x = np.zeros(len(self.joints))
            x[self.joints.index(self.rail)] = 0.0
            x[j3] = q3
            pin.forwardKinematics(self.model, self.data, self.q(x))
            return float(np.linalg.norm(self.data.oMi[b].translation - self.data.oMi[a].translation))

        grid = np.linspace(lo, hi, 2001)
        vals = np.array([d(g) for g in grid])
        out = []
        for sign in (1.0, -1.0):
            k = int(np.argmin(sign * vals))
            x0, x1 = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
            g = (math.sqrt(5) - 1) / 2
            for _ in range(80):
                c, e = x1 - g * (x1 - x0), x0 + g * (x1 - x0)
                if sign * d(c) < sign * d(e):
                    x1 = e
                else:
                    x0 = c
            out.append(min(d(x0), d(x1), vals[k]) if sign > 0 else max(d(x0), d(x1), vals[k]))
        return out[0], out[1]


# ---------------------------------------------------------------- one run


def facility_of(args, root, piece, summary):
    if args.facility:
        return args.facility
    folder = piece.get("folder") or piece["leg"]
    cands = [root / folder / "facility.toml", root / f"{piece['leg']}_facility.toml"]
    maps = [args.map] if args.map else []
    for k in ("map", "map_dir"):
        if isinstance(summary.get(k), str):
            maps.append(Path(summary[k]))
    for m in maps:
        cands.append(m / "legs" / folder / "facility.toml")
        cands.append(m / "legs" / piece["leg"] / "facility.toml")
    for c in cands:
        if c.is_file():
            return c
    raise Bad(f"piece {piece['leg']}: no facility file (tried {', '.join(map(str, cands))}); pass --map MAP_DIR or --facility")


def is_kind(name, kind):
    """Whether an exported file name is the piece's `kind` JSON (`ID_run.json`, also with a
    marker such as `ID_run.NOT_RUNNABLE.json`)."""
    n = Path(str(name)).name
    return n.endswith(".json") and (n.endswith(f"_{kind}.json") or f"_{kind}." in n)


def run_parts(piece, root, index):
    """Parts (name, t1 [s, rounded to ns]) and trigger times of the run."""
    run = piece.get("run")
    runfile = None
    for f in piece.get("files", []):
        if is_kind(f, "run"):
            runfile = find_file(root, piece.get("folder"), f, index)
    if runfile is None:
        runfile = find_file(root, piece.get("folder"), f"{piece['leg']}_run.json", index)
    rj = json.loads(runfile.read_text()) if runfile else {}
    if not run and rj:
        run = rj.get("run")
    parts = []
    for p in (run or {}).get("parts", []):
        parts.append((p["part"], round(float(p["t1"]) * 1e9) * 1e-9, round(float(p["t0"]) * 1e9) * 1e-9))
    trig = []
    for tr in rj.get("triggers", []):
        if "time_from_start" in tr:
            trig.append(float(tr["time_from_start"]))
    return parts, np.array(sorted(trig)), runfile


def rehearsal_of(piece, root, index):
    for f in piece.get("files", []):
        if is_kind(f, "rehearsal"):
            p = find_file(root, piece.get("folder"), f, index)
            if p:
                return json.loads(p.read_text())
    p = find_file(root, piece.get("folder"), f"{piece['leg']}_rehearsal.json", index)
    if p:
        return json.loads(p.read_text())
    return piece.get("rehearsal")


def replay(piece, root, index, args, summary):
    leg = piece["leg"]
    t_start = time.time()
    folder = piece.get("folder") or leg
    urdf = find_file(root, folder, f"{leg}.urdf", index) or find_file(root, folder, f"{folder}.urdf", index)
    if urdf is None:
        raise Bad(f"piece {leg}: no {leg}.urdf under {root}")
    cell = Cell(urdf)
    fac_path = facility_of(args, root, piece, summary)
    try:
        fac = tomllib.loads(fac_path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise Bad(f"{fac_path}: {e}") from None
    try:
        mg, mo = fac["margins"], fac["motion"]
        m_r, m_d = float(mg["robot"]), float(mg["distance"])
        m_q, m_v = math.radians(float(mg["joint_angle_deg"])), float(mg["joint_speed"])
        acc6, jerk6 = [float(x) for x in mo["max_acceleration"]], [float(x) for x in mo["max_jerk"]]
        rail_v, rail_a, rail_j = (float(mo["rail_max_speed"]), float(mo["rail_max_acceleration"]),
                                  float(mo["rail_max_jerk"]))
    except (KeyError, TypeError, ValueError) as e:
        raise Bad(f"{fac_path}: field {e} missing or not a number ([margins] robot, distance, "
                  "joint_angle_deg, joint_speed; [motion] max_acceleration, max_jerk, rail_max_*)") from None
    margin = {"robot_robot": m_r, "robot_cage": m_d, "robot_lamp": m_d}
    J = cell.joints
    axis = cell.axis_of  # joint name -> 0..5, its place in its robot's chain
    acc_lim = np.array([rail_a if j == cell.rail else acc6[axis[j]] for j in J])
    jerk_lim = np.array([rail_j if j == cell.rail else jerk6[axis[j]] for j in J])
    vel_lim = np.array([min(v, rail_v) if j == cell.rail else v for j, v in zip(J, cell.velocity)])

    files = goal_files(piece, root, index)
    goals = read_goals(files, J)
    if not goals:
        raise Bad(f"piece {leg}: no coordinated JointTrajectory (joints {J}) in {[str(f) for f in files]}")
    t_pts, P, V, A, bounds = chain(goals)
    if len(t_pts) < 2:
        raise Bad(f"piece {leg}: fewer than 2 points")
    P = np.array(P)
    C, T, kinds = coefficients(t_pts, P, V, A)
    parts, trig, _ = run_parts(piece, root, index)
    # trigger times of a goal counted from that goal's start are not distinguishable here; the
    # run's file gives them from the run's start (one timeline)
    dur = float(t_pts[-1])
    n = int(math.floor(dur * args.rate + 1e-9))
    times = np.concatenate([np.arange(n + 1) / args.rate, trig, [dur], [g["t"][0] + g["offset"] for g in goals]])
    times = np.sort(times)
    keep = np.concatenate([[True], np.diff(times) >= 1e-9])
    times = times[keep]
    X = evaluate(C, T, t_pts, times)  # [4, steps, axes]
    steps = len(times)

    # part of each step: the first part whose end is at or after the step (as the rehearsal)
    if parts:
        ends = np.array([p[1] for p in parts])
        part_ix = np.minimum(np.searchsorted(ends, times - 1e-12, side="left"), len(parts) - 1)
        part_names = [p[0] for p in parts]
    else:
        part_ix = np.zeros(steps, dtype=int)
        part_names = ["run"]
    npart = len(part_names)

    # ---- limits: exact peaks per segment, assigned to the part of the segment's midpoint
    pk, pmin, pmax = peaks(C, T)
    mids = 0.5 * (t_pts[:-1] + t_pts[1:])
    seg_part = np.minimum(np.searchsorted(ends, mids - 1e-12), npart - 1) if parts else np.zeros(len(mids), int)
    limits = {}
    viol = []

    def lim_entry(kind, vals, lims):
        r = vals / lims[None, :]
        s, a = np.unravel_index(int(np.argmax(r)), r.shape)
        e = {"axis": J[a], "value": float(vals[s, a]), "limit": float(lims[a]), "ratio": float(r[s, a]),
             "t": float(t_pts[s]), "part": part_names[seg_part[s]], "segments_over": int(np.sum(r > 1 + 1e-9))}
        limits[kind] = e
        if e["segments_over"]:
            viol.append(f"{kind} {e['axis']} {e['value']:.4g} > {e['limit']:.4g} ({e['ratio']:.3g} x) in {e['part']} at t = {e['t']:.2f} s")

    lim_entry("speed", pk[1], vel_lim)
    lim_entry("acceleration", pk[2], acc_lim)
    lim_entry("jerk", pk[3], jerk_lim)
    over_hi = pmax - cell.upper[None, :]
    over_lo = cell.lower[None, :] - pmin
    over = np.maximum(over_hi, over_lo)
    s, a = np.unravel_index(int(np.argmax(over)), over.shape)
    limits["position"] = {"axis": J[a], "excess": float(over[s, a]), "t": float(t_pts[s]),
                          "part": part_names[seg_part[s]], "segments_over": int(np.sum(over > 1e-12))}
    if limits["position"]["segments_over"]:
        viol.append(f"position {J[a]} beyond its URDF limit by {over[s, a]:.3g} in {part_names[seg_part[s]]}")
    for b in bounds:
        if b["position_jump"] > 1e-9:
            viol.append(f"goal {b['goal'] + 1} starts {b['position_jump']:.3g} away from the end of goal {b['goal']}")

    # ---- FK at every step (pinocchio): joint placements, then every shape's axis segment
    model, data = cell.model, cell.data
    nobj = len(cell.gm.geometryObjects)
    seg_a = np.zeros((steps, nobj, 3))
    seg_b = np.zeros((steps, nobj, 3))
    H = np.zeros((steps, model.njoints, 4, 4))
    qs = np.zeros((steps, model.nq))
    for k in range(steps):
        q = cell.q(X[0, k])
        qs[k] = q
        pin.forwardKinematics(model, data, q)
        H[k] = np.array([M.homogeneous for M in data.oMi])
    jrot, jpos = H[:, :, :3, :3], H[:, :, :3, 3]
    for s in cell.shapes:
        o = cell.gm.geometryObjects[s["i"]]
        j = o.parentJoint
        R0, p0 = np.array(o.placement.rotation), np.array(o.placement.translation)
        c = np.einsum("kab,b->ka", jrot[:, j], p0) + jpos[:, j]
        z = np.einsum("kab,b->ka", jrot[:, j], R0[:, 2])
        seg_a[:, s["i"]] = c - z * s["h"]
        seg_b[:, s["i"]] = c + z * s["h"]

    # ---- a bounding capsule per body: the axis of its longest shape, the radius that holds
    # every shape of the body at every step (the URDF's cylinder + end spheres: the capsule
    # itself)
    bound = {}
    for key, shapes in cell.bodies.items():
        ref = max(shapes, key=lambda s: s["h"])
        A0, A1 = seg_a[:, ref["i"]], seg_b[:, ref["i"]]
        R = 0.0
        for s in shapes:
            for P_ in (seg_a[:, s["i"]], seg_b[:, s["i"]]):
                R = max(R, float(np.max(seg_seg(P_, P_, A0, A1))) + s["r"])
        bound[key] = (A0, A1, R)
    # ---- lower bound of every judged body pair at every step
    nbp = len(cell.bpairs)
    lb = np.zeros((steps, nbp))
    for pi, bp in enumerate(cell.bpairs):
        A0, A1, Ra = bound[bp["a"]]
        if "wall" in bp:
            n_, off = bp["wall"]["n"], bp["wall"]["off"]
            lb[:, pi] = np.minimum(A0 @ n_, A1 @ n_) - off - Ra
        else:
            B0, B1, Rb = bound[bp["b"]]
            lb[:, pi] = seg_seg(A0, A1, B0, B1) - Ra - Rb
    gidx = {g: np.array([i for i, bp in enumerate(cell.bpairs) if bp["group"] == g]) for g in GROUPS}

    state = {"step": -1, "calls": 0}

    def place(k):
        if state["step"] != k:
            pin.updateGeometryPlacements(model, data, cell.gm, cell.gd, qs[k])
            state["step"] = k

    req, res, identity = coal.DistanceRequest(), coal.DistanceResult(), coal.Transform3s()
    req.gjk_tolerance = 1e-9
    req.enable_signed_distance = True

    def coal_d(k, sp):
        place(k)
        state["calls"] += 1
        if isinstance(sp, tuple):  # a shape against a cage wall's half-space
            i, hs = sp
            M = cell.gd.oMg[i]
            res.clear()
            return coal.distance(cell.gm.geometryObjects[i].geometry,
                                 coal.Transform3s(M.rotation, M.translation), hs, identity, req, res)
        return pin.computeDistance(cell.gm, cell.gd, sp).min_distance

    exact_cache = {}

    def exact(k, pi):
        key = (k, pi)
        if key not in exact_cache:
            exact_cache[key] = min(coal_d(k, sp) for sp in cell.bpairs[pi]["sp"])
        return exact_cache[key]

    # Per (part, group), body pairs in the order of their bounds: coal on each until the bound
    # reaches the least distance found (less TIE, so that a plateau of equal distances is not
    # asked step by step) and the margin; the minimum is then exact within TIE, and every step
    # inside the margin is computed.
    for g in GROUPS:
        cols = gidx[g]
        stop_m = margin[g] - args.breach_tol
        for p in range(npart):
            rows = np.nonzero(part_ix == p)[0]
            if len(rows) == 0:
                continue
            sub = lb[np.ix_(rows, cols)]
            k, c = np.unravel_index(int(np.argmin(sub)), sub.shape)
            best = exact(int(rows[k]), int(cols[c]))
            ks, cs = np.nonzero(sub < max(best - TIE, stop_m))
            order = np.argsort(sub[ks, cs], kind="stable")
            for o in order:
                b = sub[ks[o], cs[o]]
                if b >= best - TIE and b >= stop_m:
                    break
                best = min(best, exact(int(rows[ks[o]]), int(cols[cs[o]])))
    n_exact = len(exact_cache)
    # Audit of the screening: every `audit` steps coal on every shape pair; no body pair may be
    # nearer than its bound.
    audit_steps, bound_err = 0, 0.0
    audit_worst = {}  # (part, group) -> the worst row over the audited steps, every shape pair
    bound_at = None
    if args.audit > 0:
        for k in range(0, steps, args.audit):
            audit_steps += 1
            for pi, bp in enumerate(cell.bpairs):
                d = min(coal_d(k, sp) for sp in bp["sp"])
                key = (int(part_ix[k]), bp["group"])
                audit_worst[key] = max(audit_worst.get(key, -math.inf), margin[bp["group"]] - d)
                if d > 0 and lb[k, pi] - d > bound_err:  # a penetration's depth is not held to it
                    bound_err = lb[k, pi] - d
                    bound_at = {"row": bp["row"], "t": float(times[k]), "bound_m": float(lb[k, pi]), "coal_m": d,
                                "shape_pairs": [min((coal_d(k, sp), str(sp)) for sp in bp["sp"])]}
                if d > 0 and (k, pi) in exact_cache and abs(exact_cache[(k, pi)] - d) > max(bound_err, 1e-12):
                    bound_err = abs(exact_cache[(k, pi)] - d)  # coal twice on one pair, two answers
                    bound_at = {"row": bp["row"], "t": float(times[k]), "screened_m": exact_cache[(k, pi)],
                                "coal_m": d}
    if bound_err > 10 * TIE:  # coal's own GJK tolerance is 1e-9 m
        viol.append(f"screening bound above coal's distance by {bound_err:.3g} m (a bug of this script)")

    # ---- minima per (part, group), penetrations, margin breaches
    worst = {}  # (part, group) -> (row value, row name, t, dist)
    pen_steps, breach_steps = {g: set() for g in GROUPS}, {g: set() for g in GROUPS}
    min_dist = {g: (math.inf, None, None) for g in GROUPS}
    for (k, pi), d in exact_cache.items():
        g, name = cell.bpairs[pi]["group"], cell.bpairs[pi]["row"]
        row = margin[g] - d
        key = (int(part_ix[k]), g)
        if key not in worst or row > worst[key][0]:
            worst[key] = (row, name, float(times[k]), d)
        if d < 0:
            pen_steps[g].add(k)
        if row > args.breach_tol:
            breach_steps[g].add(k)
        if d < min_dist[g][0]:
            min_dist[g] = (d, name, float(times[k]))
    # the screened worst row of a part is at least every audited step's (equal with --audit 1)
    audit_gap = max((v - worst[key][0] for key, v in audit_worst.items() if key in worst), default=0.0)
    if audit_gap > TIE:
        viol.append(f"an audited step has a row {audit_gap:.3g} m above the screened worst (a bug of this script)")
    classes = {}
    for g in GROUPS:
        w = [(v, p) for (p, gg), v in worst.items() if gg == g]
        v, p = max(w, key=lambda x: x[0][0])
        classes[g] = {"clearance_m": -v[0], "margin_m": margin[g], "distance_m": v[3], "row": v[1],
                      "t": v[2], "part": part_names[p], "penetrating_steps": len(pen_steps[g]),
                      "steps_inside_margin": len(breach_steps[g]),
                      "least_distance_m": min_dist[g][0]}
        if pen_steps[g]:
            viol.append(f"{g}: penetration {min_dist[g][0]:.4g} m ({min_dist[g][1]}) at t = {min_dist[g][2]:.2f} s, "
                        f"{len(pen_steps[g])} steps")
        if breach_steps[g]:
            viol.append(f"{g}: {v[1]} {-v[0]:.4g} m inside its margin at t = {v[2]:.2f} s ({part_names[p]}), "
                        f"{len(breach_steps[g])} steps")

    # ---- the verdict's joint rows (information): angle with margin, speed with the chord, reach
    info = {}
    q_hi, q_lo = cell.upper - m_q, cell.lower + m_q
    arm = [i for i, j in enumerate(J) if j != cell.rail]
    ang = np.maximum(X[0][:, arm] - q_hi[arm], q_lo[arm] - X[0][:, arm]).max(axis=1)
    sp = np.abs(X[1][:, arm])
    ch = np.zeros_like(sp)
    ch[1:] = np.abs(np.diff(X[0][:, arm], axis=0) / np.diff(times)[:, None])
    spd = (np.maximum(sp, ch) - (cell.velocity[arm] - m_v)[None, :]).max(axis=1)
    rmin, rmax = cell.reach_window()
    reach = np.full(steps, -np.inf)
    for r, (a, b) in cell.reach_j.items():
        d = np.linalg.norm(jpos[:, b] - jpos[:, a], axis=1)
        reach = np.maximum(reach, np.maximum(d - (rmax - m_d), (rmin + m_d) - d))
    for g, series in (("joint_angle", ang), ("joint_speed", spd), ("reach", reach)):
        for p in range(npart):
            rows = part_ix == p
            if rows.any():
                info[(p, g)] = float(series[rows].max())

    # ---- agreement with the program's rehearsal
    reh = rehearsal_of(piece, root, index)
    agree = []
    if reh and isinstance(reh.get("triggers"), int) and reh["triggers"] != len(trig):
        viol.append(f"{len(trig)} trigger times read, the rehearsal has {reh['triggers']}")
    if reh:
        for rp in reh.get("parts", []):
            if rp["part"] not in part_names:
                continue
            p = part_names.index(rp["part"])
            for gr in rp.get("groups", []):
                g = gr["group"]
                if g in GROUPS and (p, g) in worst:
                    mine, name = worst[(p, g)][0], worst[(p, g)][1]
                elif g in INFO_GROUPS and (p, g) in info:
                    mine, name = info[(p, g)], None
                else:
                    continue
                agree.append({"part": rp["part"], "group": g, "replay": mine, "rehearsal": gr["value"],
                              "diff": mine - gr["value"], "row": name, "rehearsal_row": gr.get("row")})
    col = [a for a in agree if a["group"] in GROUPS]
    max_diff = max((abs(a["diff"]) for a in col), default=math.nan)
    worst_agree = max(col, key=lambda a: abs(a["diff"])) if col else None
    info_diff = {g: max((abs(a["diff"]) for a in agree if a["group"] == g), default=math.nan) for g in INFO_GROUPS}
    if not col:
        viol.append("no rehearsal margins to compare with")
    elif max_diff > args.tol:
        viol.append(f"disagrees with the rehearsal by {max_diff:.3g} m ({worst_agree['group']}, {worst_agree['part']})")

    return {
        "leg": leg,
        "runnable": bool(piece.get("runnable")),
        "urdf": str(urdf),
        "facility": str(fac_path),
        "goals": [{"file": g["file"], "document": g["doc"] + 1, "points": g["points"],
                   "offset_s": g["offset"]} for g in goals],
        "goal_boundaries": bounds,
        "max_goal_points": max(g["points"] for g in goals),
        "goals_over_point_limit": sum(g["points"] > args.max_points for g in goals),
        "goals_ending_in_motion": sum(b["end_speed"] > 1e-9 for b in bounds),
        "interpolation": sorted(set(kinds)),
        "duration_s": dur,
        "steps": steps,
        "triggers": int(len(trig)),
        "rate_hz": args.rate,
        "body_pairs_judged": nbp,
        "shape_pairs": cell.n_shape_pairs,
        "body_pairs_computed": n_exact,
        "coal_calls": state["calls"],
        "audit_steps": audit_steps,
        "audit_bound_error_m": bound_err,
        "audit_rows_above_screened_m": audit_gap,
        "audit_bound_error_at": bound_at,
        "audit_vs_screened_worst_m": max((abs(v - worst[key][0]) for key, v in audit_worst.items() if key in worst),
                                         default=None) if args.audit == 1 else None,
        "limits": limits,
        "collision": classes,
        "agreement": agree,
        "max_collision_diff_m": max_diff,
        "max_diff_info": info_diff,
        "reach_window_m": [rmin, rmax],
        "problems": viol,
        "passed": not viol,
        "seconds": time.time() - t_start,
    }


def self_test():
    """Checks of this script's own arithmetic against brute force and coal (seeded, ~10 s):
    the segment distance, the screening bound of capsules, the exact peaks, the interpolant's
    end conditions. Returns the number of failures."""
    rng = np.random.default_rng(37)
    fails = 0
    n = 3000
    a0, a1, b0, b1 = (rng.normal(size=(n, 3)) for _ in range(4))
    b1[:600] = b0[:600]  # point b
    a1[600:900] = a0[600:900]  # point a
    a1[900:1000], b1[900:1000] = a0[900:1000], b0[900:1000]  # two points
    d = rng.normal(size=(300, 3))
    a1[1000:1300] = a0[1000:1300] + d  # parallel
    b1[1000:1300] = b0[1000:1300] + 2 * d
    ours = seg_seg(a0, a1, b0, b1)
    u = np.linspace(0.0, 1.0, 401)
    worst = 0.0
    for i in range(0, n, 7):
        P = a0[i] + np.outer(u, a1[i] - a0[i])
        Q = b0[i] + np.outer(u, b1[i] - b0[i])
        brute = float(np.min(np.linalg.norm(P[:, None] - Q[None], axis=2)))
        worst = max(worst, ours[i] - brute)
    ok = worst <= 1e-12
    fails += not ok
    print(f"{'ok  ' if ok else 'FAIL'} segment distance <= a 401 x 401 scan on {len(range(0, n, 7))} pairs "
          f"(worst excess {worst:.1e} m)")
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.gjk_tolerance = 1e-9
    worst = 0.0
    for i in range(0, n, 11):
        def cap(p, q, r):
            length = float(np.linalg.norm(q - p))
            z = (q - p) / length if length > 0 else np.array([0.0, 0.0, 1.0])
            x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
            x /= np.linalg.norm(x)
            g = coal.Capsule(r, length) if length > 0 else coal.Sphere(r)
            return g, coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), (p + q) / 2)
        ga, ta = cap(a0[i], a1[i], 0.05)
        gb, tb = cap(b0[i], b1[i], 0.07)
        res.clear()
        worst = max(worst, abs(coal.distance(ga, ta, gb, tb, req, res) - (ours[i] - 0.12)))
    ok = worst <= 1e-9
    fails += not ok
    print(f"{'ok  ' if ok else 'FAIL'} capsule bound = coal.Capsule distance (worst {worst:.1e} m)")
    C = rng.normal(size=(40, 3, 6))
    C[10:20, :, 4:] = 0.0
    C[20:25, :, 2:] = 0.0
    T = rng.uniform(0.1, 2.0, 40)
    pk, pmin, pmax = peaks(C, T)
    worst = 0.0
    for k in range(40):
        sgrid = np.linspace(0.0, T[k], 20001)
        c = C[k]
        for dd in range(4):
            v = np.array([np.polyval(c[a][::-1], sgrid) for a in range(3)])
            worst = max(worst, float(np.max(np.abs(v).max(axis=1) - pk[dd, k])))
            worst = max(worst, float(np.max(pk[dd, k] - np.abs(v).max(axis=1)) - 1e-4 * np.max(np.abs(v))))
            if dd == 0:
                worst = max(worst, float(np.max(np.abs(pmin[k] - v.min(axis=1)) - 1e-6)),
                            float(np.max(np.abs(pmax[k] - v.max(axis=1)) - 1e-6)))
            c = derivative(c)
    ok = worst <= 1e-9
    fails += not ok
    print(f"{'ok  ' if ok else 'FAIL'} exact peaks of position, speed, acceleration, jerk = a 20001-point scan "
          f"(worst excess {worst:.1e})")
    t = np.array([0.0, 0.7, 1.9])
    P = [rng.normal(size=4) for _ in t]
    V = [rng.normal(size=4) for _ in t]
    for A, kind in (([rng.normal(size=4) for _ in t], "quintic"), ([None] * 3, "cubic")):
        Cq, Tq, kinds = coefficients(t, P, V, A)
        worst = 0.0
        for k in range(2):
            for side, tt in ((k, t[k] + 1e-12), (k + 1, t[k + 1] - 1e-12)):
                x = evaluate(Cq, Tq, t, np.array([tt]))[:, 0]
                worst = max(worst, float(np.max(np.abs(x[0] - P[side]))), float(np.max(np.abs(x[1] - V[side]))))
                if A[0] is not None:
                    worst = max(worst, float(np.max(np.abs(x[2] - A[side]))))
        ok = worst <= 1e-9 and set(kinds) == {kind}
        fails += not ok
        print(f"{'ok  ' if ok else 'FAIL'} {kind} interpolant meets the points' positions, velocities"
              f"{', accelerations' if A[0] is not None else ''} (worst {worst:.1e})")
    return fails


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robot_dir", type=Path, nargs="?")
    ap.add_argument("--self-test", action="store_true",
                    help="check this script's own arithmetic against brute force and coal, then exit")
    ap.add_argument("--map", type=Path, help="the map folder `robot` read (for legs/ID/facility.toml)")
    ap.add_argument("--facility", type=Path, help="one facility file for every run")
    ap.add_argument("--rate", type=float, default=250.0, help="controller rate [Hz]")
    ap.add_argument("--tol", type=float, default=1e-4, help="agreement with the rehearsal [m]")
    ap.add_argument("--breach-tol", type=float, default=1e-9,
                    help="a row above this is a clearance inside the margin [m]")
    ap.add_argument("--audit", type=int, default=250,
                    help="every AUDIT steps, coal on every shape pair to check the screening (0: never)")
    ap.add_argument("--max-points", type=int, default=200,
                    help="points per goal the driver takes (MotoROS2: 200); reported, not judged")
    ap.add_argument("--only", nargs="*", help="piece IDs to replay (default: all)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    if a.self_test:
        return 1 if self_test() else 0
    if a.robot_dir is None:
        ap.error("ROBOT_DIR is required (or --self-test)")
    root = a.robot_dir
    try:
        summary = json.loads((root / "summary.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        print(f"{root}/summary.json: {e}", file=sys.stderr)
        return 2
    index = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            index.setdefault(p.name, []).append(p)
    pieces = summary.get("pieces") or summary.get("runs") or []
    out = {"pinocchio": pin.__version__, "robot_dir": str(root), "rate_hz": a.rate, "tolerance_m": a.tol,
           "breach_tolerance_m": a.breach_tol, "runs": []}
    out["coal"] = getattr(coal, "__version__", "?")
    bad_runnable = 0
    for piece in pieces:
        if a.only and piece["leg"] not in a.only:
            continue
        try:
            r = replay(piece, root, index, a, summary)
        except Bad as e:
            print(f"{piece.get('leg', '?'):6s} UNREADABLE: {e}", file=sys.stderr)
            out["runs"].append({"leg": piece.get("leg"), "runnable": bool(piece.get("runnable")),
                                "passed": False, "problems": [f"unreadable: {e}"]})
            if piece.get("runnable"):
                bad_runnable += 1
            continue
        out["runs"].append(r)
        c = r["collision"]
        L = r["limits"]
        verdict = "pass" if r["passed"] else "FAIL"
        print(f"{r['leg']:6s} {'runnable' if r['runnable'] else 'refused '} {verdict}  "
              f"{len(r['goals'])} goal(s), max {r['max_goal_points']} pts{' (> ' + str(a.max_points) + ')' if r['goals_over_point_limit'] else ''}, "
              f"{r['steps']} steps  "
              f"clearance rr {c['robot_robot']['clearance_m']:+.2e} cage {c['robot_cage']['clearance_m']:+.2e} "
              f"lamp {c['robot_lamp']['clearance_m']:+.2e} m  "
              f"acc {L['acceleration']['ratio']:.2f}x jerk {L['jerk']['ratio']:.2f}x speed {L['speed']['ratio']:.2f}x  "
              f"vs rehearsal {r['max_collision_diff_m']:.1e} m  ({r['coal_calls']} coal calls, {r['seconds']:.1f} s)")
        for v in r["problems"]:
            print(f"       - {v}")
        if r["runnable"] and not r["passed"]:
            bad_runnable += 1
    runs = [r for r in out["runs"] if "collision" in r]
    out["summary"] = {
        "runs": len(out["runs"]),
        "runnable": sum(r["runnable"] for r in out["runs"]),
        "passed": sum(r["passed"] for r in out["runs"]),
        "runnable_passed": sum(r["runnable"] and r["passed"] for r in out["runs"]),
        "runnable_failed": bad_runnable,
        "penetrating_runs": sum(any(c["penetrating_steps"] for c in r["collision"].values()) for r in runs),
        "max_collision_diff_m": max((r["max_collision_diff_m"] for r in runs), default=math.nan),
        "least_clearance_m": {g: min((r["collision"][g]["clearance_m"] for r in runs), default=math.nan) for g in GROUPS},
        "max_goal_points": max((r["max_goal_points"] for r in runs), default=0),
        "runs_with_goals_over_point_limit": sum(r["goals_over_point_limit"] > 0 for r in runs),
    }
    s = out["summary"]
    print(f"{s['passed']} of {s['runs']} runs pass; {s['runnable_passed']} of {s['runnable']} runnable runs pass; "
          f"{s['penetrating_runs']} with a penetration; worst agreement with the rehearsal {s['max_collision_diff_m']:.1e} m; "
          f"longest goal {s['max_goal_points']} points ({s['runs_with_goals_over_point_limit']} runs with a goal over {a.max_points})")
    if a.json:
        tmp = a.json.with_suffix(a.json.suffix + ".tmp")
        tmp.write_text(json.dumps(out, indent=1, default=float) + "\n")
        tmp.replace(a.json)
    return 1 if bad_runnable else 0


if __name__ == "__main__":
    sys.exit(main())
