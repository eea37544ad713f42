#!/usr/bin/env python3
"""Tests of the source checks themselves (ctest check_scripts): each on a
small made-up tree with one violation, which it must report, and the same
tree without it, which it must pass.

usage: check_scripts_test.py TESTS_DIR
"""

import os
import subprocess
import sys
import tempfile
import unittest

TESTS = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(__file__)


def write(root, rel, text):
    path = os.path.join(root, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def run(script, root):
    p = subprocess.run([sys.executable, os.path.join(TESTS, script), root],
                       capture_output=True, text=True)
    return p.returncode, p.stdout


class LayeringTest(unittest.TestCase):
    def tree(self, root):
        write(root, "include/ortholab/registry.h", "#pragma once\n")
        write(root, "include/ortholab/plant.h", "#pragma once\n")
        write(root, "src/experiment/a.cc", "#include <ortholab/registry.h>\n")
        write(root, "src/metrics/b.cc", "#include <ortholab/plant.h>\n")

    def test_a_public_header_counts_as_its_layer(self):
        with tempfile.TemporaryDirectory() as root:
            self.tree(root)
            # metrics depends on core only: plant.h (plant) is out of reach.
            code, out = run("check_layering.py", root)
            self.assertEqual(code, 1, out)
            self.assertIn("src/metrics/b.cc:1", out)
            self.assertIn("may not depend on plant", out)
            self.assertNotIn("src/experiment/a.cc", out)
            write(root, "src/metrics/b.cc", "#include <ortholab/error.h>\n")
            write(root, "include/ortholab/error.h", "#pragma once\n")
            code, out = run("check_layering.py", root)
            self.assertEqual(code, 0, out)

    def test_registry_h_from_metrics_is_refused(self):
        with tempfile.TemporaryDirectory() as root:
            self.tree(root)
            write(root, "src/metrics/b.cc", "#include <ortholab/registry.h>\n")
            code, out = run("check_layering.py", root)
            self.assertEqual(code, 1, out)
            self.assertIn("may not depend on controllers", out)

    def test_public_headers_include_only_their_layers_closure(self):
        with tempfile.TemporaryDirectory() as root:
            self.tree(root)
            write(root, "src/metrics/b.cc", "\n")
            write(root, "include/ortholab/plant.h",
                  "#include <ortholab/registry.h>\n")
            code, out = run("check_layering.py", root)
            self.assertEqual(code, 1, out)
            self.assertIn("include/ortholab/plant.h:1", out)
            write(root, "include/ortholab/new.h", "#pragma once\n")
            write(root, "include/ortholab/plant.h", "#pragma once\n")
            code, out = run("check_layering.py", root)
            self.assertEqual(code, 1, out)
            self.assertIn("include/ortholab/new.h: no layer", out)


class CommentPathsTest(unittest.TestCase):
    def test_a_cited_file_that_does_not_exist_is_reported(self):
        with tempfile.TemporaryDirectory() as root:
            write(root, "src/core/x.h", "#pragma once\n")
            write(root, "docs/spec.md", "\n")
            write(root, "src/core/y.cc",
                  '// See core/x.h and docs/spec.md (or spec.md).\n'
                  'const char* s = "core/in_a_string.h";\n'
                  '/* a block\n   naming DESIGN.md */\n'
                  '// and core/gone.h.\n')
            code, out = run("check_comment_paths.py", root)
            self.assertEqual(code, 1, out)
            self.assertIn("src/core/y.cc:4: DESIGN.md", out)
            self.assertIn("src/core/y.cc:5: core/gone.h", out)
            self.assertNotIn("x.h", out)
            self.assertNotIn("spec.md", out)
            self.assertNotIn("in_a_string", out)
            write(root, "src/core/y.cc", "// See core/x.h.\n")
            code, out = run("check_comment_paths.py", root)
            self.assertEqual(code, 0, out)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
