#!/usr/bin/env python3
"""Hold raffaello's arm presets to the published robot descriptions, in pinocchio.

For every preset that `raffaello kin arms` lists (the GP12 and the arms of other vendors), this
script expands the preset's published xacro (the source each preset names: a ROS-Industrial
support package, at the commit given) with the PyPI `xacro` package, loads the URDF in pinocchio
(PyPI `pin`) and checks:

1. the joint data: names, axes, origins, limits and speeds, against `kin arms` (1e-12);
2. FK: 10,000 random joint vectors inside the limits, `raffaello kin fk-batch` against
   pinocchio's `tool0` placement (position [m] and rotation angle [rad], target 1e-9);
3. IK round trip: 100,000 random joint vectors, their `tool0` poses from pinocchio, every branch
   of `raffaello kin ik-batch`, each put through pinocchio's FK again (target 1e-12), and the
   joint vector the pose came from among the branches (1e-9 rad, as the 2 pi multiples allow).

Usage:
  python3 scripts/check_arm_presets.py --raffaello target/release/raffaello \
      --descriptions DIR [--out results/arms] [--fk 10000] [--ik 100000]

DIR holds checkouts (or `git archive` extracts of the `urdf` folders) of ros-industrial/motoman,
ros-industrial/kuka_experimental, ros-industrial/abb and ros-industrial/fanuc, one folder per
repository named as the repository (`DIR/kuka_experimental/kuka_kr6_support/urdf/...`). A preset
whose repository is missing is reported as skipped, never as passed. Writes `arm_presets.json`
and `arm_presets.md` under --out.
"""
import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile

import numpy as np
import pinocchio as pin
import xacro


def expand(root, repo, package, top):
    """The URDF of `repo/package/urdf/top` with every `$(find pkg)` resolved inside `repo`."""
    base = os.path.join(root, repo)
    path = os.path.join(base, package, "urdf", top)
    if not os.path.exists(path):
        return None
    with tempfile.TemporaryDirectory() as tmp:
        # Copy every xacro of the repository with `$(find pkg)` replaced by its folder.
        for dirpath, _, files in os.walk(base):
            for f in files:
                if not f.endswith((".xacro", ".urdf")):
                    continue
                src = os.path.join(dirpath, f)
                rel = os.path.relpath(src, base)
                dst = os.path.join(tmp, rel)
                os.makedirs(os.path.dirname(dst), exist_ok=True)
                text = open(src).read()
                text = re.sub(r"\$\(find ([A-Za-z0-9_]+)\)", lambda m: os.path.join(tmp, m.group(1)), text)
                open(dst, "w").write(text)
        doc = xacro.process_file(os.path.join(tmp, package, "urdf", top))
        return doc.toxml()


def run(bin_, args, stdin=None):
    p = subprocess.run([bin_] + args, input=stdin, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(args)} failed ({p.returncode}): {p.stderr.strip()}")
    return p.stdout


def rot_angle(a, b):
    # atan2 of the skew part's norm and the cosine: accurate for small angles too.
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    m = a.T @ b
    v = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]]) / 2.0
    return math.atan2(np.linalg.norm(v), c)


