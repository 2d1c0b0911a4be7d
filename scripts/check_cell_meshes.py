#!/usr/bin/env python3
"""Mesh clearance of a mapped two-robot cell, checked on the published collision meshes.

raffaello checks robot-robot and robot-cage clearance on capsules whose radii enclose the published
collision meshes (results/arms/capsule_radii.md). This script re-checks mapped pieces on the meshes
themselves: it expands the published xacro (kuka_kr16_support/urdf/kr16_2.xacro from the bare git
mirror, extracted with `git archive` and expanded by `check_arm_presets.expand`), loads it twice in
pinocchio with its COLLISION geometry (STL meshes, loaded by coal), and for every STEP-th sample of
every feasible piece (solution.json "feasible": true) of each mission folder:

* sets robot r's joints to q{r}_1..q{r}_6 (chain order of the URDF's revolute joints) and places its
  base_link at its base pose: the robot the rail carries (rail.robot, 1 when absent) at
  robotN.position + unit(rail.axis) * rail (the sample's rail column), the other robot at its
  position, each turned by its yaw_deg about z (from the leg's facility.toml);
* (a) robot-robot: the least coal distance between any robot-1 link mesh and any robot-2 link mesh
  (every link pair except base_link-base_link);
* (b) robot-cage: the least signed distance n.p - c of any transformed mesh vertex of either robot to
  each of the six cage planes (inward normals), reported over all links and without base_link (the
  program checks the cage on capsules turret..payload only, as the base stands on the floor).

It reports per mission folder the minima, where they occur, any penetration (< 0) and the fraction of
checked samples with robot-robot >= margins.robot and robot-cage >= margins.distance.

Usage: python3 scripts/check_cell_meshes.py [--cells /tmp/raffaello-cells/kuka_kr16_pair]
       [--missions demo_itokawa_1_978 ...] [--step 5] [--mirror /work/.mirror/ros-industrial+kuka_experimental/repo]
       [--out results/cells/kuka_kr16_pair]
"""
import argparse, csv, json, math, os, subprocess, sys, tempfile, tomllib

import numpy as np
import pinocchio as pin
import coal

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_arm_presets import expand  # noqa: E402  (xacro expansion with `$(find pkg)` resolved)

MISSIONS = ["demo_itokawa_1_978", "demo_itokawa_1_2000", "demo_bennu_1_1023", "demo_bennu_1_2000"]
PACKAGE, TOP, RESOURCES = "kuka_kr16_support", "kr16_2.xacro", "kuka_resources"
PLANES = ["x_min", "x_max", "y_min", "y_max", "floor", "ceiling"]


def need(path):
    if not os.path.exists(path):
        sys.exit(f"missing: {path}")
    return path


def load_description(mirror, root):
    """URDF text and commit of kr16_2.xacro, with the package extracted under root/kuka_experimental."""
    need(mirror)
    commit = subprocess.run(["git", "-C", mirror, "rev-parse", "HEAD"], capture_output=True, text=True,
                            check=True).stdout.strip()
    repo = os.path.join(root, "kuka_experimental")
    os.makedirs(repo)
    arc = subprocess.run(["git", "-C", mirror, "archive", "HEAD", PACKAGE, RESOURCES], capture_output=True)
    if arc.returncode != 0:
        sys.exit(f"git archive of {PACKAGE} {RESOURCES} in {mirror} failed: {arc.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", repo], input=arc.stdout, check=True)
    urdf = expand(root, "kuka_experimental", PACKAGE, TOP)
    if urdf is None:
        sys.exit(f"description missing: {os.path.join(repo, PACKAGE, 'urdf', TOP)}")
    return urdf, commit, repo


class Robot:
    """One pinocchio model with its collision meshes (coal BVH) and their vertices."""

    def __init__(self, urdf, package_dir):
        self.model = pin.buildModelFromXML(urdf)
        if self.model.nq != 6:
            sys.exit(f"{TOP}: expected 6 revolute joints, got nq={self.model.nq}")
        self.data = self.model.createData()
        self.geom = pin.buildGeomFromUrdfString(self.model, urdf, pin.GeometryType.COLLISION, None, [package_dir])
        self.gdata = pin.GeometryData(self.geom)
        self.objs = list(self.geom.geometryObjects)
        if not self.objs:
            sys.exit(f"{TOP}: no collision geometry loaded")
        self.links = [self.model.frames[o.parentFrame].name for o in self.objs]
        self.verts = []
        for o, l in zip(self.objs, self.links):
            g = o.geometry
            if not isinstance(g, coal.BVHModelBase) or g.num_vertices == 0:
                sys.exit(f"{l}: collision geometry {o.meshPath} did not load as a mesh")
            self.verts.append(np.array(g.vertices(), dtype=float))  # coal applies the URDF scale on load

    def place(self, q, base):
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata, q)
        return [base * m for m in self.gdata.oMg]


