#!/usr/bin/env bash
# Every figure the README and docs/ quote, and the command that makes it.
#   docs/figures/regenerate.sh            list them: name, files, command (index.json and
#                                         every self-describing figure file)
#   docs/figures/regenerate.sh NAME...    rerun those whose command is one runnable line
#                                         (pia on PATH, or PIA=target/release/pia), from the
#                                         repository's root; the rest say what to do.
# Long campaigns (training, cross-validation, fleets, fuzzing) take minutes to hours on
# this 2-core machine: they are never part of CI (docs/ci.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
PIA=${PIA:-pia}
python3 - "$PIA" "$@" <<'PY'
import glob, json, shlex, subprocess, sys
pia, names = sys.argv[1], sys.argv[2:]
index = json.load(open("docs/figures/index.json"))["figures"]
rows = [(f["name"], f["files"], f["command"]) for f in index]
for path in sorted(glob.glob("docs/figures/**/*.json", recursive=True)):
    try:
        d = json.load(open(path))
    except ValueError:
        continue
    if isinstance(d, dict) and isinstance(d.get("command"), str) and path != "docs/figures/index.json":
        rows.append((path.removeprefix("docs/figures/").removesuffix(".json"), [path], d["command"]))
if not names:
    for name, files, cmd in rows:
        print(f"{name}\n  files:   {', '.join(files)}\n  command: {cmd}")
    sys.exit(0)
by_name = {r[0]: r for r in rows}
status = 0
for n in names:
    if n not in by_name:
        print(f"{n}: no such figure (run without arguments for the list)", file=sys.stderr); status = 1; continue
    cmd = by_name[n][2]
    runnable = cmd.startswith(("pia ", "cargo ", "docs/figures/")) and " (" not in cmd and ";" not in cmd
    if not runnable:
        print(f"{n}: by hand, as the index says: {cmd}"); continue
    line = cmd.replace("pia ", pia + " ", 1) if cmd.startswith("pia ") else cmd
    print(f"== {n}: {line}", flush=True)
    status |= subprocess.call(line, shell=True)
sys.exit(status)
PY
