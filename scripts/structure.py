#!/usr/bin/python3
"""The structure of rftdem drawn from its code: which folder includes which, one arrow per pair
of folders, each folder with its job (the first line of its README). Fails (exit 1) when the
arrows form a cycle or when a folder includes one that DESIGN's order puts above it.

    /usr/bin/python3 scripts/structure.py            prints docs/structure.md
    /usr/bin/python3 scripts/structure.py --check    compares it with docs/structure.md

The order, bottom to top: dem and field (which never include each other), then uq's stats,
study, store, report and run, then calibration, and the command (app) and the Python module
(python) on top.
"""
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Bottom to top; a folder may include only folders of a lower level.
LEVELS = [["dem", "field"], ["uq/stats"], ["uq/study"], ["uq/store"], ["uq/report"], ["uq/run"],
          ["calibration"], ["app", "python"]]
LEVEL = {f: i for i, names in enumerate(LEVELS) for f in names}


def folder_of(path):
    parts = path.split("/")
    return "/".join(parts[:2]) if parts[0] == "uq" and len(parts) > 2 else parts[0]


def edges():
    """{(from, to): [an example 'file -> header']}"""
    out = {}
    for top in ("dem", "field", "uq", "calibration", "app", "python"):
        for dirpath, _, names in os.walk(os.path.join(ROOT, top)):
            for name in sorted(names):
                if not name.endswith((".cpp", ".hpp")):
                    continue
                path = os.path.relpath(os.path.join(dirpath, name), ROOT)
                with open(os.path.join(ROOT, path), encoding="utf-8") as f:
                    text = f.read()
                for inc in re.findall(r'^#include "([^"]+)"', text, re.M):
                    if not os.path.exists(os.path.join(ROOT, inc)):
                        continue
                    a, b = folder_of(path), folder_of(inc)
                    if a != b:
                        out.setdefault((a, b), []).append(f"{path} -> {inc}")
    return out


def job(folder):
    readme = os.path.join(ROOT, folder, "README.md")
    if not os.path.exists(readme):
        return ""
    with open(readme, encoding="utf-8") as f:
        first = f.readline().strip().lstrip("# ")
    return first.split(": ", 1)[1] if ": " in first else first


def cycle(e):
    graph = {}
    for a, b in e:
        graph.setdefault(a, set()).add(b)
    state = {}

    def visit(n, stack):
        state[n] = 1
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack + [n, m]
            if not state.get(m):
                found = visit(m, stack + [n])
                if found:
                    return found
        state[n] = 2
        return None

    for n in sorted(graph):
        if not state.get(n):
            found = visit(n, [])
            if found:
                return found
    return None


def render(e):
    folders = sorted({f for pair in e for f in pair}, key=lambda f: (LEVEL.get(f, 99), f))
    lines = ["# The structure, drawn from the code", "",
             "Made by `/usr/bin/python3 scripts/structure.py` from the `#include` lines of every "
             "C++ file; the test `docs:structure` fails when this page no longer matches the code, "
             "when the arrows form a cycle, or when a folder includes one above it. An arrow "
             "`a --> b`: a includes b.", "",
             "| folder | its job (the first line of its README) |", "|---|---|"]
    for f in folders:
        lines.append(f"| `{f}/` | {job(f) or '-'} |")
    lines += ["", "```mermaid", "flowchart BT"]
    ids = {f: f.replace("/", "_") for f in folders}
    for f in folders:
        lines.append(f'    {ids[f]}["{f}"]')
    for a, b in sorted(e, key=lambda p: (LEVEL.get(p[0], 99), p[0], LEVEL.get(p[1], 99), p[1])):
        lines.append(f"    {ids[a]} --> {ids[b]}")
    lines += ["```", "", "Every arrow, with one include that makes it:", ""]
    for (a, b), where in sorted(e.items(), key=lambda p: (LEVEL.get(p[0][0], 99), p[0])):
        lines.append(f"- `{a}` -> `{b}` ({len(where)} includes; e.g. `{where[0]}`)")
    return "\n".join(lines) + "\n"


def main():
    e = edges()
    problems = []
    c = cycle(e)
    if c:
        problems.append("a cycle: " + " -> ".join(c))
    for (a, b), where in sorted(e.items()):
        if a not in LEVEL or b not in LEVEL:
            problems.append(f"{a} -> {b}: a folder outside the known levels ({where[0]})")
        elif LEVEL[b] >= LEVEL[a]:
            problems.append(f"{a} -> {b}: includes a folder at or above its own level ({where[0]})")
    text = render(e)
    if "--check" in sys.argv:
        with open(os.path.join(ROOT, "docs", "structure.md"), encoding="utf-8") as f:
            if f.read() != text:
                problems.append("docs/structure.md is out of date: run "
                                "/usr/bin/python3 scripts/structure.py > docs/structure.md")
    else:
        sys.stdout.write(text)
    for p in problems:
        print(f"structure: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