def base_pose(pos, yaw_deg):
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, math.radians(yaw_deg)), np.asarray(pos, dtype=float))


def check_piece(leg, r1, r2, step):
    fac = tomllib.load(open(need(os.path.join(leg, "facility.toml")), "rb"))
    rows = list(csv.DictReader(open(need(os.path.join(leg, "trajectory.csv")))))
    axis = np.asarray(fac["rail"]["axis"], dtype=float)
    axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 0 else axis
    on = int(fac["rail"].get("robot", 1))  # the robot the rail carries
    cage = fac["cage"]
    (x0, x1), (y0, y1), (z0, z1) = cage["x"], cage["y"], cage["z"]
    normals = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
    offsets = np.array([x0, -x1, y0, -y1, z0, -z1], dtype=float)
    req, out = coal.DistanceRequest(), []
    for k in range(0, len(rows), step):
        row = rows[k]
        q = [np.array([float(row[f"q{r}_{j}"]) for j in range(1, 7)]) for r in (1, 2)]
        pos = {r: np.asarray(fac[f"robot{r}"]["position"], dtype=float) for r in (1, 2)}
        pos[on] = pos[on] + axis * float(row["rail"])
        b1, b2 = (base_pose(pos[r], fac[f"robot{r}"]["yaw_deg"]) for r in (1, 2))
        m1, m2 = r1.place(q[0], b1), r2.place(q[1], b2)
        rr = (math.inf, None)
        for i, (oi, mi) in enumerate(zip(r1.objs, m1)):
            ti = coal.Transform3s(mi.rotation, mi.translation)
            for j, (oj, mj) in enumerate(zip(r2.objs, m2)):
                if r1.links[i] == "base_link" and r2.links[j] == "base_link":
                    continue
                res = coal.DistanceResult()
                d = coal.distance(oi.geometry, ti, oj.geometry, coal.Transform3s(mj.rotation, mj.translation),
                                  req, res)
                if d <= 0.0:  # coal reports 0/negative on overlap: confirm with a collision query
                    cres = coal.CollisionResult()
                    if coal.collide(oi.geometry, ti, oj.geometry, coal.Transform3s(mj.rotation, mj.translation),
                                    coal.CollisionRequest(), cres):
                        d = min(d, -1e-9)
                if d < rr[0]:
                    rr = (d, f"robot1.{r1.links[i]}-robot2.{r2.links[j]}")
        cage_all, cage_nb = (math.inf, None), (math.inf, None)
        for r, rob, ms in ((1, r1, m1), (2, r2, m2)):
            for l, v, m in zip(rob.links, rob.verts, ms):
                s = (v @ m.rotation.T + m.translation) @ normals.T - offsets  # (n, 6) signed distances
                p = int(np.argmin(s.min(axis=0)))
                d, where = float(s[:, p].min()), f"{PLANES[p]}.robot{r}.{l}"
                if d < cage_all[0]:
                    cage_all = (d, where)
                if l != "base_link" and d < cage_nb[0]:
                    cage_nb = (d, where)
        out.append({"sample": k, "robot_robot": rr, "cage_all": cage_all, "cage_no_base": cage_nb})
    return fac["margins"], out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", default="/tmp/raffaello-cells/kuka_kr16_pair")
    ap.add_argument("--missions", nargs="+", default=MISSIONS)
    ap.add_argument("--step", type=int, default=5)
    ap.add_argument("--mirror", default="/work/.mirror/ros-industrial+kuka_experimental/repo")
    ap.add_argument("--out", default="results/cells/kuka_kr16_pair")
    a = ap.parse_args()
    cmd = "python3 scripts/check_cell_meshes.py " + " ".join(sys.argv[1:])
    cmd = cmd.strip()
    with tempfile.TemporaryDirectory() as root:
        urdf, commit, repo = load_description(a.mirror, root)
        r1, r2 = Robot(urdf, repo), Robot(urdf, repo)  # one model per robot
        links = sorted(set(r1.links))
        print(f"{PACKAGE}/urdf/{TOP} @ {commit[:12]}: {len(r1.objs)} collision meshes on {links}")
        report = {"command": cmd, "description": f"ros-industrial/kuka_experimental@{commit} {PACKAGE}/urdf/{TOP}",
                  "collision_links": links, "step": a.step, "missions": {}}
        for mission in a.missions:
            legs_dir = need(os.path.join(a.cells, mission, "map", "legs"))
            summ = json.load(open(need(os.path.join(a.cells, mission, "robot", "summary.json"))))
            runnable = {p["leg"]: p.get("runnable") for p in summ.get("pieces", [])}
            legs = sorted(d for d in os.listdir(legs_dir) if os.path.isdir(os.path.join(legs_dir, d)))
            feas = [d for d in legs if json.load(open(need(os.path.join(legs_dir, d, "solution.json")))).get("feasible")]
            m = {"pieces": len(legs), "feasible": len(feas), "runnable": sum(bool(runnable.get(d)) for d in feas),
                 "samples": 0, "ok_robot": 0, "ok_cage": 0, "ok_cage_no_base": 0, "pieces_checked": {}}
            best = {"robot_robot": (math.inf,), "cage_all": (math.inf,), "cage_no_base": (math.inf,)}
            for d in feas:
                margins, res = check_piece(os.path.join(legs_dir, d), r1, r2, a.step)
                m["margins"] = margins
                m["pieces_checked"][d] = {k: min(x[k][0] for x in res) for k in best}
                for x in res:
                    m["samples"] += 1
                    m["ok_robot"] += x["robot_robot"][0] >= margins["robot"]
                    m["ok_cage"] += x["cage_all"][0] >= margins["distance"]
                    m["ok_cage_no_base"] += x["cage_no_base"][0] >= margins["distance"]
                    for k in best:
                        if x[k][0] < best[k][0]:
                            best[k] = (x[k][0], d, x["sample"], x[k][1])
            for k, v in best.items():
                m[k] = dict(zip(["value", "piece", "sample", "where"], v))
            m["penetration"] = any(m[k]["value"] < 0 for k in best)
            report["missions"][mission] = m
            print(f"{mission}: {m['samples']} samples; robot-robot {m['robot_robot']}; cage {m['cage_all']}; "
                  f"cage w/o base {m['cage_no_base']}")
    os.makedirs(a.out, exist_ok=True)
    json.dump(report, open(os.path.join(a.out, "mesh_check.json"), "w"), indent=1)
    pct = lambda n, m: f"{100.0 * n / m:.1f} %" if m else "n/a"
    L = ["# Mesh clearance of the KUKA KR 16-2 pair cell", "",
         f"Command: `{cmd}`", "", f"Description: {report['description']}, collision meshes (STL) of "
         f"{', '.join(links)}, loaded twice in pinocchio {pin.__version__} / coal {coal.__version__}. "
         f"Every {a.step}th sample of every feasible piece. Robot-robot = least coal mesh distance over all "
         "link pairs except base_link-base_link; cage = least signed vertex distance to the six cage planes "
         "(inward normals), over all links and without base_link (the program checks the cage on capsules "
         "turret..payload only).", "",
         "| mission | feasible / pieces (runnable) | samples | min robot-robot mesh [m] (piece, sample, pair) | "
         "min mesh-cage, all links [m] (where) | min mesh-cage, no base_link [m] (where) | penetration | "
         "robot-robot >= margins.robot | cage >= margins.distance (all / no base) |", "|" + "---|" * 9]
    for mission, m in report["missions"].items():
        f = lambda k: f"{m[k]['value']:.4f} ({m[k]['piece']}, {m[k]['sample']}, {m[k]['where']})"
        L.append(f"| {mission} | {m['feasible']} / {m['pieces']} ({m['runnable']}) | {m['samples']} | "
                 f"{f('robot_robot')} | {f('cage_all')} | {f('cage_no_base')} | {'yes' if m['penetration'] else 'no'} | "
                 f"{pct(m['ok_robot'], m['samples'])} | {pct(m['ok_cage'], m['samples'])} / "
                 f"{pct(m['ok_cage_no_base'], m['samples'])} |")
    L += ["", f"Margins (facility.toml [margins]): robot {sorted({m['margins']['robot'] for m in report['missions'].values()})} m, "
          f"distance {sorted({m['margins']['distance'] for m in report['missions'].values()})} m. Since the capsules enclose "
          "the meshes and the verdict kept capsule clearance >= the margins, mesh clearance should be >= the margins "
          "as well; trajectory.csv's g_max (the sample's worst row, <= 0 holds) is not directly comparable. "
          "The all-links cage column includes base_link against the floor: its mesh stands on z = 0, so it "
          "reads ~0 m at every sample (no capsule row covers it); the no-base column is the one the program's "
          "rows bound.", ""]
    open(os.path.join(a.out, "mesh_check.md"), "w").write("\n".join(L))
    print(f"wrote {a.out}/mesh_check.md and .json")


if __name__ == "__main__":
    main()
