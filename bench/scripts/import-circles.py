#!/usr/bin/env python3
"""Lists import circles between the top-level modules of a crate: pairs and triples of modules
that reach each other through `crate::` paths (comment lines left out).

    bench/scripts/import-circles.py src
    bench/scripts/import-circles.py render/src

Prints nothing when there are none; exits 1 when there are some."""
import glob
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else "src"
edges = {}
for f in glob.glob(root + "/**/*.rs", recursive=True):
    top = os.path.relpath(f, root).split("/")[0].removesuffix(".rs")
    if top in ("main", "lib"):
        continue
    code = "\n".join(l for l in open(f).read().split("\n") if not l.strip().startswith("//"))
    for m in re.finditer(r"\bcrate::([a-z_0-9]+)", code):
        if m.group(1) != top:
            edges.setdefault(top, set()).add(m.group(1))
found = set()
for a in edges:
    for b in edges[a]:
        if a in edges.get(b, ()):
            found.add(" <-> ".join(sorted([a, b])))
        for c in edges.get(b, ()):
            if c not in (a, b) and a in edges.get(c, ()):
                found.add(" -> ".join(sorted([a, b, c])) + " (a circle of three)")
for line in sorted(found):
    print(line)
sys.exit(1 if found else 0)
