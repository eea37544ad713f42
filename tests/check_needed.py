#!/usr/bin/env python3
"""Checks the NEEDED entries (readelf -d) of built binaries.

usage: check_needed.py LIBRARY --absent FILE... --present FILE...

Exits 1 when a file after --absent names LIBRARY (a prefix of the soname,
"libalglib") in a NEEDED entry, or a file after --present does not: the
present side shows the check reads the entries it means. ctest
no_alglib_in_shipped: ALGLIB is in libortholab_alglib.so, loaded on demand,
never in libortholab.so or the executable.
"""

import subprocess
import sys


def needed(path):
    out = subprocess.run(["readelf", "-d", "-W", path], check=True,
                         capture_output=True, text=True).stdout
    names = []
    for line in out.splitlines():
        if "(NEEDED)" in line and "[" in line:
            names.append(line[line.index("[") + 1:line.rindex("]")])
    return names


def main(argv):
    if len(argv) < 3 or "--absent" not in argv:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    lib = argv[1]
    errors = []
    mode = None
    for arg in argv[2:]:
        if arg in ("--absent", "--present"):
            mode = arg
            continue
        hits = [n for n in needed(arg) if n.startswith(lib)]
        if mode == "--absent" and hits:
            errors.append(f"{arg}: NEEDED {', '.join(hits)}")
        if mode == "--present" and not hits:
            errors.append(f"{arg}: no NEEDED {lib}*")
    for e in errors:
        print(e)
    print(f"needed {lib}: {'ok' if not errors else 'FAILED'}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
