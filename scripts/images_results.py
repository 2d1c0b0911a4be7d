#!/usr/bin/env python3
"""Figures and numbers of issue 40 into results/images/ (OpenCV for the drawing).

1. `occluded_fraction` of every frame of two `dataset --scene full` exports (the demo mission's
   planned maps at 1/2000 and 1/669): a histogram PNG each (`occlusion_1_2000.png`,
   `occlusion_1_669.png`) and the count above 0.1.
2. For a northern and a southern leg of the 1/2000 map, one frame: the full-scene frame standing
   in for the lab's photo, its mask coloured by class, the cleaned frame (`raffaello clean` with
   a recording of the planned joints) and |cleaned - mockup-only frame| x 8, side by side
   (`north_south.png`); the round trip's numbers: pixels outside the removal mask that differ
   from the mockup-only frame, and the mean absolute error of the inpainted pixels against the
   dot-free frame (`dataset --no-leds`).

Usage: scripts/images_results.py --bin RAFFAELLO --map MAP_1_2000 --full2000 DS --full669 DS
       --work DIR --out results/images [--legs 5.1:60,5.2:120]
Writes OUT/summary.json and prints it.
"""

import argparse
import csv
import json
import shutil
import subprocess
import tomllib
from pathlib import Path

import cv2
import numpy as np



def lut(ds):
    cls = json.load(open(ds / "masks" / "classes.json"))["classes"]
    t = np.zeros((256, 3), np.uint8)
    for c in cls:
        t[c["index"]] = c["colour"][::-1]
    return t, cls


