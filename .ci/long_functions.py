#!/usr/bin/env python3
"""Short rooms: a function of more than 100 lines (outside tests, benches and examples)
must say why in its doc comment, with a paragraph starting `Why it is long:`.

A function runs from its `fn` line to the `}` at the same indentation. Prints each
offender and exits 1 if there is one."""
import pathlib
import re
import sys

LIMIT = 100
FN = re.compile(r'^(\s*)(pub(\([a-z]+\))? )?(const )?(async )?(unsafe )?fn (\w+)')
SKIP = ("target", "vendor", "shared", "tests", "benches", "examples", "libfuzzer", "node_modules")

def functions(path):
    lines = path.read_text().split("\n")
    for i, line in enumerate(lines):
        m = FN.match(line)
        if not m or line.rstrip().endswith(";"):
            continue
        end = next((j for j in range(i, len(lines)) if lines[j] == m.group(1) + "}"), None)
        if end is None:
            continue
        k, doc = i - 1, []
        while k >= 0 and lines[k].strip().startswith(("///", "#[")):
            doc.append(lines[k])
            k -= 1
        yield m.group(7), i + 1, end - i + 1, " ".join(doc)

bad = []
for path in sorted(pathlib.Path(".").rglob("*.rs")):
    if any(part in SKIP for part in path.parts) or path.name == "tests.rs" or path.name.endswith("_tests.rs"):
        continue
    for name, line, n, doc in functions(path):
        if n > LIMIT and "Why it is long:" not in doc:
            bad.append(f"{path}:{line}: {name} is {n} lines with no `Why it is long:` in its doc comment")
print("\n".join(bad), file=sys.stderr)
sys.exit(1 if bad else 0)
