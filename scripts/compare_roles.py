#!/usr/bin/env python3
"""Compare two runs of scripts/feasible_vs_runnable.sh that differ only in the roles: BUILT (the
built-in cell: lab robot 1 carries the camera) and SWAPPED (`[roles] camera = 2` with the two
`[robot*]` tables, `rail.robot` and the controller rows swapped, examples/facility_roles_r2.toml).

The mapping and the verdict are the camera arm's and the mockup arm's, so the two must give the
same numbers and only the lab's names may move. Per mission and scale, for every mapped piece:
- `map/summary.json` and `robot/summary.json` and every `robot/ID_run.json`: apart from timing
  fields (scripts/compare_reference.py's: `seconds`, `*_seconds`, `*_per_second`, `timing`), equal
  to BUILT's with the lab numbers swapped in every string and key (robot1 <-> robot2, "robot 1" <-> "robot 2",
  r1_ <-> r2_, _r1 <-> _r2, q1_ <-> q2_, R1 <-> R2, RB1 <-> RB2) and the work folders made one;
- `map/legs/ID/trajectory.csv`: the same header, and every column of SWAPPED equal (as text) to
  BUILT's column of the other lab robot (q1_* <-> q2_*, dq1_* <-> dq2_*, mu1_r1 <-> mu1_r2), every
  other column equal;
- `robot/ID.JBI`: GROUP1's positions C00000.. of SWAPPED equal to BUILT's GROUP2 ones and back,
  the base axis BC.. equal, the base axis (BS1) in the other group than BUILT's (it goes with
  the rail's arm), and
  every line that is not a position, a group header or a comment equal once the motion lines'
  positions are dropped (their speeds VJ compared as a set);
- `replay.json` (pinocchio + coal): the same pass or fail per run.
Prints a Markdown table and writes --json with every difference found (the first 20 per file).

Usage: scripts/compare_roles.py BUILT SWAPPED --missions "demo_itokawa ..." --scales "2000"
       [--json OUT.json]
"""

import argparse
import csv
import json
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_reference import strip_json  # noqa: E402  (timing fields: seconds, *_per_second, ...)

SWAPS = [
    (r"robot([12])", lambda m: f"robot{3 - int(m.group(1))}"),
    (r"robot ([12])\b", lambda m: f"robot {3 - int(m.group(1))}"),
    (r"\br([12])_", lambda m: f"r{3 - int(m.group(1))}_"),
    (r"_r([12])\b", lambda m: f"_r{3 - int(m.group(1))}"),
    (r"_R([12])\b", lambda m: f"_R{3 - int(m.group(1))}"),
    (r"\bq([12])_", lambda m: f"q{3 - int(m.group(1))}_"),
    (r"\bdq([12])_", lambda m: f"dq{3 - int(m.group(1))}_"),
    (r"\bR([12])\b", lambda m: f"R{3 - int(m.group(1))}"),
    (r"\bRB([12])\b", lambda m: f"RB{3 - int(m.group(1))}"),
]
PATTERN = re.compile("|".join(f"(?:{p})" for p, _ in SWAPS))


# Phrases that list both lab robots' keys in lab order: the same in both cells.
KEPT = ["park_r1, park_r2"]


def swap(s):
    """Swap every lab number in `s` (one pass: robot1 -> robot2 and robot2 -> robot1), apart
    from the phrases of KEPT."""
    for i, k in enumerate(KEPT):
        s = s.replace(k, f"\0{i}\0")
    return swap_all(s)


def swap_all(s):
    def one(m):
        text = m.group(0)
        for p, f in SWAPS:
            mm = re.fullmatch(p, text)
            if mm:
                return f(mm)
        return text
    out = PATTERN.sub(one, s)
    for i, k in enumerate(KEPT):
        out = out.replace(f"\0{i}\0", k)
    return out


def norm(v, roots):
    """`v` with its work folders replaced by one placeholder."""
    if isinstance(v, str):
        for r in roots:
            v = v.replace(r, "<WORK>")
        return v
    if isinstance(v, list):
        return [norm(x, roots) for x in v]
    if isinstance(v, dict):
        return {norm(k, roots): norm(x, roots) for k, x in v.items()}
    return v


