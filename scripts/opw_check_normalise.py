#!/usr/bin/env python3
"""Read scripts/compare_reference.py's report on stdin; for each file it calls DIFFERENT under
PRESET and OPW, take out what names the arm (the `arm =` lines and `[arms.*]` tables of TOML
text, the URDF header comment, the arm's name and source in strings) and compare again, ignoring
timing fields as compare_reference.py does. Prints a Markdown table of the outcome per kind of
file. Used by scripts/opw_check.sh."""
import json
import re
import sys
from pathlib import Path

preset, opw = Path(sys.argv[1]), Path(sys.argv[2])
NAMES = [("KUKA KR 16-2 (OPW)", "KUKA KR 16-2"), ('"lab_kr16"', '"kuka_kr16_2"')]
TIMING = re.compile(r"(seconds|_s$|time|timing|wall|cpu)", re.I)


def toml_strip(text):
    out, skip = [], False
    for line in text.splitlines():
        if line.startswith("["):
            skip = line.startswith("[arms")
        if skip or line.startswith("arm = "):
            continue
        out.append(line)
    return "\n".join(out).rstrip()


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not TIMING.search(k)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    if isinstance(v, str):
        if "\n[" in v or v.startswith("note ="):
            return toml_strip(v)
        for a, b in NAMES:
            v = v.replace(a, b)
        return v
    return v


def same(rel):
    a, b = (preset / rel).read_text(), (opw / rel).read_text()
    if rel.endswith(".toml"):
        return toml_strip(a) == toml_strip(b)
    if rel.endswith(".urdf"):
        cut = lambda t: re.sub(r"<!--.*?-->", "", t, count=1, flags=re.S)
        return cut(a) == cut(b)
    if rel.endswith(".json"):
        return strip(json.loads(a)) == strip(json.loads(b))
    return a == b


kinds = {}
for line in sys.stdin:
    m = re.match(r"DIFFERENT (\S+):", line)
    if not m or re.search(r"\.(err|txt)$", m.group(1)) or re.search(r"times_|replay\.json", m.group(1)):
        continue
    rel = m.group(1)
    kind = re.sub(r"\d+\.\d+", "ID", rel)
    n, ok = kinds.get(kind, (0, 0))
    kinds[kind] = (n + 1, ok + same(rel))
print("| file | different | identical once the arm's names are out |")
print("|---|---|---|")
for k, (n, ok) in sorted(kinds.items()):
    print(f"| `{k}` | {n} | {ok} of {n} |")
