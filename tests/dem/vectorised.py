#!/usr/bin/env python3
"""The step kernel's loops are vector loops in this build.

Every loop of the bond and contact kernels that carries `#pragma GCC ivdep` is written to be
auto-vectorised, and the engine's speed rests on it: one flag read in the bond law as a
select on a bool once left that whole loop scalar (GCC found no vector type for the bool),
and the bond pass ran 1.45 times slower with results bit for bit the same, so no other test
saw it. This compiles each kernel file again with the build's own command plus
-fopt-info-vec-optimized and fails if GCC does not report every such loop vectorised.

    vectorised.py BUILD_DIR SOURCE_FILE...
"""
import json
import re
import shlex
import subprocess
import sys


PRAGMA = "#pragma GCC ivdep"


def main():
    build, sources = sys.argv[1], sys.argv[2:]
    commands = {e["file"]: e for e in json.load(open(f"{build}/compile_commands.json"))}
    failed = False
    for source in sources:
        entry = commands.get(source)
        if entry is None:
            print(f"vectorised: {source} is not in {build}/compile_commands.json")
            return 1
        lines = open(source).read().splitlines()
        args = shlex.split(entry["command"]) if "command" in entry else entry["arguments"]
        out = args.index("-o")
        args[out + 1] = "/dev/null"
        # Only the pragmas this build compiles: a loop in an #if branch for other processors
        # (the AVX-512 and the AVX2 forms of a pass) is checked on a machine that builds it.
        # The preprocessor's line markers say which of the file's lines reach the compiler.
        pre = subprocess.run(args[:out] + ["-E"] + [a for a in args[out + 2:] if a != "-c"],
                             cwd=entry["directory"], capture_output=True, text=True)
        if pre.returncode != 0:
            print(pre.stderr)
            return 1
        compiled, current, line_no = set(), None, 0
        for text in pre.stdout.splitlines():
            marker = re.match(r'# (\d+) "([^"]*)"', text)
            if marker:
                line_no, current = int(marker.group(1)), marker.group(2)
                continue
            # (a short skipped branch reaches -E as blank lines: only the pragma itself counts)
            if current is not None and current.endswith(source) and text.strip() == PRAGMA:
                compiled.add(line_no)
            line_no += 1
        # the loop follows its pragma (line numbers from 1)
        loops = [i + 2 for i, line in enumerate(lines)
                 if line.strip() == PRAGMA and i + 1 in compiled]
        if not loops:
            print(f"vectorised: {source} has no '#pragma GCC ivdep' loop in this build")
            return 1
        args += ["-fopt-info-vec-optimized"]
        run = subprocess.run(args, cwd=entry["directory"], capture_output=True, text=True)
        if run.returncode != 0:
            print(run.stderr)
            return 1
        name = re.escape(source)
        done = {int(m.group(1)) for m in
                re.finditer(rf"{name}:(\d+):\d+: optimized: loop vectorized", run.stderr)}
        for line in loops:
            ok = line in done
            failed |= not ok
            print(f"{source}:{line}: {'vectorised' if ok else 'NOT vectorised'}: {lines[line - 1].strip()}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
