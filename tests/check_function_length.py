#!/usr/bin/env python3
"""Checks that no function of the C++ sources is longer than MAX_LINES lines.

Functions are found by Universal Ctags (Debian universal-ctags; tools/setup installs it), from
the line of their name to their closing brace. The SIMD lane code (reference/simd/) is left out:
its per-target kernels follow Highway's structure, one long body per lane program.
Usage: check_function_length.py [REPO] | --self-test; exit 1 naming each long function.
"""
import pathlib
import shutil
import subprocess
import sys
import tempfile

MAX_LINES = 120
FOLDERS = ["reference", "gpu", "tools", "tests"]
LEFT_OUT = ["reference/simd/"]


def long_functions(root):
    ctags = shutil.which("ctags")
    if not ctags:
        sys.exit("ctags not found: install universal-ctags (tools/setup does)")
    out = subprocess.run(
        [ctags, "-x", "--_xformat=%{line} %{end} %N %F", "--languages=C++", "--kinds-C++=f",
         "--fields=+ne", "-R"] + [f for f in FOLDERS if (root / f).is_dir()],
        cwd=root, capture_output=True, text=True, check=True).stdout
    found = []
    for row in out.splitlines():
        parts = row.split()
        if len(parts) < 4 or not parts[1].isdigit():
            continue
        begin, end, name, path = int(parts[0]), int(parts[1]), parts[2], parts[3]
        if any(path.startswith(p) for p in LEFT_OUT):
            continue
        if end - begin + 1 > MAX_LINES:
            found.append(f"{path}:{begin}: {name} is {end - begin + 1} lines (at most {MAX_LINES})")
    return sorted(found)


def self_test():
    """Fails unless a planted long function is caught and a short one beside it is not."""
    with tempfile.TemporaryDirectory() as tmp:
        copy = pathlib.Path(tmp)
        (copy / "reference").mkdir()
        body = "\n".join(f"  x += {i};" for i in range(MAX_LINES))
        (copy / "reference" / "planted.cpp").write_text(
            f"int plantedLongFunction(int x) {{\n{body}\n  return x;\n}}\n"
            "int shortFunction(int x) {\n  return x;\n}\n")
        found = long_functions(copy)
        if len(found) != 1 or "plantedLongFunction" not in found[0]:
            return f"the planted long function was not the one caught: {found}"
    return None


def main():
    if sys.argv[1:] == ["--self-test"]:
        failure = self_test()
        print(f"function length self-test: {failure or 'planted long function caught'}")
        return 1 if failure else 0
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).parent.parent)
    found = long_functions(root.resolve())
    for f in found:
        print(f)
    print(f"function length: {len(found)} function(s) over {MAX_LINES} lines")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