# Arrays written in lab order (robot 1's entry first): swapped with the robots.
LAB_PAIRS = {"max_vj", "suggested"}
# Lists of file names, in lab order: compared as sets.
FILE_LISTS = {"files"}


def swapped(v, key=None):
    if isinstance(v, str):
        return swap(v)
    if isinstance(v, list):
        out = [swapped(x) for x in v]
        if key in LAB_PAIRS and len(out) == 2:
            out.reverse()
        return out
    if isinstance(v, dict):
        return {swap(k): swapped(x, k) for k, x in v.items()}
    return v


def sort_file_lists(v):
    if isinstance(v, list):
        return [sort_file_lists(x) for x in v]
    if isinstance(v, dict):
        return {k: sorted(x) if k in FILE_LISTS and isinstance(x, list) else sort_file_lists(x) for k, x in v.items()}
    return v


def diff(a, b, where="", out=None):
    """Paths where the JSON trees `a` and `b` differ."""
    out = [] if out is None else out
    if type(a) is not type(b):
        out.append(f"{where}: {a!r:.80} vs {b!r:.80}")
    elif isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{where}.{k}: only in {'swapped' if k in b else 'built-in'}")
            else:
                diff(a[k], b[k], f"{where}.{k}", out)
    elif isinstance(a, list):
        if len(a) != len(b):
            out.append(f"{where}: {len(a)} vs {len(b)} items")
        for i, (x, y) in enumerate(zip(a, b)):
            diff(x, y, f"{where}[{i}]", out)
    elif a != b:
        out.append(f"{where}: {a!r:.80} vs {b!r:.80}")
    return out


def compare_json(pa, pb, roots):
    a = sort_file_lists(swapped(norm(strip_json(json.loads(pa.read_text())), roots)))
    b = sort_file_lists(norm(strip_json(json.loads(pb.read_text())), roots))
    return diff(a, b)


def compare_csv(pa, pb):
    ra = list(csv.reader(open(pa, newline="")))
    rb = list(csv.reader(open(pb, newline="")))
    if ra[0] != rb[0]:
        return [f"header: {ra[0]} vs {rb[0]}"]
    head = ra[0]
    other = [head.index(swap(h)) if swap(h) in head else i for i, h in enumerate(head)]
    out = []
    if len(ra) != len(rb):
        out.append(f"{len(ra)} vs {len(rb)} rows")
    for k, (x, y) in enumerate(zip(ra[1:], rb[1:]), start=2):
        for i, j in enumerate(other):
            if y[i] != x[j]:
                out.append(f"line {k} {head[i]}: {y[i]} vs built-in {head[j]} {x[j]}")
    return out


def jbi(path):
    lines = path.read_bytes().decode("latin-1").split("\r\n")
    pos = {l.split("=", 1)[0]: l.split("=", 1)[1] for l in lines if re.match(r"^B?C\d{5}=", l)}
    groups = [l for l in lines if l.startswith("///GROUP")]
    rest, vj = [], []
    for l in lines:
        if re.match(r"^B?C\d{5}=", l) or l.startswith("///GROUP") or l.startswith("'") or l.startswith("//NAME"):
            continue
        if "MOVJ" in l:
            vj.append(sorted(re.findall(r"VJ=([\d.]+)", l)))
            rest.append(re.sub(r"B?C\d{5} ", "", re.sub(r"VJ=[\d.]+", "VJ", l)))
        else:
            rest.append(l)
    npos = next((l for l in lines if l.startswith("///NPOS")), "///NPOS 0")
    n = int(npos.split()[1].split(",")[0]) // 2
    return pos, groups, rest, vj, n


