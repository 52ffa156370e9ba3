#!/usr/bin/env python3
"""No unused dependency, and no test-only one outside [dev-dependencies].

Reads `cargo metadata` (the workspace's own packages) and, for each dependency of each
package, looks for its crate name (`foo-bar` → `foo_bar`, or its rename) used as a path
(`foo_bar::`, `use foo_bar`, `foo_bar!`, `extern crate foo_bar`) in the sources that
dependency serves:

- a normal dependency: the package's library and binary sources (`src/`, and any other
  target's folder that is not a test, bench or example); a dependency named only in tests
  belongs in [dev-dependencies];
- a dev-dependency: its tests, benches and examples (or `src/` under `#[cfg(test)]`);
- a build dependency: `build.rs`.

A dependency kept for what it turns on rather than for its code (a feature of a crate the
package reaches through another) says so on its line in Cargo.toml with a comment holding
`unused-ok:` and the reason. Prints what is wrong and exits 1. (cargo-machete's method, with
the test-only rule added; it runs on the machine's Python, with no tool to install.)"""
import json
import pathlib
import re
import subprocess
import sys

meta = json.loads(subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
                                 capture_output=True, text=True, check=True).stdout)
errors = []


def sources(dirs):
    text = []
    for d in dirs:
        p = pathlib.Path(d)
        files = [p] if p.is_file() else sorted(p.rglob("*.rs")) if p.is_dir() else []
        for f in files:
            if "target" in f.parts:
                continue
            text.append(f.read_text(encoding="utf-8", errors="replace"))
    return "\n".join(text)


def used(ident, text):
    return re.search(rf"(?<![A-Za-z0-9_:]){re.escape(ident)}(::|!|\s*;|\s+as\b|\s*\{{)", text) is not None \
        or re.search(rf"\buse\s+{re.escape(ident)}\b", text) is not None \
        or re.search(rf"\bextern\s+crate\s+{re.escape(ident)}\b", text) is not None


for p in meta["packages"]:
    root = pathlib.Path(p["manifest_path"]).parent
    manifest = pathlib.Path(p["manifest_path"]).read_text(encoding="utf-8")
    excused = {m.group(1) for m in re.finditer(r"^([A-Za-z0-9_-]+)\s*=.*#.*unused-ok:", manifest, re.M)}
    main_dirs, test_dirs = set(), set()
    for t in p["targets"]:
        src = pathlib.Path(t["src_path"])
        kinds = set(t["kind"])
        if kinds & {"test", "bench", "example"}:
            test_dirs.add(src.parent if src.name == "main.rs" else src)
        elif "custom-build" in kinds:
            continue
        else:
            main_dirs.add(src.parent)
    for d in ["tests", "benches", "examples"]:
        if (root / d).is_dir():
            test_dirs.add(root / d)
    # Sources of the library and binaries only (a workspace root's `crates/` is not its source).
    main_text = sources(sorted(main_dirs))
    test_text = sources(sorted(test_dirs))
    cfg_test_text = "\n".join(chunk for chunk in re.split(r"(?=#\[cfg\(test\)\])", main_text) if chunk.startswith("#[cfg(test)]"))
    build_text = sources([root / "build.rs"])
    for d in p["dependencies"]:
        name = d["rename"] or d["name"]
        if name in excused:
            continue
        ident = name.replace("-", "_")
        kind = d["kind"]
        where = f"{p['name']} ({root.relative_to(pathlib.Path(meta['workspace_root'])) or '.'})"
        if kind is None:
            if not used(ident, main_text):
                if used(ident, test_text):
                    errors.append(f"{where}: `{name}` is used by tests only: move it to [dev-dependencies]")
                else:
                    errors.append(f"{where}: `{name}` is never used (or say why with `# unused-ok: ...` on its line)")
        elif kind == "dev":
            if not (used(ident, test_text) or used(ident, cfg_test_text)):
                errors.append(f"{where}: dev-dependency `{name}` is never used by its tests, benches or examples")
        elif kind == "build":
            if not used(ident, build_text):
                errors.append(f"{where}: build-dependency `{name}` is never used by build.rs")
for e in errors:
    print(e)
sys.exit(1 if errors else 0)
