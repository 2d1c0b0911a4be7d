#!/usr/bin/env python3
"""Outside check of the dataset's masks (issue 40) with OpenCV and pinocchio (PyPI `pin`).

For a mapped folder MAPDIR, the script
1. writes an OBJ shape model of its own (an icosphere of level 4 with a few seeded bumps, on the
   unit semi-axes; raffaello scales it to the leg's scaled semi-axes, `Shape::from_obj`: the
   largest |coordinate| becomes the largest scaled semi-axis), copies MAPDIR's legs with
   `[mockup] shape_model` pointing at it, and runs
   `raffaello dataset COPY --scene full --every K --out DS` (frames, masks, labels, camera.json
   and the per-piece URDFs in DS/robot/ID.urdf);
2. for every frame: pinocchio FK of the piece's URDF at the label's joints (rail, robot 1,
   robot 2; the rail is the URDF's r1_rail, or r2_rail when it carries robot 2), the camera pose
   from the frame `r1_camera` (OpenCV optical frame), and
   `cv2.projectPoints` with camera.json's cameraMatrix and distCoeffs:
   - points sampled on the surfaces of robot 2's collision shapes (the URDF's cylinders and
     spheres of r2_base_link and robot 2's six links, class `arm`) and of the plug (r2_mockup_mount's
     cylinder, class `plug`) that project into the image must land on a mask pixel of their class,
     or of a class whose surface is in front of them along the pixel's ray (the arm's and the
     plug's shapes by an analytic ray test, the mockup by a ray test on the OBJ's triangles):
     the fraction is reported (target >= 0.99);
   - the OBJ's triangles, moved by FK of `r2_mockup` and projected, filled (cv2.fillPoly) into the
     mockup's silhouette, against the mask's `asteroid` pixels: the IoU (target >= 0.95);
3. reads `occluded_fraction` of every frame.

Usage: scripts/check_masks.py MAPDIR --bin target/release/raffaello --work DIR [--every K]
       [--json OUT.json] [--dataset DS]   (--dataset: use an existing --scene full export of the
       default procedural mockup for the occlusion numbers only)
Exits 1 when a target is missed.
"""

import argparse
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pinocchio as pin

# The URDF readers shared with the FK check (the rail joint, the camera and mockup frames).
sys.path.insert(0, str(Path(__file__).resolve().parent))
from check_urdf_pinocchio import payload_frame, rail_joint  # noqa: E402

CLASSES = {"background": 0, "asteroid": 1, "plug": 2, "dots": 3, "arm": 4, "cage": 5, "lamp": 6}


def arm_joints(model):
    """Both robots' revolute joints in chain order (any arm's names; the rail is prismatic)."""
    rail = rail_joint(model)
    return [model.names[j] for r in (1, 2) for j in range(1, model.njoints)
            if model.names[j].startswith(f"r{r}_") and model.names[j] != rail]


