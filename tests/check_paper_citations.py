#!/usr/bin/env python3
"""Checks that the papers are cited by title, never by a file path.

usage: check_paper_citations.py SOURCE_ROOT [--ortholab BIN] [OUTPUT_FILE...]

A path to a paper's text (the seeds folder of our machines, a file named
like 001_52a619f3206c29e8.txt) or to our own notes on a paper
(docs/paper_b.md) means nothing to a reader of a shipped doc, of a paper
table or verdict, or of a generated report. Checked:

* the shipped docs (*.md outside build folders) name no paper's text file;
* the paper tables (experiments/*/paper_tables.json: source and notes) and
  the verdicts (experiments/*/claims.json: title, claims and reasons) name
  no paper's text and none of our paper notes by path, and each one's
  source or title names its paper's title;
* each OUTPUT_FILE (a report, a `table` or verdict output) likewise, and
  names a paper's title wherever it shows that paper's tables; with
  --ortholab, so does `BIN table experiments/PAPER/` (the paper's tables
  and verdicts, as the report shows them) for each paper.

Exits 1 and lists every violation (file: what).
"""

import json
import os
import re
import subprocess
import sys
import tempfile

# Each paper: its folder under experiments/ and its title.
PAPERS = {
    "paper_a": "Adaptive tracking of orthopedic force for bone external "
               "fixation robot based on impedance control",
    "paper_b": "Model Predictive-Based Compliance Control for Knee "
               "Arthroplasty Surgical Robots",
}
# A paper's text: the seeds folder, the shared folder of our machines, or
# its file name (three digits, 16 hex digits).
PAPER_FILE = re.compile(r"seeds/|/work/shared|\b\d{3}_[0-9a-f]{16}\.txt")
# Our notes on a paper, by path.
NOTES_PATH = re.compile(r"(?<![\w\"])(?:docs/)?paper_[ab](?:_\w+)?\.md")
SKIP_DIRS = {".git", "build", "node_modules"}


def texts(value):
    """Every string inside a JSON value."""
    if isinstance(value, str):
        yield value
    elif isinstance(value, list):
        for v in value:
            yield from texts(v)
    elif isinstance(value, dict):
        for v in value.values():
            yield from texts(v)


def check_text(where, text, problems, notes_too):
    for m in PAPER_FILE.finditer(text):
        problems.append(f"{where}: cites a paper's text by path "
                        f"('{m.group(0)}')")
    if notes_too:
        for m in NOTES_PATH.finditer(text):
            problems.append(f"{where}: cites notes on a paper by path "
                            f"('{m.group(0)}')")


def check_docs(root, problems):
    for folder, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs
                   if d not in SKIP_DIRS and not d.startswith("build")]
        for name in files:
            if not name.endswith(".md"):
                continue
            path = os.path.join(folder, name)
            with open(path, encoding="utf-8") as f:
                for n, line in enumerate(f, 1):
                    check_text(f"{os.path.relpath(path, root)}:{n}", line,
                               problems, notes_too=False)


def check_paper_files(root, problems):
    for paper, title in PAPERS.items():
        for name, key in (("paper_tables.json", "source"),
                          ("claims.json", "title")):
            path = os.path.join(root, "experiments", paper, name)
            if not os.path.isfile(path):
                continue
            rel = os.path.relpath(path, root)
            with open(path, encoding="utf-8") as f:
                doc = json.load(f)
            for text in texts(doc):
                check_text(rel, text, problems, notes_too=True)
            if title not in str(doc.get(key, "")):
                problems.append(f"{rel}: '{key}' does not name the paper's "
                                f"title \"{title}\"")


def check_output(path, problems):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    check_text(path, text, problems, notes_too=True)
    for paper, title in PAPERS.items():
        heading = "Paper " + paper[-1].upper() + ":"
        if heading in text and title not in text:
            problems.append(f"{path}: shows {heading[:-1]} without its "
                            f"title \"{title}\"")


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    root = argv[1]
    outputs = argv[2:]
    problems = []
    check_docs(root, problems)
    check_paper_files(root, problems)
    with tempfile.TemporaryDirectory() as tmp:
        if len(outputs) >= 2 and outputs[0] == "--ortholab":
            binary, outputs = outputs[1], outputs[2:]
            for paper in PAPERS:
                out = os.path.join(tmp, f"{paper}_table.md")
                with open(out, "w", encoding="utf-8") as f:
                    subprocess.run([os.path.abspath(binary), "table",
                                    f"experiments/{paper}/"],
                                   cwd=root, stdout=f, check=True,
                                   timeout=300)
                outputs.append(out)
                with open(out, encoding="utf-8") as f:
                    if PAPERS[paper] not in f.read():
                        problems.append(f"ortholab table experiments/{paper}/"
                                        f": does not name the paper's title")
        for out in outputs:
            check_output(out, problems)
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