def compare_jbi(pa, pb):
    a, ga, ra, va, n = jbi(pa)
    b, gb, rb, vb, _ = jbi(pb)
    out = []
    # The control groups follow the lab numbers (GROUP1 is RB1 in both); the base axis BS1 goes
    # with the rail's robot, so to the other group.
    want = sorted(f"///GROUP{g} RB{g}" + (",BS1" if f"///GROUP{3 - g} RB{3 - g},BS1" in ga else "") for g in (1, 2))
    if sorted(gb) != want:
        out.append(f"groups {gb}, expected {want}")
    for key, v in b.items():
        if key.startswith("BC"):
            w = a.get(key)
        else:
            k = int(key[1:])
            w = a.get(f"C{(k + n) % (2 * n):05}")
        if v != w:
            out.append(f"{key}: {v} vs built-in {w}")
    if len(a) != len(b):
        out.append(f"{len(a)} vs {len(b)} positions")
    if ra != rb:
        d = next(i for i, (x, y) in enumerate(zip(ra + [""], rb + [""])) if x != y)
        out.append(f"line {d}: {rb[d] if d < len(rb) else ''!r:.100} vs built-in {ra[d] if d < len(ra) else ''!r:.100}")
    if va != vb:
        out.append("motion speeds VJ differ")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("built", type=Path)
    ap.add_argument("swapped", type=Path)
    ap.add_argument("--missions", required=True)
    ap.add_argument("--scales", required=True)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    roots = sorted({str(args.built.resolve()), str(args.swapped.resolve())}, key=len, reverse=True)
    report, rows, bad = [], [], 0
    for m in args.missions.split():
        for s in args.scales.split():
            run = f"{m}_1_{s}"
            A, B = args.built / run, args.swapped / run
            problems = {}
            files = 0

            def check(name, f, *paths):
                nonlocal files
                pa, pb = paths
                if not pa.exists() or not pb.exists():
                    problems[name] = [f"missing: built-in {pa.exists()}, swapped {pb.exists()}"]
                    return
                files += 1
                d = f(pa, pb)
                if d:
                    problems[name] = d[:20] + ([f"... {len(d) - 20} more"] if len(d) > 20 else [])

            check("map/summary.json", lambda a, b: compare_json(a, b, roots), A / "map/summary.json", B / "map/summary.json")
            check("robot/summary.json", lambda a, b: compare_json(a, b, roots), A / "robot/summary.json", B / "robot/summary.json")
            legs = sorted(p.name for p in (A / "map/legs").iterdir()) if (A / "map/legs").is_dir() else []
            jobs = 0
            for leg in legs:
                check(f"legs/{leg}/trajectory.csv", compare_csv, A / f"map/legs/{leg}/trajectory.csv", B / f"map/legs/{leg}/trajectory.csv")
                for name in [f"{leg}_run.json"]:
                    if (A / "robot" / name).exists() or (B / "robot" / name).exists():
                        check(f"robot/{name}", lambda a, b: compare_json(a, b, roots), A / "robot" / name, B / "robot" / name)
                for job in sorted((A / "robot").glob(f"{leg}*.JBI")):
                    if job.name == f"{leg}.JBI":
                        jobs += 1
                        check(f"robot/{job.name}", compare_jbi, job, B / "robot" / job.name)
            rep = {}
            for w, d in (("built", A), ("swapped", B)):
                try:
                    rep[w] = {r["leg"]: r.get("passed") for r in json.loads((d / "replay.json").read_text())["runs"]}
                except (OSError, KeyError, json.JSONDecodeError):
                    rep[w] = None
            if rep["built"] != rep["swapped"]:
                problems["replay.json"] = [f"passed per run: built-in {rep['built']} vs swapped {rep['swapped']}"]
            passed = sum(1 for v in (rep["swapped"] or {}).values() if v)
            try:
                rs = json.loads((B / "robot/summary.json").read_text())
                runnable = f"{sum(1 for p in rs['pieces'] if p.get('runnable'))} of {len(rs['pieces'])}"
            except (OSError, KeyError, json.JSONDecodeError):
                runnable = "?"
            bad += len(problems)
            rows.append((run, len(legs), runnable, jobs, passed, files, len(problems),
                         "; ".join(f"{k}: {v[0]}" for k, v in list(problems.items())[:2])))
            report.append({"run": run, "pieces": len(legs), "runnable": runnable, "jobs": jobs,
                           "replay_passed": passed, "files_compared": files, "differences": problems})
    print("| run | pieces | runnable (swapped) | INFORM jobs | replay passes (swapped) | files compared | files that differ | first differences |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(str(x) for x in r) + " |")
    print(f"\n{bad} file(s) differ beyond the lab names.")
    if args.json:
        args.json.write_text(json.dumps({"built": str(args.built), "swapped": str(args.swapped), "runs": report}, indent=1) + "\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