def icosphere(level):
    t = (1 + 5 ** 0.5) / 2
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    v = [np.array(p, float) / np.linalg.norm(p) for p in v]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11],
         [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    for _ in range(level):
        mid = {}

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                mid[key] = len(v) - 1
            return mid[key]

        nf = []
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        f = nf
    return np.array(v), np.array(f)


def write_obj(path, semi):
    """A bumpy body on semi-axes `semi` (unit scale, raffaello rescales), seeded."""
    v, f = icosphere(4)
    rng = np.random.default_rng(40)
    h = np.zeros(len(v))
    for _ in range(12):
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        r = rng.uniform(0.2, 0.6)
        h += rng.uniform(-0.08, 0.08) * np.exp(-(np.arccos(np.clip(v @ c, -1, 1)) / r) ** 2)
    p = v * np.array(semi) * (1 + h)[:, None]
    with open(path, "w") as out:
        out.write("# bumpy test body for scripts/check_masks.py\n")
        for x in p:
            out.write(f"v {x[0]:.9f} {x[1]:.9f} {x[2]:.9f}\n")
        for t in f:
            out.write(f"f {t[0] + 1} {t[1] + 1} {t[2] + 1}\n")
    return p, f


def with_shape_model(src, dst, obj):
    """Copy the legs of map `src` to `dst` with `[mockup] shape_model = obj`."""
    if dst.exists():
        shutil.rmtree(dst)
    (dst / "legs").mkdir(parents=True)
    # The map's summary names the mission's body (without it `dataset` refuses the copy); the
    # body it records gets the same shape model as the copied legs.
    if (src / "summary.json").is_file():
        summary = json.loads((src / "summary.json").read_text())
        if isinstance(summary.get("body"), dict):
            summary["body"]["shape_model"] = str(obj)
        (dst / "summary.json").write_text(json.dumps(summary, indent=1))
    for leg in sorted((src / "legs").iterdir()):
        if not (leg / "trajectory.csv").is_file():
            continue
        d = dst / "legs" / leg.name
        d.mkdir()
        for name in ("trajectory.csv", "solution.json"):
            shutil.copy(leg / name, d / name)
        text = (leg / "facility.toml").read_text()
        assert "\n[mockup]\n" in text, leg
        text = text.replace("\n[mockup]\n", f'\n[mockup]\nshape_model = "{obj}"\n', 1)
        (d / "facility.toml").write_text(text)


def ray_capsule(o, d, a, b, r):
    """Entry distance of unit ray o + t d into the capsule a-b, r (inf if none)."""
    best = math.inf
    for c in (a, b):
        oc = o - c
        bb = oc @ d
        h = bb * bb - (oc @ oc - r * r)
        if h >= 0:
            t = -bb - math.sqrt(h)
            if t > 1e-9:
                best = min(best, t)
    if np.linalg.norm(b - a) == 0.0:
        return best
    return min(best, ray_cylinder(o, d, a, b, r))


def ray_cylinder(o, d, a, b, r):
    """Entry distance of unit ray o + t d into the flat-ended cylinder a-b, r (inf if none)."""
    ba = b - a
    L = np.linalg.norm(ba)
    w = ba / L
    oa = o - a
    dw, ow = d @ w, oa @ w
    dp, op = d - w * dw, oa - w * ow
    qa, qb, qc = dp @ dp, dp @ op, op @ op - r * r
    if qa < 1e-300:
        if qc > 0:
            return math.inf
        t0, t1 = -math.inf, math.inf
    else:
        h = qb * qb - qa * qc
        if h < 0:
            return math.inf
        s = math.sqrt(h)
        t0, t1 = (-qb - s) / qa, (-qb + s) / qa
    if abs(dw) < 1e-300:
        if ow < 0 or ow > L:
            return math.inf
    else:
        s0, s1 = sorted(((-ow) / dw, (L - ow) / dw))
        t0, t1 = max(t0, s0), min(t1, s1)
    if t0 > t1 or t1 <= 1e-9:
        return math.inf
    return t0 if t0 > 1e-9 else math.inf


def ray_mesh(o, d, tri):
    """Nearest t > 0 of unit ray o + t d on triangles tri (n, 3, 3), Moller-Trumbore, vectorised."""
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-300
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = o - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ d) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (u <= 1) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
    return float(t[hit].min()) if hit.any() else math.inf


def shape_points(geom, n_side=24, n_len=8):
    """Surface points of a coal Cylinder / Sphere in its own frame."""
    g = geom.geometry
    name = type(g).__name__
    pts = []
    if name == "Cylinder":
        r, hl = g.radius, g.halfLength
        for i in range(n_side):
            a = 2 * math.pi * i / n_side
            for j in range(n_len + 1):
                pts.append([r * math.cos(a), r * math.sin(a), -hl + 2 * hl * j / n_len])
            for rr in (0.5 * r, r * 0.95):
                for z in (-hl, hl):
                    pts.append([rr * math.cos(a), rr * math.sin(a), z])
    elif name == "Sphere":
        r = g.radius
        for i in range(1, 12):
            th = math.pi * i / 12
            for k in range(n_side):
                ph = 2 * math.pi * k / n_side
                pts.append([r * math.sin(th) * math.cos(ph), r * math.sin(th) * math.sin(ph), r * math.cos(th)])
        pts += [[0, 0, r], [0, 0, -r]]
    else:
        return np.zeros((0, 3))
    return np.array(pts)