def check(preset, urdf, bin_, n_fk, n_ik, work, seed):
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    fid = model.getFrameId("tool0")
    names = [j["name"] for j in preset["joints"]]
    idx = [model.getJointId(n) for n in names]
    out = {"key": preset["key"], "name": preset["name"], "source": preset["source"]}
    # 1. Joint data.
    worst = 0.0
    problems = []
    for j, jid in zip(preset["joints"], idx):
        if jid >= model.njoints:
            problems.append(f"{j['name']}: not in the description")
            continue
        q0 = model.joints[jid].idx_q
        pl = model.jointPlacements[jid]
        worst = max(worst, float(np.max(np.abs(pl.translation - np.array(j["origin"])))))
        worst = max(worst, float(np.max(np.abs(pl.rotation - np.eye(3)))))
        worst = max(worst, abs(model.lowerPositionLimit[q0] - j["lower"]), abs(model.upperPositionLimit[q0] - j["upper"]))
        worst = max(worst, abs(model.velocityLimit[model.joints[jid].idx_v] - j["max_speed"]))
        jt = model.joints[jid].shortname()
        axis = {"JointModelRX": [1, 0, 0], "JointModelRY": [0, 1, 0], "JointModelRZ": [0, 0, 1]}.get(jt)
        if axis is None and jt == "JointModelRevoluteUnaligned":
            axis = list(model.joints[jid].extract().axis)
        # pinocchio folds a negative principal axis into an unaligned joint; compare the unit axis.
        if axis is None:
            problems.append(f"{j['name']}: joint type {jt}")
        else:
            worst = max(worst, float(np.max(np.abs(np.array(axis, float) - np.array(j["axis"])))))
    out["joint_data_max_diff"] = worst
    out["joint_data_problems"] = problems
    rng = np.random.default_rng(seed)
    lo = np.array([j["lower"] for j in preset["joints"]])
    hi = np.array([j["upper"] for j in preset["joints"]])

    def q_full(q6):
        q = pin.neutral(model)
        for k, jid in enumerate(idx):
            q[model.joints[jid].idx_q] = q6[k]
        return q

    def tool(q6):
        pin.framesForwardKinematics(model, data, q_full(q6))
        m = data.oMf[fid]
        return m.translation.copy(), m.rotation.copy()

    # 2. FK.
    qs = rng.uniform(lo, hi, size=(n_fk, 6))
    jpath = os.path.join(work, f"{preset['key']}_joints.csv")
    np.savetxt(jpath, qs, delimiter=",", header="q1,q2,q3,q4,q5,q6", comments="", fmt="%.17g")
    fk_csv = run(bin_, ["kin", "fk-batch", "--arm", preset["key"], jpath])
    rows = np.loadtxt(fk_csv.splitlines()[1:], delimiter=",").reshape(-1, 12)
    dp = dr = 0.0
    for q6, r in zip(qs, rows):
        p, R = tool(q6)
        dp = max(dp, float(np.linalg.norm(p - r[:3])))
        dr = max(dr, rot_angle(R, r[3:].reshape(3, 3)))
    out["fk"] = {"joint_vectors": n_fk, "position_max_m": dp, "rotation_max_rad": dr, "target": 1e-9,
                 "pass": dp <= 1e-9 and dr <= 1e-9}
    # 3. IK round trip.
    qs = rng.uniform(lo, hi, size=(n_ik, 6))
    poses = []
    for q6 in qs:
        p, R = tool(q6)
        poses.append(np.concatenate([p, R.reshape(-1)]))
    ppath = os.path.join(work, f"{preset['key']}_poses.csv")
    np.savetxt(ppath, np.array(poses), delimiter=",",
               header="x,y,z,r00,r01,r02,r10,r11,r12,r20,r21,r22", comments="", fmt="%.17g")
    ik_csv = run(bin_, ["kin", "ik-batch", "--arm", preset["key"], ppath])
    lines = ik_csv.splitlines()[1:]
    sols = {}
    for line in lines:
        f = line.split(",")
        sols.setdefault(int(f[0]), []).append((f[1], np.array([float(x) for x in f[2:8]])))
    ep = er = 0.0
    n_sol = 0
    found = 0
    worst_pose = None
    for i, q6 in enumerate(qs):
        p0, R0 = poses[i][:3], poses[i][3:].reshape(3, 3)
        best = math.inf
        for _, qs_ in sols.get(i, []):
            p, R = tool(qs_)
            e_p, e_r = float(np.linalg.norm(p - p0)), rot_angle(R0, R)
            if e_p > ep or e_r > er:
                worst_pose = i
            ep, er = max(ep, e_p), max(er, e_r)
            n_sol += 1
            best = min(best, float(np.max(np.abs(qs_ - q6))))
        if best <= 1e-9:
            found += 1
    out["ik"] = {"poses": n_ik, "solutions": n_sol, "position_max_m": ep, "rotation_max_rad": er, "target": 1e-12,
                 "source_joints_found": found, "worst_pose": worst_pose,
                 "pass": ep <= 1e-12 and er <= 1e-12 and found == n_ik}
    out["pass"] = not problems and worst <= 1e-12 and out["fk"]["pass"] and out["ik"]["pass"]
    return out


