#!/usr/bin/env python3
"""The house check (issue 38): the shape of the library's source, read from `src/`.

Counts, in the library (src/ without src/cli/ and main.rs, which are the binary):
  - functions over 150 code lines (physical lines from `fn` to its closing brace, blank and
    comment-only lines not counted), and any over 250;
  - functions with more than 7 parameters (a `self` receiver counts, as in clippy);
  - files with more than 900 code lines before their `#[cfg(test)] mod tests`;
  - `allow(clippy::too_many_arguments)`;
  - `Result<_, String>` return types;
  - `Evaluator::new(` outside the leg model, and `Arm::gp12()` calls;
  - import circles between modules (files) and arrows up between layers, from `use crate::...`
    and inline `crate::...` paths in code (doc comments and test modules are not code). A
    module's use of its own ancestors (a child reading its parent's items) is not an edge.

Usage: scripts/check_house.py [--root DIR] [--strict]
With --strict it exits 1 when a limit of issue 38's "Done when" is broken.
"""
import argparse
import collections
import os
import re
import sys

LONG_FN = 150
MAX_FN = 250
MAX_LONG_FNS = 3
MAX_PARAMS = 7
MAX_FILE = 900

# The layers, lowest first. A module may use modules of its own layer or below; a use of a
# higher layer is an arrow up. Figures (plot) sit above the domain: the domain returns data.
LAYERS = [
    # foundations: numbers, frames, files
    ["tolerance", "rng", "rotation", "lanes", "roles", "io", "progress", "limits", "shape",
     "inpaint", "optimize"],
    # the robot's kinematics, written once, the built-in arms, and the joint interpolation
    ["kinematics", "kernel", "arms", "interp"],
    # inputs: the facility, the camera model, the mission and its curves
    ["camera", "facility", "mission", "curves", "xspace"],
    # the mapping and its verdict
    ["mapping", "constraints", "path_rows", "verdict", "diagnose", "leg"],
    # the search over x and the setups
    ["explore", "refine", "plan", "frontier", "validate"],
    # the files of a mapped piece
    ["products"],
    # the exporters of a mapped piece
    ["scene", "raster", "dataset", "robot", "view", "snapshot", "relabel", "clean"],
    # figures
    ["plot"],
    # the commands
    ["app"],
]
RANK = {m: i for i, layer in enumerate(LAYERS) for m in layer}
# Where `Evaluator::new` may be called: the leg model (and the evaluator's own file).
EVALUATOR_HOMES = {"leg", "constraints"}