def analytic(geom, placement):
    """(kind, a, b, r) of a placed coal shape in world coordinates for the ray tests."""
    g = geom.geometry
    name = type(g).__name__
    if name == "Cylinder":
        a = placement.act(np.array([0, 0, -g.halfLength]))
        b = placement.act(np.array([0, 0, g.halfLength]))
        return ("cyl", a, b, g.radius)
    if name == "Sphere":
        c = placement.translation.copy()
        return ("cap", c, c, g.radius)
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("map_dir", type=Path)
    ap.add_argument("--bin", type=Path, required=True)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    work = a.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    obj = work / "check_body.obj"
    unit, faces = write_obj(obj, [1.0, 0.55, 0.39])
    copy = work / "map_obj"
    with_shape_model(a.map_dir, copy, obj)
    ds = work / "dataset_obj"
    if ds.exists():
        shutil.rmtree(ds)
    subprocess.run([str(a.bin), "dataset", str(copy), "--scene", "full", "--every", str(a.every), "--out", str(ds)],
                   check=True, stdout=subprocess.DEVNULL)
    cam = json.load(open(ds / "camera.json"))
    K = np.array(cam["cameraMatrix"], float)
    dist = np.array(cam["distCoeffs"], float)
    W, H = cam["Nu"], cam["Nv"]
    labels = json.load(open(ds / "labels.json"))
    cache = {}
    tot = {"arm": [0, 0], "plug": [0, 0]}
    ious, worst = [], []
    for lab in labels:
        leg = lab["leg"]
        if leg not in cache:
            urdf = ds / "robot" / f"{leg}.urdf"
            model, cmodel, _ = pin.buildModelsFromUrdf(str(urdf), geometry_types=[pin.COLLISION, pin.VISUAL])
            sol = json.load(open(copy / "legs" / leg / "solution.json"))
            fac = (copy / "legs" / leg / "facility.toml").read_text()
            semi = [float(x) for x in fac.split("semi_axes = [", 1)[1].split("]", 1)[0].replace("\n", "").split(",") if x.strip()]
            k = max(semi) * sol["scale"] / np.abs(unit).max()
            cache[leg] = (model, cmodel, unit * k)
        model, cmodel, verts = cache[leg]
        data, cdata = model.createData(), pin.GeometryData(cmodel)
        q = pin.neutral(model)
        vals = dict(zip(arm_joints(model), lab["joints_robot1"] + lab["joints_robot2"]))
        vals[rail_joint(model)] = lab["rail_position"]
        for name, v in vals.items():
            q[model.joints[model.getJointId(name)].idx_q] = v
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, cmodel, cdata)
        cam_frame, tgt_frame = payload_frame(model, "camera"), payload_frame(model, "mockup")
        oMc = data.oMf[model.getFrameId(cam_frame)]
        oMt = data.oMf[model.getFrameId(tgt_frame)]
        mockup_prefix = tgt_frame[:3]
        cMo = oMc.inverse()
        rvec, _ = cv2.Rodrigues(cMo.rotation)
        tvec = cMo.translation.reshape(3, 1)
        mask = cv2.imread(str(ds / "masks" / lab["mask"]), cv2.IMREAD_UNCHANGED)
        assert mask.shape == (H, W), lab["mask"]
        # The mockup in world coordinates: its triangles for the ray tests and the silhouette.
        vw = (oMt.rotation @ verts.T).T + oMt.translation
        tri = vw[faces]
        img, _ = cv2.projectPoints(vw.reshape(-1, 1, 3), rvec, tvec, K, dist)
        img = img.reshape(-1, 2)
        sil = np.zeros((H, W), np.uint8)
        # Only triangles wholly in front of the camera.
        zc = (cMo.rotation @ vw.T).T[:, 2] + cMo.translation[2]
        for t in faces:
            if (zc[t] > 0).all():
                cv2.fillPoly(sil, [np.round(img[t] * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
        ast = mask == CLASSES["asteroid"]
        inter, union = np.logical_and(sil > 0, ast).sum(), np.logical_or(sil > 0, ast).sum()
        iou = inter / union if union else 1.0
        ious.append(iou)
        # Points on robot 2's shapes and the plug.
        shapes = []
        for gi, go in enumerate(cmodel.geometryObjects):
            link = model.frames[go.parentFrame].name
            if link.startswith(f"{mockup_prefix}mockup_mount"):
                cls = "plug"
            elif link.startswith(mockup_prefix) and not link.startswith(f"{mockup_prefix}mockup"):
                cls = "arm"
            else:
                continue
            an = analytic(go, cdata.oMg[gi])
            if an is not None:
                shapes.append((cls, go, cdata.oMg[gi], an))
        o = oMc.translation
        hits = {"arm": [0, 0], "plug": [0, 0]}
        for cls, go, M, _ in shapes:
            pts = shape_points(go)
            if len(pts) == 0:
                continue
            pw = (M.rotation @ pts.T).T + M.translation
            pc = (cMo.rotation @ pw.T).T + cMo.translation
            front = pc[:, 2] > 1e-3
            if not front.any():
                continue
            px, _ = cv2.projectPoints(pw[front].reshape(-1, 1, 3), rvec, tvec, K, dist)
            px = px.reshape(-1, 2)
            for p, uv in zip(pw[front], px):
                u, v = int(round(uv[0])), int(round(uv[1]))
                if not (0 <= u < W and 0 <= v < H):
                    continue
                got = int(mask[v, u])
                hits[cls][1] += 1
                if got == CLASSES[cls]:
                    hits[cls][0] += 1
                    continue
                # Another class: accepted when its surface is in front along the pixel's ray.
                d = p - o
                depth = np.linalg.norm(d)
                d /= depth
                ok = False
                if got in (CLASSES["arm"], CLASSES["plug"]):
                    want = "arm" if got == CLASSES["arm"] else "plug"
                    for c2, _, _, (kind, a2, b2, r2) in shapes:
                        if c2 != want:
                            continue
                        t = ray_cylinder(o, d, a2, b2, r2) if kind == "cyl" else ray_capsule(o, d, a2, b2, r2)
                        if t < depth - 1e-6:
                            ok = True
                            break
                elif got in (CLASSES["asteroid"], CLASSES["dots"]):
                    ok = ray_mesh(o, d, tri) < depth - 1e-6 or got == CLASSES["dots"]
                if ok:
                    hits[cls][0] += 1
                elif len(worst) < 20:
                    worst.append({"frame": lab["filename"], "class": cls, "pixel": [u, v], "mask": got})
        for c in tot:
            tot[c][0] += hits[c][0]
            tot[c][1] += hits[c][1]
    frac = {c: (tot[c][0] / tot[c][1] if tot[c][1] else None) for c in tot}
    all_ok = sum(t[0] for t in tot.values()) / max(1, sum(t[1] for t in tot.values()))
    occ = [l["occluded_fraction"] for l in labels]
    out = {
        "frames": len(labels),
        "points_on_their_class_or_behind_a_nearer_surface": all_ok,
        "per_class": {c: {"fraction": frac[c], "points": tot[c][1]} for c in tot},
        "iou_min": min(ious),
        "iou_mean": float(np.mean(ious)),
        "occluded_fraction_max": max(occ),
        "misses_first": worst,
        "command": " ".join(sys.argv),
    }
    print(json.dumps(out, indent=1))
    if a.json:
        a.json.write_text(json.dumps(out, indent=1) + "\n")
    if all_ok < 0.99 or min(ious) < 0.95:
        sys.exit(1)


if __name__ == "__main__":
    main()
