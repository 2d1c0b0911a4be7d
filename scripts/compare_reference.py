#!/usr/bin/env python3
"""Compare two trees of products (for example two runs of scripts/reproduce.sh) file by file,
apart from timing fields.

    python3 scripts/compare_reference.py OLD_DIR NEW_DIR [--ignore GLOB ...]

Every file must exist in both trees. A file counts as
- "identical" when its bytes are equal;
- "timing only" when it differs only in timing fields:
  - JSON: keys named `seconds`, `*_seconds`, `*_per_second`, and whole objects under `timing`;
  - text (.txt, .md, .csv, .json when not parsed): the lines may differ only in numbers that are
    durations, i.e. a number followed by a unit `s` ("in 0.08 s", "[0.4 s]", "total 8.58 s"),
    and the cells of table columns whose header names a time (`time`, `seconds`) or a change
    derived from one (`change [%]` beside time columns);
- "different" otherwise (PNG and other binary files must be byte-identical).

Prints one line per non-identical file and a summary; exits 1 when a file is missing or
different.
"""

import argparse
import fnmatch
import json
import os
import re
import sys

TIMING_KEYS = re.compile(r"^(seconds|.*_seconds|.*_per_second)$")
TIMING_OBJECTS = {"timing"}
DURATION = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?=\s?s\b)")
TIME_HEADER = re.compile(r"time|seconds|change \[%\]", re.IGNORECASE)


def strip_json(v):
    if isinstance(v, dict):
        return {
            k: ("<timing>" if (TIMING_KEYS.match(k) or k in TIMING_OBJECTS) else strip_json(x))
            for k, x in v.items()
        }
    if isinstance(v, list):
        return [strip_json(x) for x in v]
    return v


def md_table_mask(lines):
    """Mask the cells of time columns in Markdown tables (`| a | b |` rows after a header)."""
    out = list(lines)
    cols = None
    for i, line in enumerate(lines):
        if line.startswith("|"):
            cells = line.split("|")
            if cols is None:
                cols = {j for j, c in enumerate(cells) if TIME_HEADER.search(c)}
            else:
                out[i] = "|".join("<t>" if j in cols else c for j, c in enumerate(cells))
        else:
            cols = None
    return out


def txt_table_mask(lines):
    """Mask the last column of aligned text tables whose header's last word names a time."""
    out = list(lines)
    timed = False
    for i, line in enumerate(lines):
        words = line.split()
        if not words:
            timed = False
            continue
        if TIME_HEADER.search(words[-1]) and "[" in words[-1]:
            timed = True
            continue
        if timed:
            out[i] = line.rsplit(None, 1)[0] + " <t>"
    return out


def mask_text(text):
    lines = text.splitlines()
    lines = md_table_mask(lines)
    lines = txt_table_mask(lines)
    return [DURATION.sub("<s>", l) for l in lines]


def classify(a_path, b_path):
    a = open(a_path, "rb").read()
    b = open(b_path, "rb").read()
    if a == b:
        return "identical", ""
    name = a_path.lower()
    if name.endswith(".json"):
        try:
            ja, jb = json.loads(a), json.loads(b)
        except ValueError:
            ja = jb = None
        if ja is not None:
            if strip_json(ja) == strip_json(jb):
                return "timing only", ""
            return "different", "JSON values differ outside timing fields"
    if name.endswith((".txt", ".md", ".csv", ".json", ".toml", ".yaml")):
        try:
            ta, tb = a.decode(), b.decode()
        except UnicodeDecodeError:
            return "different", "not text"
        ma, mb = mask_text(ta), mask_text(tb)
        if ma == mb:
            return "timing only", ""
        for k, (x, y) in enumerate(zip(ma, mb)):
            if x != y:
                return "different", f"line {k + 1}: {x[:100]!r} vs {y[:100]!r}"
        return "different", f"{len(ma)} vs {len(mb)} lines"
    return "different", "binary files differ"


def files(root, ignore):
    out = set()
    for d, _, fs in os.walk(root):
        for f in fs:
            rel = os.path.relpath(os.path.join(d, f), root)
            if not any(fnmatch.fnmatch(rel, g) for g in ignore):
                out.add(rel)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--ignore", action="append", default=[], help="glob of relative paths to skip")
    a = ap.parse_args()
    fa, fb = files(a.old, a.ignore), files(a.new, a.ignore)
    counts = {"identical": 0, "timing only": 0, "different": 0}
    bad = False
    for rel in sorted(fa - fb):
        print(f"missing in {a.new}: {rel}")
        bad = True
    for rel in sorted(fb - fa):
        print(f"missing in {a.old}: {rel}")
        bad = True
    for rel in sorted(fa & fb):
        kind, why = classify(os.path.join(a.old, rel), os.path.join(a.new, rel))
        counts[kind] += 1
        if kind == "different":
            print(f"DIFFERENT {rel}: {why}")
            bad = True
    print(
        f"{len(fa & fb)} files in both: {counts['identical']} identical, "
        f"{counts['timing only']} differ in timing fields only, {counts['different']} different; "
        f"{len(fa ^ fb)} in one tree only"
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