def verdict(r):
    if r["pass"]:
        return "ok"
    if r.get("with_preset_tool_rpy", {}).get("pass"):
        return "differs by the stated rounding only"
    return "FAIL"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--raffaello", required=True)
    ap.add_argument("--descriptions", required=True)
    ap.add_argument("--out", default="results/arms")
    ap.add_argument("--fk", type=int, default=10000)
    ap.add_argument("--ik", type=int, default=100000)
    ap.add_argument("--seed", type=int, default=2026)
    a = ap.parse_args()
    presets = json.loads(run(a.raffaello, ["kin", "arms"]))["arms"]
    os.makedirs(a.out, exist_ok=True)
    results = []
    with tempfile.TemporaryDirectory() as work:
        for pr in presets:
            d = pr["description"]
            urdf = expand(a.descriptions, d["repository"].split("/")[-1], d["package"], d["xacro"])
            if urdf is None:
                print(f"{pr['key']}: skipped ({d['repository']} not under {a.descriptions})")
                results.append({"key": pr["key"], "skipped": True, "pass": False})
                continue
            r = check(pr, urdf, a.raffaello, a.fk, a.ik, work, a.seed)
            if pr["deviation"]:
                # The preset keeps a value the description rounds (named in `deviation`): check
                # the rest with tool0's rpy set to the preset's, and report both.
                rpy = " ".join(repr(float(x)) for x in pr["tool_rpy"])
                fixed = re.sub(r'(<joint name="[^"]*tool0"[^>]*>.*?<origin[^>]*rpy=")[^"]*(")',
                               lambda m: m.group(1) + rpy + m.group(2), urdf, flags=re.S)
                r2 = check(pr, fixed, a.raffaello, a.fk, a.ik, work, a.seed)
                r["with_preset_tool_rpy"] = {k: r2[k] for k in ("fk", "ik", "pass")}
                r["deviation"] = pr["deviation"]
            results.append(r)
            print(f"{pr['key']}: {verdict(r)}: joint data {r['joint_data_max_diff']:.1e}"
                  f"{' ' + '; '.join(r['joint_data_problems']) if r['joint_data_problems'] else ''}; "
                  f"FK {r['fk']['position_max_m']:.1e} m {r['fk']['rotation_max_rad']:.1e} rad on {r['fk']['joint_vectors']}; "
                  f"IK {r['ik']['solutions']} branches of {r['ik']['poses']} poses, {r['ik']['position_max_m']:.1e} m "
                  f"{r['ik']['rotation_max_rad']:.1e} rad, source joints found {r['ik']['source_joints_found']}")
            if "with_preset_tool_rpy" in r:
                w = r["with_preset_tool_rpy"]
                print(f"  {pr['key']} with tool0's rpy as the preset's ({r['deviation']}): {'ok' if w['pass'] else 'FAIL'}: "
                      f"FK {w['fk']['position_max_m']:.1e} m {w['fk']['rotation_max_rad']:.1e} rad; IK {w['ik']['position_max_m']:.1e} m "
                      f"{w['ik']['rotation_max_rad']:.1e} rad, source joints found {w['ik']['source_joints_found']}")
    json.dump({"presets": results}, open(os.path.join(a.out, "arm_presets.json"), "w"), indent=1)
    md = ["# Arm presets against their published descriptions (pinocchio)", "",
          f"`python3 scripts/check_arm_presets.py --raffaello BIN --descriptions DIR --fk {a.fk} --ik {a.ik}` (seed {a.seed}), "
          "with `pip install pin xacro numpy` and DIR holding `git clone https://github.com/ros-industrial/NAME DIR/NAME` "
          "for motoman, kuka_experimental, abb and fanuc, each checked out at the commit `raffaello kin arms` names. "
          "Per preset: the joint data (names, origins, axes, limits, speeds) against the URDF pinocchio loads; FK of "
          f"{a.fk} random joint vectors inside the limits (`raffaello kin fk-batch`) against pinocchio's `tool0` (target "
          f"1e-9 m and rad); and {a.ik} poses from pinocchio's FK of random joint vectors, every IK branch "
          "(`raffaello kin ik-batch`) put through pinocchio's FK again (target 1e-12 m and rad), and the joint vector "
          "the pose came from found among the branches (within 1e-9 rad).", "",
          "| preset | source | joint data | FK max (m, rad) | IK branches / poses | IK round trip max (m, rad) | source joints found | verdict |",
          "|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r.get("skipped"):
            md.append(f"| {r['key']} | - | - | - | - | - | - | skipped |")
            continue
        md.append(f"| {r['key']} | {r['source']} | {r['joint_data_max_diff']:.1e} | {r['fk']['position_max_m']:.1e}, "
                  f"{r['fk']['rotation_max_rad']:.1e} | {r['ik']['solutions']} / {r['ik']['poses']} | "
                  f"{r['ik']['position_max_m']:.1e}, {r['ik']['rotation_max_rad']:.1e} | {r['ik']['source_joints_found']} | "
                  f"{verdict(r)} |")
        if "with_preset_tool_rpy" in r:
            w = r["with_preset_tool_rpy"]
            md.append(f"| {r['key']}, tool0 rpy as the preset's | {r['deviation']} | - | {w['fk']['position_max_m']:.1e}, "
                      f"{w['fk']['rotation_max_rad']:.1e} | {w['ik']['solutions']} / {w['ik']['poses']} | "
                      f"{w['ik']['position_max_m']:.1e}, {w['ik']['rotation_max_rad']:.1e} | {w['ik']['source_joints_found']} | "
                      f"{'ok' if w['pass'] else 'FAIL'} |")
    open(os.path.join(a.out, "arm_presets.md"), "w").write("\n".join(md) + "\n")
    ok = all(r["pass"] or r.get("with_preset_tool_rpy", {}).get("pass", False) for r in results)
    md.append("")
    md.append("A preset with a stated deviation (a value the description rounds and the preset keeps exact) "
              "is checked twice: against the description as published (its FK then differs by the rounding) and "
              "with that one value set to the preset's. The script's exit status is 0 when every preset passes, "
              "or passes with its stated value.")
    open(os.path.join(a.out, "arm_presets.md"), "w").write("\n".join(md) + "\n")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
