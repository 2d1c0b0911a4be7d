#!/usr/bin/env python3
"""External check of the per-leg URDFs with pinocchio (PyPI `pin`).

For every leg URDF `ID.urdf` in URDF_DIR (written by `raffaello robot MAPDIR --out URDF_DIR` or
`raffaello urdf --map MAPDIR --leg ID --out URDF_DIR`), load it with pinocchio (urdfdom parser),
set the joint values of every K-th row of MAPDIR/legs/ID/trajectory.csv (q1_*, q2_* [rad] under the
URDF's revolute joints of each robot in chain order, e.g. r1_joint_1_s ... r2_joint_6_t, the rail column
under the URDF's rail joint [m]: r1_rail, or r2_rail when the rail carries robot 2), compute FK and compare
the frames r1_camera and r2_mockup (r2_camera and r1_mockup when [roles] camera = 2) with the row's cam_* and tgt_* (facility frame F = world,
metres, quaternions scalar-first). Rows with g_max > 0 (a violated row: IK may not have reached
the commanded pose) are reported separately and not held to the tolerance.

Usage: scripts/check_urdf_pinocchio.py MAPDIR URDF_DIR [--every K] [--json OUT.json]
Prints one line per leg and the worst differences; exits 1 if any feasible row differs by more
than 1e-9 m or 1e-9 rad, or if no leg has a feasible row to check.
"""

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin



def rail_joint(model):
    """The rail's prismatic joint: r1_rail, or r2_rail when the rail carries robot 2."""
    js = [model.names[j] for j in range(1, model.njoints) if model.names[j].endswith("_rail")]
    if len(js) != 1:
        raise SystemExit(f"{len(js)} rail joints (*_rail) in the URDF, expected 1: {js}")
    return js[0]


def arm_joints(model):
    """Each robot's six revolute joints in chain order (any arm's names; the rail is prismatic)."""
    rail = rail_joint(model)
    out = {}
    for r in (1, 2):
        js = [model.names[j] for j in range(1, model.njoints)
              if model.names[j].startswith(f"r{r}_") and model.names[j] != rail]
        if len(js) != 6:
            raise SystemExit(f"robot {r}: {len(js)} revolute joints in the URDF, expected 6")
        out[r] = js
    return out


def payload_frame(model, what):
    """The frame `r1_<what>` or `r2_<what>` (camera, mockup): whichever lab robot carries it
    (the facility's [roles] camera; robot 1 carries the camera by default)."""
    fs = sorted({f.name for f in model.frames if f.name in (f"r1_{what}", f"r2_{what}")})
    if len(fs) != 1:
        raise SystemExit(f"{len(fs)} frames r1_{what} / r2_{what} in the URDF, expected 1: {fs}")
    return fs[0]

TOL = 1e-9


def quat_matrix(w, x, y, z):
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def rot_angle(r):
    """Rotation angle of r, accurate near 0 (atan2 of the skew part and the trace)."""
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return math.atan2(0.5 * np.linalg.norm(w), 0.5 * (np.trace(r) - 1.0))


def check_leg(urdf, traj, every):
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    joints = arm_joints(model)
    rail = rail_joint(model)
    cam_frame, tgt_frame = payload_frame(model, "camera"), payload_frame(model, "mockup")
    fid = {n: model.getFrameId(n) for n in (cam_frame, tgt_frame)}
    for n, i in fid.items():
        if i >= model.nframes:
            raise SystemExit(f"{urdf}: no frame {n}")
    rows = list(csv.DictReader(open(traj, newline="")))
    worst = {"cam_m": 0.0, "cam_rad": 0.0, "tgt_m": 0.0, "tgt_rad": 0.0}
    worst_violated = dict(worst)
    checked = skipped = 0
    for k in range(0, len(rows), every):
        row = rows[k]
        violated = float(row["g_max"]) > 0.0
        w = worst_violated if violated else worst
        q = pin.neutral(model)
        values = {name: float(row[f"q{r}_{j + 1}"]) for r, names in joints.items() for j, name in enumerate(names)}
        values[rail] = float(row["rail"])
        for name, v in values.items():
            jid = model.getJointId(name)
            q[model.joints[jid].idx_q] = v
        pin.framesForwardKinematics(model, data, q)
        for key, frame in (("cam", cam_frame), ("tgt", tgt_frame)):
            m = data.oMf[fid[frame]]
            p = np.array([float(row[f"{key}_{a}"]) for a in "xyz"])
            r = quat_matrix(*(float(row[f"{key}_q{a}"]) for a in "wxyz"))
            w[f"{key}_m"] = max(w[f"{key}_m"], float(np.linalg.norm(m.translation - p)))
            w[f"{key}_rad"] = max(w[f"{key}_rad"], rot_angle(r.T @ m.rotation))
        if violated:
            skipped += 1
        else:
            checked += 1
    return worst, worst_violated, checked, skipped, len(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("map_dir", type=Path)
    ap.add_argument("urdf_dir", type=Path)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    out = {"pinocchio": pin.__version__, "every": a.every, "tolerance": TOL, "legs": []}
    bad = False
    for urdf in sorted(a.urdf_dir.glob("*.urdf")):
        leg = urdf.stem
        traj = a.map_dir / "legs" / leg / "trajectory.csv"
        sol = json.load(open(a.map_dir / "legs" / leg / "solution.json"))
        hemi = "north" if float(sol["hemisphere"]) > 0 else "south"
        worst, worst_v, checked, skipped, n = check_leg(urdf, traj, a.every)
        ok = all(v <= TOL for v in worst.values())
        bad |= not ok
        # A piece whose sampled rows all violate a row has nothing held to the tolerance: said
        # as such, not as a failure (its differences are printed all the same).
        verdict = ("ok" if checked > 0 else "ok (no feasible row sampled)") if ok else "FAIL"
        print(
            f"{leg:12s} {hemi:5s} rows {checked:3d} of {n:3d} (+{skipped} with g_max>0: mockup "
            f"{worst_v['tgt_m']:.1e} m {worst_v['tgt_rad']:.1e} rad)  "
            f"camera {worst['cam_m']:.1e} m {worst['cam_rad']:.1e} rad  "
            f"mockup {worst['tgt_m']:.1e} m {worst['tgt_rad']:.1e} rad  {verdict}"
        )
        out["legs"].append({"leg": leg, "hemisphere": hemi, "rows": n, "checked": checked,
                            "rows_with_violated_constraint": skipped, **worst,
                            "violated_rows": worst_v, "ok": ok})
    if not out["legs"]:
        raise SystemExit(f"{a.urdf_dir}: no .urdf files")
    if not any(l["checked"] for l in out["legs"]):
        print("no feasible row in any leg: nothing was held to the tolerance")
        bad = True
    for key in ("cam_m", "cam_rad", "tgt_m", "tgt_rad"):
        out[f"worst_{key}"] = max(l[key] for l in out["legs"])
    out["hemispheres"] = sorted({l["hemisphere"] for l in out["legs"]})
    print(f"worst: camera {out['worst_cam_m']:.1e} m {out['worst_cam_rad']:.1e} rad, "
          f"mockup {out['worst_tgt_m']:.1e} m {out['worst_tgt_rad']:.1e} rad over {len(out['legs'])} legs")
    if a.json:
        a.json.write_text(json.dumps(out, indent=1) + "\n")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
