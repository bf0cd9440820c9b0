#!/usr/bin/env python3
"""Checks that reference/'s includes run down its floors, never back up.

The floors are the folder list VOLSHADOW_REFERENCE_FOLDERS in reference/CMakeLists.txt, bottom
first. Every quoted include in reference/ must be written from the folder root
("techniques/shadow_map.h"), name a file that exists, and lie in the includer's folder or a
folder before it; no folder holds more than MAX_FILES sources (a reader finds a file by its
folder's name). Usage: check_include_floors.py [REPO] | --self-test; exit 1 with each problem.
"""
import pathlib
import re
import shutil
import sys
import tempfile

MAX_FILES = 15


def floors(root):
    text = (root / "reference" / "CMakeLists.txt").read_text()
    m = re.search(r"set\(VOLSHADOW_REFERENCE_FOLDERS([^)]*)\)", text)
    if not m:
        sys.exit("reference/CMakeLists.txt: no VOLSHADOW_REFERENCE_FOLDERS list")
    return m.group(1).split()


def check(root):
    order = floors(root)
    rank = {folder: i for i, folder in enumerate(order)}
    reference = root / "reference"
    problems = []
    for path in sorted(reference.rglob("*")):
        if path.suffix not in (".h", ".cpp"):
            continue
        rel = path.relative_to(reference)
        if len(rel.parts) != 2 or rel.parts[0] not in rank:
            problems.append(f"{path.relative_to(root)}: not in a folder of the floor list")
            continue
        own = rank[rel.parts[0]]
        for n, line in enumerate(path.read_text().splitlines(), 1):
            m = re.match(r'\s*#\s*(include|define HWY_TARGET_INCLUDE)\s+"([^"]+)"', line)
            if not m:
                continue
            target = m.group(2)
            where = f"{path.relative_to(root)}:{n}: {target}"
            parts = target.split("/")
            if len(parts) != 2 or parts[0] not in rank:
                problems.append(f"{where}: not written from reference/ (folder/file)")
            elif not (reference / target).is_file():
                problems.append(f"{where}: no such file")
            elif rank[parts[0]] > own:
                problems.append(f"{where}: runs back up from {rel.parts[0]}/ to {parts[0]}/")
    for folder in order:
        sources = [p for p in (reference / folder).glob("*") if p.suffix in (".h", ".cpp")]
        if len(sources) > MAX_FILES:
            problems.append(f"reference/{folder}/: {len(sources)} sources, over {MAX_FILES}")
    return problems


def self_test(root):
    """The check catches a planted back-up include and a bare one in a copy of the tree."""
    with tempfile.TemporaryDirectory() as tmp:
        copy = pathlib.Path(tmp)
        shutil.copytree(root / "reference", copy / "reference")
        planted = copy / "reference" / "kernels" / "common.h"
        planted.write_text('#include "frame/renderer.h"\n' + planted.read_text())
        found = check(copy)
        if not any("runs back up from kernels/ to frame/" in p for p in found):
            return "a kernels/ header including frame/renderer.h was not caught"
        planted.write_text('#include "renderer.h"\n' + planted.read_text())
        if not any("not written from reference/" in p for p in check(copy)):
            return "a bare include was not caught"
    return None


def main():
    if sys.argv[1:] == ["--self-test"]:
        failure = self_test(pathlib.Path(__file__).resolve().parent.parent)
        print(f"include floors self-test: {failure or 'planted faults caught'}")
        return 1 if failure else 0
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).parent.parent)
    problems = check(root.resolve())
    for p in problems:
        print(p)
    print(f"include floors: {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
