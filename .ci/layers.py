#!/usr/bin/env python3
"""The layout shows the architecture, and ARCHITECTURE.md says it truly.

Reads `cargo metadata` (the workspace's own packages, their normal dependencies,
optional ones included) and checks:

1. every library crate lives at `crates/<layer>/<name>/`, its package `pia-<name>`,
   and `<layer>` is one of LAYERS;
2. a crate depends only on crates of its own layer or of a layer before it (LAYERS is
   the data flow's order: the wire, the I/O-free core, the simulated lab, learning,
   serving, the studies, the tools; the `pia` binary sits on top);
3. the dependency diagram in ARCHITECTURE.md (the mermaid block between the
   `crate-graph` markers) holds exactly the graph's transitive reduction: each edge
   `a --> b` means a depends on b, and no edge is implied by two others. A crate added,
   a dependency added or removed, fails here until the diagram is redrawn
   (`python3 .ci/layers.py --print` prints the edges it expects).

Prints what is wrong and exits 1."""
import json
import pathlib
import re
import subprocess
import sys

LAYERS = ["wire", "core", "lab", "learn", "serve", "study", "tools"]
ROOT = "pia"

meta = json.loads(subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
                                 capture_output=True, text=True, check=True).stdout)
root = pathlib.Path(meta["workspace_root"])
members = {p["name"]: p for p in meta["packages"]}
errors = []
layer = {}
for name, p in members.items():
    rel = pathlib.Path(p["manifest_path"]).parent.relative_to(root)
    if name == ROOT:
        continue
    parts = rel.parts
    if len(parts) != 3 or parts[0] != "crates" or parts[1] not in LAYERS or name != "pia-" + parts[2]:
        errors.append(f"{name} is at {rel}: a crate lives at crates/<layer>/<name>/ as pia-<name>, <layer> one of {LAYERS}")
        continue
    layer[name] = LAYERS.index(parts[1])
layer[ROOT] = len(LAYERS)

deps = {n: sorted({d["name"] for d in p["dependencies"] if d["kind"] is None and d["name"] in members})
        for n, p in members.items()}
for a, bs in deps.items():
    for b in bs:
        if a in layer and b in layer and layer[b] > layer[a]:
            errors.append(f"{a} ({LAYERS[layer[a]]}) depends on {b} ({LAYERS[layer[b]]}), a later layer")


def reach(a, seen=None):
    seen = set() if seen is None else seen
    for b in deps[a]:
        if b not in seen:
            seen.add(b)
            reach(b, seen)
    return seen


want = {(a, b) for a in deps for b in deps[a]
        if not any(b in reach(c) for c in deps[a] if c != b)}
if "--print" in sys.argv:
    for a, b in sorted(want):
        print(f"    {a} --> {b}")
    sys.exit(0)

text = (root / "ARCHITECTURE.md").read_text()
block = re.search(r"<!-- crate-graph -->\s*```mermaid\n(.*?)```\s*<!-- /crate-graph -->", text, re.S)
if not block:
    errors.append("ARCHITECTURE.md has no crate-graph block (a mermaid graph between <!-- crate-graph --> markers)")
else:
    drawn = set(re.findall(r"^\s*([\w-]+)\s*-->\s*([\w-]+)\s*$", block.group(1), re.M))
    for a, b in sorted(want - drawn):
        errors.append(f"ARCHITECTURE.md's crate graph lacks {a} --> {b}")
    for a, b in sorted(drawn - want):
        why = "implied by others" if b in reach(a) else "not a dependency"
        errors.append(f"ARCHITECTURE.md's crate graph draws {a} --> {b} ({why})")
    # Each crate sits in the subgraph of its layer (`subgraph <layer>` ... `end`, one crate a line).
    placed, current = {}, None
    for line in block.group(1).split("\n"):
        words = line.split()
        if words[:1] == ["subgraph"]:
            current = words[1] if len(words) > 1 else None
        elif words == ["end"]:
            current = None
        elif len(words) == 1 and current is not None:
            if words[0] in placed:
                errors.append(f"ARCHITECTURE.md's crate graph places {words[0]} twice")
            placed[words[0]] = current
    for name, k in layer.items():
        if name != ROOT and placed.get(name) != LAYERS[k]:
            errors.append(f"ARCHITECTURE.md's crate graph places {name} in {placed.get(name)}, not in its layer {LAYERS[k]}")
for e in errors:
    print(e, file=sys.stderr)
sys.exit(1 if errors else 0)
