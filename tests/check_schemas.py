"""Validates every shipped file against its JSON Schema (draft 2020-12),
and the result.json / summary.json of a real small run and sweep; checks
that a wrong file is rejected (so the validation can fail).

Usage: check_schemas.py SOURCE_DIR ORTHOLAB_BINARY SCHEMA_DIR
SCHEMA_DIR holds KIND.schema.json as the build writes them
(build/share/ortholab/schemas); ctest `schemas` runs it.
"""
import copy
import json
import pathlib
import subprocess
import sys
import tempfile

import jsonschema


def load_schemas(schema_dir):
    out = {}
    for kind in ["spec", "sweep", "thresholds", "claims", "result", "summary"]:
        schema = json.loads((schema_dir / f"{kind}.schema.json").read_text())
        jsonschema.Draft202012Validator.check_schema(schema)
        out[kind] = jsonschema.Draft202012Validator(schema)
    # Tune files (the robust studies, robust_*.json) have a schema when the
    # build writes one.
    tune = schema_dir / "tune.schema.json"
    if tune.is_file():
        out["tune"] = jsonschema.Draft202012Validator(
            json.loads(tune.read_text()))
    return out


def kind_of(path, doc):
    """The schema a shipped experiments/ file follows, or None (the papers'
    table layouts, paper_tables.json, have no schema)."""
    if path.name == "thresholds.json":
        return "thresholds"
    if path.name == "claims.json":
        return "claims"
    if path.name == "paper_tables.json":
        return None
    if path.name.startswith("robust_"):
        return "tune"
    return "sweep" if "base" in doc else "spec"


def errors(validator, doc):
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message[:300]}"
            for e in validator.iter_errors(doc)]


def validate(validator, paths, label, failures):
    """Validates each file of `paths`; returns how many there were."""
    n = 0
    for path in paths:
        n += 1
        for e in errors(validator, json.loads(path.read_text())):
            failures.append(f"{label}: {e}")
    return n


def run(args, failures):
    """Runs the binary; a failure is a problem."""
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        failures.append(f"{' '.join(args[1:3])} failed: {p.stderr}")


def main():
    source, binary, schema_dir = (pathlib.Path(a) for a in sys.argv[1:4])
    schemas = load_schemas(schema_dir)
    failures = []
    checked = 0
    for path in sorted((source / "experiments").rglob("*.json")):
        doc = json.loads(path.read_text())
        kind = kind_of(path, doc)
        if kind is None or kind not in schemas:
            continue
        checked += 1
        for e in errors(schemas[kind], doc):
            failures.append(f"{path.relative_to(source)} ({kind}): {e}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        spec = str(source / "experiments/spring_1dof_impedance.json")
        run([str(binary), "run", spec, "--set", "duration=0.5", "--out",
             str(tmp / "run")], failures)
        n = validate(schemas["result"], (tmp / "run").rglob("result.json"),
                     "run result.json", failures)
        if n == 0:
            failures.append("the run wrote no result.json")
        checked += n
        run([str(binary), "sweep", spec, "--grid", "controller.kd=400,800",
             "--set", "duration=0.3", "--jobs", "2", "--out",
             str(tmp / "sweep")], failures)
        summaries = list((tmp / "sweep").rglob("summary.json"))
        if not summaries:
            failures.append("the sweep wrote no summary.json")
        checked += validate(schemas["summary"], summaries,
                            "sweep summary.json", failures)
        checked += validate(schemas["result"], (tmp / "sweep").rglob(
            "result.json"), "sweep result.json", failures)
    # The schemas can fail: wrong files are rejected.
    spec = json.loads(
        (source / "experiments/spring_1dof_impedance.json").read_text())
    wrong = {
        "an unknown key": dict(spec, durration=1),
        "a negative duration": dict(spec, duration=-1),
        "an unknown controller type": dict(
            spec, controller=dict(spec["controller"], type="no_such")),
        "a field of another controller type": dict(
            spec, controller=dict(spec["controller"], horizon=5)),
        "a string for a number": dict(
            spec, controller=dict(spec["controller"], kd="stiff")),
    }
    for what, doc in wrong.items():
        if schemas["spec"].is_valid(doc):
            failures.append(f"the spec schema accepted {what}")
    thresholds = json.loads(
        (source / "experiments/thresholds.json").read_text())
    bad = copy.deepcopy(thresholds)
    bad["checks"][0]["statuss"] = "ok"
    if schemas["thresholds"].is_valid(bad):
        failures.append("the thresholds schema accepted an unknown key")
    for f in failures:
        print(f)
    print(f"{checked} files checked, {len(failures)} problems")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
