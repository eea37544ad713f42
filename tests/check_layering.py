#!/usr/bin/env python3
"""Checks the include graph of src/ against the layering of the build.

usage: check_layering.py SOURCE_ROOT

A file under src/X may include headers of X and of the folders X depends
on (directly or through them), and only the third-party headers its target
links. Each public header (include/ortholab/) belongs to the layer that
implements it (PUBLIC_LAYER): a file may include it when it may depend on
that layer, and a public header includes only public headers of its own
layer's dependencies, <mujoco/mujoco.h>, <nlohmann/json.hpp> and standard
headers. The link
probes (cmake/link_probes.cmake) check the same graph at link time; this
test keeps a new include from quietly adding an edge. Exits 1 and lists
every offending line.
"""

import os
import re
import sys

# Direct dependencies of each folder of src/, as in CMakeLists.txt.
DEPENDS = {
    "core": [],
    "plant": ["core"],
    "qp": ["core"],
    "model": ["core", "plant"],
    "controllers": ["core", "model", "qp"],
    # The Python controller module libortholab_python.so (dlopened).
    "pyplugin": ["controllers"],
    "metrics": ["core"],
    "experiment": ["core", "plant", "controllers", "metrics"],
    "report": ["experiment"],
    "papers": ["report"],
    "sweep": ["report"],
    "render": ["experiment"],
    "app": ["render", "sweep", "papers"],
    # The Python package's compiled module: app-level, without CLI11.
    "python": ["render", "sweep", "papers"],
}

# The layer that implements each public header (include/ortholab/X.h).
PUBLIC_LAYER = {
    "error.h": "core",
    "json_reader.h": "core",
    "config.h": "core",
    "version.h": "core",
    "export.h": "core",
    "plant.h": "plant",
    "binding.h": "model",
    "controller.h": "controllers",
    "registry.h": "controllers",
    "plugin.h": "controllers",
    "ortholab.h": "controllers",  # all of the above
}

ALGLIB_HEADERS = {
    "alglibinternal.h", "alglibmisc.h", "ap.h", "dataanalysis.h",
    "diffequations.h", "fasttransforms.h", "integration.h",
    "interpolation.h", "linalg.h", "optimization.h", "solvers.h",
    "specialfunctions.h", "statistics.h", "stdafx.h",
}

# Third-party headers (by prefix) and the folders that may include them; a
# folder may also include them when it depends on one of those folders and
# the header is part of that folder's interface (mujoco, Eigen).
EXCLUSIVE = [
    ("nlopt", {"sweep"}),
    ("GL/", {"render"}),
    ("EGL/", {"render"}),
    ("zlib.h", {"render", "report"}),
    ("CLI/", {"app"}),
    ("dlfcn.h", {"controllers", "render", "qp", "pyplugin"}),
    ("pybind11/", {"pyplugin", "python"}),
    ("Python.h", {"pyplugin"}),
    ("tinyxml2.h", {"report"}),
    ("sqlite3.h", {"report"}),
]
# Headers exposed by a layer's own headers: allowed from that layer up.
INTERFACE = [
    ("mujoco/", {"plant"}),
    ("Eigen/", {"qp", "model"}),
    ("unsupported/Eigen/", {"qp", "model"}),
]
GENERATED = {"ortholab_version.h": {"report", "app"}}

PUBLIC_ALLOWED = re.compile(
    r"^(ortholab/[a-z_]+\.h|mujoco/mujoco\.h|nlohmann/json\.hpp|[a-z_]+)$")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def closure(folder):
    seen = set()
    todo = [folder]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo.extend(DEPENDS[f])
    return seen


def folder_of(rel):
    """The layer a path under src/ belongs to ("controllers/x.cc")."""
    parts = rel.split("/")
    if len(parts) >= 3 and "/".join(parts[:2]) in DEPENDS:
        return "/".join(parts[:2])
    return parts[0] if len(parts) >= 2 else None


def check_src(root, errors):
    src = os.path.join(root, "src")
    for dirpath, _, files in os.walk(src):
        for name in sorted(files):
            if not name.endswith((".cc", ".h")):
                continue
            path = os.path.join(dirpath, name)
            rel = os.path.relpath(path, src)
            folder = folder_of(rel)
            if folder not in DEPENDS:
                errors.append(f"src/{rel}: folder not in the layering table "
                              "(tests/check_layering.py, CMakeLists.txt)")
                continue
            allowed = closure(folder)
            with open(path, encoding="utf-8") as f:
                for n, line in enumerate(f, 1):
                    m = INCLUDE.match(line)
                    if not m:
                        continue
                    why = check_include(rel, folder, allowed, m.group(1),
                                        m.group(2))
                    if why:
                        errors.append(f"src/{rel}:{n}: {line.strip()}: {why}")


def check_include(rel, folder, allowed, kind, header):
    if kind == '"':
        if header in GENERATED:
            ok = GENERATED[header]
            return None if folder in ok else f"only {sorted(ok)} may include it"
        target = folder_of(header)
        if target is None or target not in DEPENDS:
            return "not a path under src/"
        if target not in allowed:
            return f"{folder} may not depend on {target}"
        return None
    if header.startswith("ortholab/"):
        return check_public_include(folder, allowed, header)
    if header in ALGLIB_HEADERS:
        if rel != "qp/alglib_backend.cc":
            return ("ALGLIB is seen only by qp/alglib_backend.cc (the module "
                    "libortholab_alglib.so)")
        return None
    for prefix, ok in EXCLUSIVE:
        if header.startswith(prefix) and folder not in ok:
            return f"only {sorted(ok)} may include it"
    for prefix, lowest in INTERFACE:
        if header.startswith(prefix) and not lowest & allowed:
            return (f"{folder} does not depend on {' or '.join(sorted(lowest))}"
                    ", which exposes it")
    return None


def check_public_include(folder, allowed, header):
    """Why `folder` (its closure `allowed`) may not include <header>."""
    layer = PUBLIC_LAYER.get(header[len("ortholab/"):])
    if layer is None:
        return ("a public header with no layer in PUBLIC_LAYER "
                "(tests/check_layering.py)")
    if layer not in allowed:
        return f"{folder} may not depend on {layer}, which implements it"
    return None


def check_public(root, errors):
    inc = os.path.join(root, "include", "ortholab")
    for name in sorted(os.listdir(inc)):
        if not name.endswith(".h"):
            continue
        where = f"include/ortholab/{name}"
        layer = PUBLIC_LAYER.get(name)
        if layer is None:
            errors.append(f"{where}: no layer in PUBLIC_LAYER "
                          "(tests/check_layering.py)")
            continue
        with open(os.path.join(inc, name), encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                m = INCLUDE.match(line)
                if not m:
                    continue
                if m.group(1) == '"' or not PUBLIC_ALLOWED.match(m.group(2)):
                    errors.append(f"{where}:{n}: "
                                  f"{line.strip()}: a public header includes "
                                  "only <ortholab/...>, <mujoco/mujoco.h>, "
                                  "<nlohmann/json.hpp> and standard headers")
                elif m.group(2).startswith("ortholab/"):
                    why = check_public_include(layer, closure(layer),
                                               m.group(2))
                    if why:
                        errors.append(f"{where}:{n}: {line.strip()}: {why}")


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    root = sys.argv[1]
    errors = []
    check_src(root, errors)
    check_public(root, errors)
    for e in errors:
        print(e)
    if errors:
        print(f"layering: {len(errors)} violation(s)")
        return 1
    print("layering: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
