#!/usr/bin/env python3
"""The library's import graph, checked: every `crate::a::b` (and `super::` path) a file uses is an
edge between top-level modules; the modules are ordered in layers (LAYERS, lowest first) and a
module may import only from its own layer or below. Prints the cycles between files and between
top-level modules, the upward imports, the largest file and the longest function; exits 1 when
there is a cycle or an upward import.
    scripts/import-graph.py [src-dir]"""
import os
import re
import sys

# Lowest first. A module may use a module of its own layer or of one below.
# The core at the bottom (geometry up to the estimator), the adapters and the drivers above it: `config`
# builds the core's options, `io` converts file and message formats, `sim` writes sequences, `faults` damaged copies of them, `pipeline`
# runs sessions, `ros` is the live node.
LAYERS = [
    ["geometry", "time", "logging", "thread_priority"],
    ["geo", "anomaly", "solver", "vision"],
    ["measurements"],
    ["imu", "frontend"],
    ["estimator"],
    ["config"],
    ["io"],
    ["eval"],
    ["sim", "faults"],
    ["pipeline"],
    ["ros"],
    ["main"],
]
LAYER = {m: i for i, names in enumerate(LAYERS) for m in names}


def module_of(path, root):
    rel = os.path.relpath(path, root)[:-3]
    parts = rel.split(os.sep)
    if parts[-1] in ("mod", "lib"):
        parts = parts[:-1]
    return parts


def resolve(parts, segs):
    """`use super::x` / `crate::x` from the file `parts` -> absolute module path."""
    if segs[0] == "crate" or segs[0] == "icgvins":
        return segs[1:]
    cur = list(parts)
    if segs[0] == "self":
        return cur + segs[1:]
    while segs and segs[0] == "super":
        cur = cur[:-1]
        segs = segs[1:]
    return cur + segs


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "src")
    files = {}
    for d, _, names in os.walk(root):
        for n in names:
            if n.endswith(".rs"):
                p = os.path.join(d, n)
                files[tuple(module_of(p, root))] = p
    known = set(files)
    path_re = re.compile(r"\b((?:crate|super|icgvins)(?:::\w+)+)")
    file_edges = {}
    top_edges = {}
    largest = (0, "")
    longest = (0, "")
    for mod, p in files.items():
        text = open(p).read()
        lines = text.split("\n")
        # Code only: the unit tests at the bottom may reach anywhere.
        cut = text.find("#[cfg(test)]")
        code = text if cut < 0 else text[:cut]
        n = len(lines)
        if n > largest[0]:
            largest = (n, p)
        # Function lengths: from a `fn` line to the closing brace at its indentation.
        for i, l in enumerate(lines):
            m = re.match(r"^(\s*)(pub(\([^)]*\))? )?(const )?(async )?(unsafe )?fn (\w+)", l)
            if not m or l.rstrip().endswith(";"):
                continue
            ind = m.group(1)
            for j in range(i + 1, n):
                if lines[j].startswith(ind + "}") and not lines[j].startswith(ind + "})"):
                    if j - i + 1 > longest[0]:
                        longest = (j - i + 1, f"{p}:{i + 1} {m.group(7)}")
                    break
        src_top = mod[0] if mod else "lib"
        if mod == ("main",):
            src_top = "main"
        for use in path_re.findall(code):
            segs = use.split("::")
            if segs[0] == "icgvins" and mod != ("main",) and not p.endswith("main.rs"):
                continue
            target = resolve(list(mod), segs)
            # The longest prefix that is a file.
            while target and tuple(target) not in known:
                target = target[:-1]
            if not target or tuple(target) == mod:
                continue
            file_edges.setdefault(mod, set()).add(tuple(target))
            dst_top = target[0]
            if dst_top != src_top and src_top != "lib":
                top_edges.setdefault(src_top, set()).add(dst_top)
    bad = 0

    def cycles(edges):
        found, state, stack = [], {}, []

        def visit(v):
            state[v] = 1
            stack.append(v)
            for w in sorted(edges.get(v, ())):
                if state.get(w) == 1:
                    found.append(stack[stack.index(w):] + [w])
                elif w not in state:
                    visit(w)
            stack.pop()
            state[v] = 2

        for v in sorted(edges):
            if v not in state:
                visit(v)
        return found

    fc = cycles(file_edges)
    for c in fc:
        print("file cycle: " + " -> ".join("::".join(x) for x in c))
    tc = cycles(top_edges)
    for c in tc:
        print("module cycle: " + " -> ".join(c))
    up = []
    for a, bs in sorted(top_edges.items()):
        for b in sorted(bs):
            if a not in LAYER or b not in LAYER:
                up.append(f"{a} -> {b} (a module not in LAYERS)")
            elif LAYER[b] > LAYER[a]:
                up.append(f"{a} (layer {LAYER[a]}) -> {b} (layer {LAYER[b]})")
    for u in up:
        print("upward import: " + u)
    bad = len(fc) + len(tc) + len(up)
    print(f"{len(files)} files, {sum(len(v) for v in file_edges.values())} file imports; "
          f"{len(fc)} file cycles, {len(tc)} module cycles, {len(up)} upward imports")
    print(f"largest file: {largest[1]} ({largest[0]} lines); longest function: {longest[1]} ({longest[0]} lines)")
    sys.exit(1 if bad else 0)


main()