def histogram(values, title, path, bins=25):
    top = max(1e-4, max(values)) * 1.1
    counts, edges = np.histogram(values, bins=bins, range=(0.0, top))
    W, H, m = 900, 420, 60
    img = np.full((H, W, 3), 255, np.uint8)
    cmax = max(1, counts.max())
    for i, c in enumerate(counts):
        x0 = m + int(i * (W - 2 * m) / bins)
        x1 = m + int((i + 1) * (W - 2 * m) / bins) - 2
        y = H - m - int(c / cmax * (H - 2 * m))
        colour = (60, 60, 200) if edges[i] >= 0.1 else (200, 120, 60)
        cv2.rectangle(img, (x0, y), (x1, H - m), colour, -1)
    cv2.line(img, (m, H - m), (W - m, H - m), (0, 0, 0), 1)
    above = sum(1 for v in values if v > 0.1)
    if top > 0.1:
        xt = m + int(0.1 / top * (W - 2 * m))
        cv2.line(img, (xt, m), (xt, H - m), (0, 0, 0), 1)
        cv2.putText(img, "0.1", (xt - 12, H - m + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    cv2.putText(img, f"threshold 0.1: {above} frames above", (W - 330, m - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    for f in np.linspace(0, top, 6):
        x = m + int(f / top * (W - 2 * m))
        cv2.putText(img, f"{f:.4f}", (x - 22, H - m + 36), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
    cv2.putText(img, f"max count {cmax}", (8, m - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    cv2.putText(img, title, (m, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1)
    cv2.putText(img, "occluded_fraction", (W // 2 - 70, H - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    cv2.imwrite(str(path), img)
    return {int(c) for c in counts}


def one_leg_map(src, leg, dst):
    if dst.exists():
        shutil.rmtree(dst)
    (dst / "legs").mkdir(parents=True)
    shutil.copytree(src / "legs" / leg, dst / "legs" / leg)


def recording(traj, samples, path):
    """A joint recording of `samples` of `traj`: the rail under its URDF joint (r1_rail, or r2_rail
    when the piece's facility.toml next to it has [rail] robot = 2), then both robots' joints."""
    rows = list(csv.DictReader(open(traj)))
    fac = tomllib.loads((traj.parent / "facility.toml").read_text())
    rail = f"r{int(fac.get('rail', {}).get('robot', 1))}_rail"
    names = [rail] + [f"r{r}_joint_{j}" for r in (1, 2) for j in ("1_s", "2_l", "3_u", "4_r", "5_b", "6_t")]
    t0 = float(rows[0]["t_facility"])
    with open(path, "w") as f:
        f.write("time," + ",".join(names) + "\n")
        for k in samples:
            r = rows[k]
            vals = [r["rail"]] + [r[f"q1_{j}"] for j in range(1, 7)] + [r[f"q2_{j}"] for j in range(1, 7)]
            f.write(repr(float(r["t_facility"]) - t0) + "," + ",".join(vals) + "\n")


def label(img, text):
    cv2.putText(img, text, (10, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 255), 2)
    return img


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", type=Path, required=True)
    ap.add_argument("--map", type=Path, required=True)
    ap.add_argument("--full2000", type=Path, required=True)
    ap.add_argument("--full669", type=Path, required=True)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--legs", default="5.1:60,5.2:120")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    a.work.mkdir(parents=True, exist_ok=True)
    summary = {"occlusion": {}, "round_trip": []}
    for name, ds in (("1_2000", a.full2000), ("1_669", a.full669)):
        labels = json.load(open(ds / "labels.json"))
        occ = [l["occluded_fraction"] for l in labels]
        s = json.load(open(ds / "summary.json"))
        histogram(occ, f"occluded_fraction, dataset --scene full --every {s['every']}, scale {name.replace('_', '/')}: {len(occ)} frames",
                  a.out / f"occlusion_{name}.png")
        summary["occlusion"][name] = {
            "frames": len(occ),
            "every": s["every"],
            "above_0.1": sum(1 for o in occ if o > 0.1),
            "max": max(occ),
            "mean": float(np.mean(occ)),
            "median": float(np.median(occ)),
            "zero_but_dots": sum(1 for l in labels if l["occluded_by"]["plug"] + l["occluded_by"]["arm"] == 0),
            "by_plug_px_max": max(l["occluded_by"]["plug"] for l in labels),
            "by_arm_px_max": max(l["occluded_by"]["arm"] for l in labels),
            "asteroid_part_shadow_frames": sum(1 for l in labels if l["asteroid_part_shadow_px"] > 0),
            "histogram": f"occlusion_{name}.png",
        }
    table, _ = lut(a.full2000)
    rows = []
    for spec in a.legs.split(","):
        leg, k = spec.split(":")
        k = int(k)
        name = f"{leg}_{k:05}"
        m = a.work / f"map_{leg}"
        one_leg_map(a.map, leg, m)
        mo, nd, cl = a.work / f"mockup_{leg}", a.work / f"nodots_{leg}", a.work / f"clean_{leg}"
        photos = a.work / f"photos_{leg}"
        for d in (mo, nd, cl, photos):
            if d.exists():
                shutil.rmtree(d)
        step = str(k) if k > 0 else "1"
        subprocess.run([str(a.bin), "dataset", str(m), "--every", step, "--out", str(mo)], check=True, stdout=subprocess.DEVNULL)
        subprocess.run([str(a.bin), "dataset", str(m), "--every", step, "--no-leds", "--out", str(nd)], check=True, stdout=subprocess.DEVNULL)
        photos.mkdir()
        shutil.copy(a.full2000 / "frames" / f"{name}.png", photos / f"{name}.png")
        rec = a.work / f"rec_{leg}.csv"
        recording(m / "legs" / leg / "trajectory.csv", [k], rec)
        subprocess.run([str(a.bin), "clean", str(m), "--joints", str(rec), "--photos", str(photos), "--dataset", str(mo), "--out", str(cl)],
                       check=True, stdout=subprocess.DEVNULL)
        full = cv2.imread(str(photos / f"{name}.png"))
        mask = cv2.imread(str(cl / "masks" / f"{name}.png"), cv2.IMREAD_UNCHANGED)
        full_mask = cv2.imread(str(a.full2000 / "masks" / f"{name}.png"), cv2.IMREAD_UNCHANGED)
        cleaned = cv2.imread(str(cl / "cleaned" / f"{name}.png"))
        removal_px = cv2.imread(str(cl / "removal" / f"{name}.png"), cv2.IMREAD_UNCHANGED)
        removal = removal_px > 0
        alone = cv2.imread(str(mo / "frames" / f"{name}.png"))
        dotfree = cv2.imread(str(nd / "frames" / f"{name}.png"))
        lab_full = json.load(open(a.full2000 / "labels" / f"{name}.json"))
        lab_clean = json.load(open(cl / "labels" / f"{name}.json"))
        csum = json.load(open(cl / "summary.json"))["frames"][0]
        g_clean, g_alone, g_free = cleaned[:, :, 0].astype(int), alone[:, :, 0].astype(int), dotfree[:, :, 0].astype(int)
        outside_diff = int(((g_clean != g_alone) & ~removal).sum())
        # The inpainted pixels (128 in the removal mask): their error against the dot-free frame.
        hole = removal_px == 128
        mae = float(np.abs(g_clean[hole] - g_free[hole]).mean()) if hole.any() else None
        dots_px = int((mask == 3).sum())
        dots_mae = float(np.abs(g_clean[mask == 3] - g_free[mask == 3]).mean()) if dots_px else None
        diff = np.clip(np.abs(cleaned.astype(int) - alone.astype(int)) * 8, 0, 255).astype(np.uint8)
        hemi = "north" if json.load(open(m / "legs" / leg / "solution.json"))["hemisphere"] > 0 else "south"
        row = np.hstack([label(full.copy(), f"{name} ({hemi}): full scene"), label(table[mask], "mask by class"),
                         label(cleaned.copy(), "cleaned"), label(diff, "|cleaned - mockup only| x 8")])
        rows.append(cv2.resize(row, (row.shape[1] // 2, row.shape[0] // 2), interpolation=cv2.INTER_AREA))
        summary["round_trip"].append({
            "frame": name,
            "hemisphere": hemi,
            "masks_equal_the_full_scene_export": bool((mask == full_mask).all()),
            "removed_px": csum["removed_px"],
            "inpainted_px": csum["inpainted_px"],
            "blackened_px": csum["blackened_px"],
            "outside_removal_differing_from_mockup_only_px": outside_diff,
            "asteroid_part_shadow_px": lab_full["asteroid_part_shadow_px"],
            "inpainted_in_removal_png_px": int(hole.sum()),
            "inpainting_mae_vs_dot_free": mae,
            "dot_pixels": dots_px,
            "dot_pixels_mae_vs_dot_free": dots_mae,
            "occluded_fraction": lab_clean["occluded_fraction"],
            "asteroid_visible_px": lab_clean["asteroid_visible_px"],
        })
    # The legend of the classes under the figure.
    fig = np.vstack(rows)
    _, cls = lut(a.full2000)
    legend = np.full((40, fig.shape[1], 3), 255, np.uint8)
    x = 10
    for c in cls:
        cv2.rectangle(legend, (x, 10), (x + 20, 30), tuple(int(v) for v in c["colour"][::-1]), -1)
        cv2.rectangle(legend, (x, 10), (x + 20, 30), (0, 0, 0), 1)
        cv2.putText(legend, f'{c["index"]} {c["name"]}', (x + 26, 27), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
        x += 150
    cv2.imwrite(str(a.out / "north_south.png"), np.vstack([fig, legend]))
    summary["figure"] = "north_south.png"
    (a.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