def strip(text):
    """Text with comments, strings and char literals blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 8]) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'r(#*)"', text[i:])
            end = '"' + m.group(1)
            j = text.find(end, i + len(m.group(0)))
            j = n if j < 0 else j + len(end)
            out.append('""' + re.sub(r"[^\n]", " ", text[i + 2:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            j += 1
            out.append('"' + re.sub(r"[^\n]", " ", text[i + 1:j - 1]) + '"')
            i = j
        elif c == "'":
            m = re.match(r"'(\\.[^']*|[^\\'])'", text[i:])
            if m:
                out.append("' '" + " " * (len(m.group(0)) - 3))
                i += len(m.group(0))
            else:  # a lifetime
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def before_tests(text):
    m = re.search(r"^#\[cfg\(test\)\]\s*\n\s*mod tests", text, re.M)
    return text[: m.start()] if m else text


def code_lines(raw_lines):
    return sum(1 for l in raw_lines if l.strip() and not l.strip().startswith("//"))


FN_RE = re.compile(r"\bfn\s+([A-Za-z_][A-Za-z0-9_]*)\s*(<[^({]*>)?\s*\(")


def functions(raw, stripped):
    """(name, first line, code lines, parameters) of every fn with a body."""
    raw_lines = raw.split("\n")
    res = []
    for m in FN_RE.finditer(stripped):
        # parameters: from the '(' to its match
        i = m.end() - 1
        depth, j = 0, i
        while j < len(stripped):
            if stripped[j] in "([<":
                depth += 1 if stripped[j] != "<" or stripped[j - 1] != "-" else 0
            elif stripped[j] in ")]>":
                if not (stripped[j] == ">" and stripped[j - 1] in "-="):
                    depth -= 1
            if depth == 0:
                break
            j += 1
        params = stripped[i + 1:j]
        depth, count, seen = 0, 0, False
        for idx, ch in enumerate(params):
            if ch in "([<{":
                depth += 1
            elif ch in ")]>}" and not (ch == ">" and idx > 0 and params[idx - 1] == "-"):
                depth -= 1
            if ch == "," and depth == 0:
                count += 1 if seen else 0
                seen = False
            elif not ch.isspace():
                seen = True
        count += 1 if seen else 0
        # body: the first '{' or ';' after the signature at depth 0
        k = j
        while k < len(stripped) and stripped[k] not in "{;":
            k += 1
        if k >= len(stripped) or stripped[k] == ";":
            continue
        depth, e = 0, k
        while e < len(stripped):
            if stripped[e] == "{":
                depth += 1
            elif stripped[e] == "}":
                depth -= 1
                if depth == 0:
                    break
            e += 1
        first = stripped.count("\n", 0, m.start())
        last = stripped.count("\n", 0, e)
        res.append((m.group(1), first + 1, code_lines(raw_lines[first:last + 1]), count))
    return res


def module_of(rel):
    parts = rel[:-3].split("/")
    if parts[-1] == "mod":
        parts = parts[:-1]
    return "::".join(parts)


def use_paths(code):
    """Every crate:: path named in code, `use` groups expanded."""
    out = []

    def expand(prefix, s):
        s = s.strip()
        if not s:
            return
        if "{" not in s:
            out.append(prefix + s.split(" as ")[0].strip())
            return
        i = s.index("{")
        pre, inner = s[:i], s[i + 1: s.rindex("}")]
        depth, cur = 0, ""
        for ch in inner:
            depth += ch == "{"
            depth -= ch == "}"
            if ch == "," and depth == 0:
                expand(prefix + pre, cur)
                cur = ""
            else:
                cur += ch
        expand(prefix + pre, cur)

    for m in re.finditer(r"\buse\s+crate::([^;]*);", code, re.S):
        expand("", " ".join(m.group(1).split()))
    for m in re.finditer(r"(?<!use )\bcrate::((?:[A-Za-z_0-9]+::)*[A-Za-z_0-9]+)", code):
        out.append(m.group(1))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", default=os.path.join(os.path.dirname(__file__), ".."))
    ap.add_argument("--strict", action="store_true")
    a = ap.parse_args()
    src = os.path.join(a.root, "src")
    files = {}
    for d, _, fs in os.walk(src):
        for f in fs:
            if f.endswith(".rs"):
                rel = os.path.relpath(os.path.join(d, f), src)
                if rel.startswith("cli/") or rel in ("main.rs",):
                    continue
                files[rel] = open(os.path.join(d, f)).read()
    mods = {module_of(r): r for r in files if r != "lib.rs"}

    long_fns, many, big, allows, strings, evaluators, gp12 = [], [], [], [], [], [], []
    edges = collections.defaultdict(set)
    for rel, raw in sorted(files.items()):
        body = before_tests(raw)
        st = strip(body)
        n = code_lines(body.split("\n"))
        if n > MAX_FILE:
            big.append((n, rel))
        for name, line, length, params in functions(body, st):
            if length > LONG_FN:
                long_fns.append((length, f"{rel}:{line}", name))
            if params > MAX_PARAMS:
                many.append((params, f"{rel}:{line}", name))
        for m in re.finditer(r"too_many_arguments", body):
            allows.append(f"{rel}:{body.count(chr(10), 0, m.start()) + 1}")
        for m in re.finditer(r"Result<[^;{]*,\s*String\s*>", st):
            strings.append(f"{rel}:{st.count(chr(10), 0, m.start()) + 1}")
        mod = module_of(rel) if rel != "lib.rs" else ""
        for m in re.finditer(r"Evaluator::new\(", st):
            if mod.split("::")[0] not in EVALUATOR_HOMES:
                evaluators.append(f"{rel}:{st.count(chr(10), 0, m.start()) + 1}")
        for m in re.finditer(r"Arm::gp12\(\)", st):
            gp12.append(f"{rel}:{st.count(chr(10), 0, m.start()) + 1}")
        if rel == "lib.rs":
            continue
        # code only: doc comments are not dependencies (strip keeps no comments)
        for p in use_paths(strip(before_tests(raw)).replace('""', "")):
            parts = p.split("::")
            target = None
            for k in range(len(parts), 0, -1):
                c = "::".join(parts[:k])
                if c in mods:
                    target = c
                    break
            if target and target != mod and not mod.startswith(target + "::"):
                edges[mod].add(target)

    # circles: strongly connected components of the module graph (Tarjan)
    index, low, stack, on, sccs, counter = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(100000)

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                sccs.append(sorted(comp))

    for v in sorted(mods):
        if v not in index:
            visit(v)
    up, unranked = [], set()
    for a_, bs in sorted(edges.items()):
        ta = a_.split("::")[0]
        for b in sorted(bs):
            tb = b.split("::")[0]
            if ta == tb:
                continue
            for t in (ta, tb):
                if t not in RANK:
                    unranked.add(t)
            if ta in RANK and tb in RANK and RANK[tb] > RANK[ta]:
                up.append(f"{a_} -> {b}")

    def section(title, items, fmt=str):
        print(f"{title}: {len(items)}")
        for it in items:
            print("   ", fmt(it))

    section(f"functions over {LONG_FN} code lines", sorted(long_fns, reverse=True),
            lambda t: f"{t[0]:4d}  {t[2]}  ({t[1]})")
    section(f"functions with more than {MAX_PARAMS} parameters", sorted(many, reverse=True),
            lambda t: f"{t[0]:4d}  {t[2]}  ({t[1]})")
    section(f"files over {MAX_FILE} code lines before their tests", sorted(big, reverse=True),
            lambda t: f"{t[0]:4d}  {t[1]}")
    section("allow(too_many_arguments)", allows)
    section("Result<_, String>", strings)
    section("Evaluator::new outside the leg model", evaluators)
    section("Arm::gp12() calls", gp12)
    section("import circles (modules in one strongly connected set)", sccs, lambda s: " <-> ".join(s))
    for s in sccs:
        for x in s:
            inside = sorted(y for y in edges[x] if y in s)
            print(f"        {x} -> {', '.join(inside)}")
    section("arrows up (a layer using a higher one)", up)
    if unranked:
        print(f"modules in no layer: {', '.join(sorted(unranked))}")

    broken = (
        sum(1 for t in long_fns) > MAX_LONG_FNS
        or any(t[0] > MAX_FN for t in long_fns)
        or many or big or strings or evaluators or sccs or up
    )
    if a.strict and broken:
        sys.exit(1)


if __name__ == "__main__":
    main()
