#!/usr/bin/env python3
"""Fail when two source files of a crate import each other, directly or through others.

A file's imports are the `crate::`, `super::`, `self::` paths it names and the child modules it
uses (`child::item`); re-exports (`pub use child::{..}`) are not uses. Run by scripts/test.
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
CRATES = ["src", "crates/vision/src", "crates/sim/src", "crates/planner/src", "crates/ros/src",
          "crates/cli/src", "py/src"]


def modules(root):
    files = {}
    for p in root.rglob("*.rs"):
        parts = list(p.relative_to(root).with_suffix("").parts)
        if parts[-1] in ("mod", "lib", "main"):
            parts = parts[:-1]
        files["::".join(parts)] = p.read_text()
    return files


def resolve(files, mod, segs):
    cur = mod.split("::") if mod else []
    if segs[0] == "crate":
        base, segs = [], segs[1:]
    elif segs[0] == "super":
        base, segs = cur[:-1], segs[1:]
        while segs and segs[0] == "super":
            base, segs = base[:-1], segs[1:]
    elif segs[0] == "self":
        base, segs = cur, segs[1:]
    else:
        base = cur
    for k in range(len(segs), -1, -1):
        cand = "::".join(base + segs[:k])
        if cand in files:
            return cand
    return None


def edges_of(files):
    edges = {m: set() for m in files}
    for m, text in files.items():
        t = re.sub(r"//[^\n]*", "", text)
        t = re.sub(r"#\[cfg\(test\)\]\s*mod tests \{.*", "", t, flags=re.S)
        children = set(re.findall(r"^\s*(?:pub(?:\([a-z]+\))? )?mod (\w+);", t, re.M))
        for path in re.findall(r"\b((?:crate|super|self|\w+)(?:::\w+)+)", t):
            segs = path.split("::")
            if segs[0] in ("crate", "super", "self") or segs[0] in children:
                r = resolve(files, m, segs)
                if r is not None and r != m:
                    edges[m].add(r)
        for kind, items in re.findall(r"use (crate|super|self)::\{([^}]*)\}", t):
            for item in items.split(","):
                item = item.strip().split("::")[0]
                if item and item != "self":
                    r = resolve(files, m, [kind, item])
                    if r is not None and r != m:
                        edges[m].add(r)
    return edges


def cycles(edges):
    sys.setrecursionlimit(10000)
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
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
                out.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def main():
    found = []
    for c in CRATES:
        for comp in cycles(edges_of(modules(ROOT / c))):
            found.append(f"{c}: " + " <-> ".join(m or "(crate root)" for m in comp))
    for f in found:
        print(f"import cycle: {f}", file=sys.stderr)
    sys.exit(1 if found else 0)


if __name__ == "__main__":
    main()
