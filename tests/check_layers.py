#!/usr/bin/env python3
"""Checks that include lines run one way: a source file includes only headers of its own target
or of a lower layer (cmake/layers.cmake; the build writes the table to <build>/layers.txt).

Usage: check_layers.py SOURCE_ROOT LAYERS_TXT
       check_layers.py --self-test LAYERS_TXT   (the check finds an upward include in a made tree)
Prints one line per upward include and exits 1 if there is any."""
import os
import re
import sys

SOURCE_DIRS = ["core", "envs", "datasets", "algos", "datagen", "reports", "suite"]
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def check(root, table):
    entries = []  # (prefix, layer, target)
    with open(table) as f:
        for line in f:
            parts = line.split()
            if len(parts) == 3:
                entries.append((parts[2], int(parts[0]), parts[1]))
    entries.sort(key=lambda e: -len(e[0]))

    def owner(path):
        for prefix, layer, target in entries:
            if path.startswith(prefix):
                return layer, target if target != "-" else prefix
        return None

    problems = []
    files = 0
    for top in SOURCE_DIRS:
        for dirpath, _, names in os.walk(os.path.join(root, top)):
            for name in sorted(names):
                if not name.endswith((".cc", ".h")):
                    continue
                path = os.path.relpath(os.path.join(dirpath, name), root)
                me = owner(path)
                if me is None:
                    problems.append(f"{path}: in no layer (add it to cmake/layers.cmake)")
                    continue
                files += 1
                with open(os.path.join(root, path), errors="replace") as f:
                    for number, text in enumerate(f, 1):
                        m = INCLUDE.match(text)
                        if not m or not os.path.exists(os.path.join(root, m.group(1))):
                            continue  # system headers and generated ones
                        other = owner(m.group(1))
                        if other is None or other[1] == me[1]:
                            continue
                        if other[0] >= me[0]:
                            problems.append(
                                f"{path}:{number}: {me[1]} (layer {me[0]}) includes "
                                f"{m.group(1)} of {other[1]} (layer {other[0]})")
    return files, problems


def self_test(table):
    import tempfile
    with tempfile.TemporaryDirectory() as root:
        def write(path, text):
            os.makedirs(os.path.dirname(os.path.join(root, path)), exist_ok=True)
            with open(os.path.join(root, path), "w") as f:
                f.write(text)
        write("core/low.h", "#pragma once\n")
        write("envs/env.h", '#pragma once\n#include "core/low.h"\n')
        _, clean = check(root, table)
        write("core/bad.h", '#pragma once\n#include "envs/env.h"\n')
        _, upward = check(root, table)
    ok = not clean and len(upward) == 1 and upward[0].startswith("core/bad.h:2:")
    print("self-test:", "ok" if ok else f"FAILED (clean tree: {clean}, upward: {upward})")
    return 0 if ok else 1


def main():
    if sys.argv[1] == "--self-test":
        return self_test(sys.argv[2])
    files, problems = check(sys.argv[1], sys.argv[2])
    for p in problems:
        print(p)
    print(f"{files} files, {len(problems)} upward includes")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
