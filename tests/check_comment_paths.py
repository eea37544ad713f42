#!/usr/bin/env python3
"""Finds file paths cited in comments of src/ and include/ that do not exist.

usage: check_comment_paths.py SOURCE_ROOT

A comment that names a file ("core/error.h", "docs/spec.md",
"scripts/plot", "DESIGN.md") sends a reader there; a moved or deleted file
leaves it pointing nowhere. A cited path is looked up from the source root,
src/, include/, docs/, tests/ and the citing file's folder; a bare file name
(no folder) of a document (.md) from the root and docs/, of a source file
anywhere under src/, include/ or tests/. Exits 1 and lists every stale
citation (file:line: path).
"""

import os
import re
import sys

# The project's own kinds of file. Data and output names (result.json,
# summary.csv, MODEL.xml) are mostly placeholders or run outputs: not checked.
EXTENSIONS = ("h", "cc", "md", "py", "cmake", "sh")
# A path: folders and a file name with a known extension, or a file under
# scripts/ (no extension). Not part of a URL or of a longer word.
PATH = re.compile(
    r"(?<![\w/.:-])((?:[\w.-]+/)*[\w-]+(?:\.[\w-]+)*\.(?:%s))(?![\w/])"
    r"|(?<![\w/.:-])(scripts/[\w-]+)(?![\w/.])" % "|".join(EXTENSIONS))
LINE_COMMENT = re.compile(r"//(.*)$")
# Outside sources: not the project's files.
IGNORED = {"mujoco.h", "optimization.h", "dlfcn.h", "zlib.h", "osmesa.h"}


def comments(path):
    """(line number, comment text) of every // and /* */ comment."""
    in_block = False
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            text = ""
            rest = line
            while rest:
                if in_block:
                    end = rest.find("*/")
                    text += rest if end < 0 else rest[:end]
                    if end < 0:
                        rest = ""
                    else:
                        rest, in_block = rest[end + 2:], False
                    continue
                # Skip string literals so "a/b.h" in code is not a comment.
                m = re.search(r'"(?:[^"\\]|\\.)*"|//|/\*', rest)
                if not m:
                    break
                if m.group(0) == "//":
                    text += rest[m.end():]
                    break
                if m.group(0) == "/*":
                    rest, in_block = rest[m.end():], True
                    continue
                rest = rest[m.end():]
            if text:
                yield n, text


def index_names(root):
    names = set()
    for top in ("src", "include", "tests", "docs", "scripts", "cmake",
                "analysis", "experiments", "examples"):
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            names.update(files)
    names.update(os.listdir(root))
    return names


def exists(root, citing_dir, cited, names):
    if "/" not in cited:
        return cited in names
    for base in (root, os.path.join(root, "src"), os.path.join(root, "include"),
                 os.path.join(root, "docs"), os.path.join(root, "tests"),
                 citing_dir):
        if os.path.exists(os.path.join(base, cited)):
            return True
    return False


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    root = sys.argv[1]
    names = index_names(root)
    errors = []
    for top in ("src", "include"):
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            for name in sorted(files):
                if not name.endswith((".cc", ".h")):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, root)
                for n, text in comments(path):
                    for m in PATH.finditer(text):
                        cited = (m.group(1) or m.group(2)).rstrip(".")
                        if os.path.basename(cited) in IGNORED:
                            continue
                        if not exists(root, dirpath, cited, names):
                            errors.append(f"{rel}:{n}: {cited}")
    summary = f"{len(errors)} stale citation(s)" if errors else "ok"
    print("\n".join(errors + [f"comment paths: {summary}"]))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
