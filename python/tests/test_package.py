"""The ortholab Python package against the CLI (docs/python.md): the same
inputs give the same files and values, the same errors.

Run: PYTHONPATH=build/python /usr/bin/python3 -m pytest python/tests
(ctest `python_package`). ORTHOLAB_BIN names the CLI to compare with."""

import json
import os
import subprocess
import sys
import threading

import pandas as pd
import pytest

import ortholab

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
EXP = os.path.join(ROOT, "experiments", "spring_1dof_impedance.json")
SHORT = {"duration": 0.5}


def cli_binary():
    b = os.environ.get("ORTHOLAB_BIN")
    if b:
        return b
    pkg = os.path.dirname(os.path.abspath(ortholab.__file__))
    return os.path.join(pkg, "..", "..", "ortholab")


def cli(*args, check=True):
    p = subprocess.run([cli_binary(), *map(str, args)], capture_output=True,
                       text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"ortholab {args}: {p.returncode}\n{p.stderr}")
    return p


def read_json(path):
    with open(path) as f:
        return json.load(f)


def test_data_dir_is_the_checkout_from_the_build_tree():
    assert os.path.samefile(ortholab.data_dir(), ROOT)


def test_run_equals_cli(tmp_path):
    r = ortholab.run(EXP, set=SHORT, out=tmp_path / "py")
    cli("run", EXP, "--set", "duration=0.5", "--trace", "--out",
        tmp_path / "cli", "--quiet")
    cli_dir = tmp_path / "cli" / "spring_1dof_impedance"
    on_disk = read_json(cli_dir / "result.json")
    assert r.status == "ok" and r.ok
    assert r.path == str(tmp_path / "py" / "spring_1dof_impedance")
    assert r.metrics == on_disk["metrics"]
    assert r.spec == on_disk["spec"]
    # The same identity but for the commit each binary was last built at
    # (the CLI is not relinked when only the module is rebuilt).
    mine, theirs = dict(r.identity), dict(on_disk["identity"])
    mine["ortholab"] = {k: v for k, v in mine["ortholab"].items()
                        if k != "git_commit"}
    theirs["ortholab"] = {k: v for k, v in theirs["ortholab"].items()
                          if k != "git_commit"}
    assert mine == theirs
    assert read_json(os.path.join(r.path, "result.json"))["metrics"] == \
        on_disk["metrics"]
    # The trace: byte-identical files, and the DataFrame holds the file's
    # values exactly.
    with open(os.path.join(r.path, "trace.csv"), "rb") as a, \
            open(cli_dir / "trace.csv", "rb") as b:
        assert a.read() == b.read()
    expected = pd.read_csv(cli_dir / "trace.csv", float_precision="round_trip")
    pd.testing.assert_frame_equal(r.trace, expected)
    assert list(r.trace.columns)[0] == "t"


def test_run_without_trace(tmp_path):
    r = ortholab.run(EXP, set=SHORT, trace=False, out=tmp_path)
    assert r.trace is None
    assert not os.path.exists(os.path.join(r.path, "trace.csv"))


def test_dict_and_json_text_specs_resolve_from_base_dir(tmp_path):
    doc = read_json(EXP)  # "model": "mjcf/spring_1dof.xml", relative
    doc["duration"] = 0.5
    a = ortholab.run(doc, trace=False, out=tmp_path / "a", base_dir=ROOT)
    b = ortholab.run(json.dumps(doc), trace=False, out=tmp_path / "b",
                     base_dir=ROOT)
    c = ortholab.run(EXP, set=SHORT, trace=False, out=tmp_path / "c")
    assert a.metrics == c.metrics == b.metrics
    assert ortholab.resolve(doc, base_dir=ROOT) == c.spec


def test_input_error_carries_the_clis_file_path_and_message(tmp_path):
    with pytest.raises(ortholab.InputError) as e:
        ortholab.run(EXP, set={"controller.kd": "soft"}, out=tmp_path)
    p = cli("run", EXP, "--set", "controller.kd=soft", "--out", tmp_path,
            check=False)
    assert p.returncode == 2
    assert p.stderr.strip() == f"error: {e.value}"
    assert isinstance(e.value, ValueError)
    assert e.value.file.endswith("spring_1dof_impedance.json") or \
        e.value.file.startswith("--set")
    assert e.value.path == "controller.kd"
    assert e.value.message
    # A dict spec's errors name the inline spec, with the JSON path.
    doc = read_json(EXP)
    doc["duration"] = -1
    with pytest.raises(ortholab.InputError) as e:
        ortholab.run(doc, out=tmp_path, base_dir=ROOT)
    assert e.value.path == "duration"
    assert e.value.file == os.path.join(ROOT, "<spec>")


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(ortholab.InputError) as e:
        ortholab.run(tmp_path / "nope.json", out=tmp_path)
    assert "nope.json" in str(e.value)


def test_run_error_for_a_run_that_is_not_ok(tmp_path):
    # A wall-clock limit far below the run's: its worker is ended (exit 3 in
    # the CLI).
    with pytest.raises(ortholab.RunError) as e:
        ortholab.run(EXP, set={"duration": 50.0}, trace=False, out=tmp_path,
                     run_timeout_s=0.05)
    assert e.value.status == "timeout"
    assert e.value.result.status == "timeout"
    r = ortholab.run(EXP, set={"duration": 50.0}, trace=False, out=tmp_path,
                     run_timeout_s=0.05, check=False)
    assert r.status == "timeout" and not r.ok


def test_sweep_two_jobs_equals_cli(tmp_path):
    seen = []
    s = ortholab.sweep(EXP, grid={"controller.kd": [400, 800, 1600]},
                       set=SHORT, jobs=2, out=tmp_path / "py",
                       progress=lambda done, total, ok: seen.append(
                           (done, total, ok)))
    assert (s.total, s.ran, s.skipped, s.not_ok) == (3, 3, 0, 0)
    assert seen[-1] == (3, 3, True) and len(seen) == 3
    cli("sweep", EXP, "--grid", "controller.kd=400,800,1600", "--set",
        "duration=0.5", "--jobs", "2", "--out", tmp_path / "cli", "--quiet")
    for name in ("summary.csv", "summary.json"):
        with open(tmp_path / "py" / name, "rb") as a, \
                open(tmp_path / "cli" / name, "rb") as b:
            assert a.read() == b.read(), name
    df = s.summary
    csv = pd.read_csv(tmp_path / "cli" / "summary.csv",
                      float_precision="round_trip")
    assert list(df.columns) == list(csv.columns)
    assert list(df["controller.kd"]) == [400, 800, 1600]
    for column in csv.columns:
        if column == "message":  # empty: "" here, NaN in read_csv
            assert (df[column] == "").all() and csv[column].isna().all()
        elif pd.api.types.is_numeric_dtype(csv[column]):
            assert df[column].astype(float).equals(
                csv[column].astype(float)), column
        else:
            assert list(df[column]) == list(csv[column]), column
    # A rerun resumes: every variant is reused.
    again = ortholab.sweep(EXP, grid={"controller.kd": [400, 800, 1600]},
                           set=SHORT, jobs=2, out=tmp_path / "py")
    assert (again.ran, again.skipped) == (0, 3)


def test_sweep_is_safe_with_other_python_threads(tmp_path):
    # Workers are forked while another Python thread runs and holds the GIL
    # at times; the sweep completes and the thread keeps running.
    stop = threading.Event()
    ticks = []

    def spin():
        while not stop.is_set():
            ticks.append(sum(range(1000)))

    t = threading.Thread(target=spin)
    t.start()
    try:
        s = ortholab.sweep(EXP, grid={"controller.kd": [400, 800]},
                           set=SHORT, jobs=2, out=tmp_path)
    finally:
        stop.set()
        t.join()
    assert s.not_ok == 0 and len(ticks) > 0


def test_progress_callback_exception_propagates(tmp_path):
    def boom(done, total, ok):
        raise KeyError("stop here")

    with pytest.raises(KeyError):
        ortholab.sweep(EXP, grid={"controller.kd": [400, 800]}, set=SHORT,
                       jobs=2, out=tmp_path, progress=boom)


def test_sweep_input_error_names_the_flag(tmp_path):
    with pytest.raises(ortholab.InputError) as e:
        ortholab.sweep(EXP, grid={"controller.nope": [1, 2]}, set=SHORT,
                       out=tmp_path)
    p = cli("sweep", EXP, "--grid", "controller.nope=1,2", "--set",
            "duration=0.5", "--out", tmp_path / "cli", check=False)
    assert p.returncode == 2
    assert p.stderr.strip().endswith(str(e.value))


def test_load_run_folders_and_refuse_an_edited_result(tmp_path):
    a = ortholab.run(EXP, set=SHORT, trace=False, out=tmp_path)
    df = ortholab.load(tmp_path)
    assert list(df["id"]) == ["spring_1dof_impedance"]
    assert df.loc[0, "ah"] == a.metrics["ah"]
    assert df.loc[0, "status"] == "ok"
    flat = ortholab.flatten_metrics(a.metrics)
    assert all(k in df.columns for k in flat)
    # An edited metric breaks content_fnv1a64: load refuses the folder as
    # `table` does (exit 2 there).
    path = os.path.join(a.path, "result.json")
    doc = read_json(path)
    doc["metrics"]["ah"] = 0.0
    with open(path, "w") as f:
        json.dump(doc, f)
    with pytest.raises(ortholab.InputError) as e:
        ortholab.load(tmp_path)
    assert "result.json" in e.value.file
    with pytest.raises(ortholab.InputError):
        ortholab.load_trace(a.path)


def test_load_trace_refuses_a_changed_trace(tmp_path):
    r = ortholab.run(EXP, set=SHORT, out=tmp_path)
    assert len(ortholab.load_trace(r)) == len(r.trace)
    with open(os.path.join(r.path, "trace.csv"), "r+b") as f:
        data = f.read()
        f.seek(len(data) // 2)
        f.write(b"9" if data[len(data) // 2:len(data) // 2 + 1] != b"9"
                else b"8")
    with pytest.raises(ortholab.InputError) as e:
        ortholab.load_trace(r.path)
    assert "trace" in e.value.message


def test_load_refuses_an_edited_summary(tmp_path):
    ortholab.sweep(EXP, grid={"controller.kd": [400, 800]}, set=SHORT,
                   out=tmp_path)
    with open(tmp_path / "summary.csv", "a") as f:
        f.write("\n")
    with pytest.raises(ortholab.InputError) as e:
        ortholab.load(tmp_path)
    assert e.value.path == "summary_csv"


def test_merged_shards_load_as_the_whole_sweep(tmp_path):
    grid = {"controller.kd": [400, 800, 1600]}
    for k in range(2):
        s = ortholab.sweep(EXP, grid=grid, set=SHORT, jobs=1,
                           out=tmp_path / f"s{k}", shard=f"{k}/2")
        assert s.summary is None
    merged = ortholab.merge([tmp_path / "s0", tmp_path / "s1"],
                            tmp_path / "all")
    whole = ortholab.sweep(EXP, grid=grid, set=SHORT, out=tmp_path / "one")
    pd.testing.assert_frame_equal(merged, whole.summary)


def test_tune_equals_its_files(tmp_path):
    evals = []
    t = ortholab.tune(EXP, {"controller.kd": (200, 2000)}, "ah",
                      max_evals=4, set=SHORT, out=tmp_path,
                      progress=lambda i, n, obj, best: evals.append(i))
    assert t.best == read_json(tmp_path / "best.json")
    assert t.evaluations == 4 and evals == [0, 1, 2, 3]
    assert len(t.history) == 4
    assert "best" in t.summary


def test_controllers_registry():
    entries = ortholab.controllers()
    types = [e["type"] for e in entries]
    assert "impedance" in types
    imp = ortholab.controllers("impedance")
    assert imp == json.loads(cli("controllers", "impedance", "--json").stdout)
    names = [f["name"] for f in imp["fields"]]
    assert "period_s" in names
    assert all({"unit", "default", "range", "doc"} <= set(f)
               for f in imp["fields"])
    with pytest.raises(ortholab.InputError):
        ortholab.controllers("no_such_type")


def test_inspect_equals_cli():
    model = os.path.join(ROOT, "mjcf", "spring_1dof.xml")
    got = ortholab.inspect(model, controller="impedance")
    p = cli("inspect", model, "--controller", "impedance", "--json",
            check=False)
    assert got == json.loads(p.stdout)
    assert "joints" in got and "fits" in got["controller"]
    assert "controller" not in ortholab.inspect(model)
    with pytest.raises(ortholab.InputError):
        ortholab.inspect(os.path.join(ROOT, "mjcf", "missing.xml"))


def test_schema_reads_the_installed_file_or_says_it_is_missing():
    with pytest.raises(ortholab.InputError):
        ortholab.schema("nonsense")
    try:
        s = ortholab.schema("spec")
    except FileNotFoundError as e:
        assert "spec.schema.json" in str(e)
    else:
        assert "$schema" in s


def test_example_script_runs(tmp_path):
    script = os.path.join(ROOT, "examples", "python", "run_and_sweep.py")
    p = subprocess.run([sys.executable, script, str(tmp_path)],
                       capture_output=True, text=True,
                       env=dict(os.environ))
    assert p.returncode == 0, p.stdout + p.stderr
    assert "ok: the DataFrames equal" in p.stdout


def test_a_forked_worker_runs_python_while_other_threads_hold_the_gil():
    # What a Python controller in a sweep's worker needs: the worker's
    # interpreter usable although another thread of the caller was running
    # Python (holding the GIL) when it was forked. Without the fork guard
    # the worker waits for a GIL whose holder does not exist (timeout).
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            sum(range(10000))

    threads = [threading.Thread(target=spin) for _ in range(2)]
    for t in threads:
        t.start()
    try:
        values = [ortholab._ortholab._worker_python("6 * 7", 5.0)
                  for _ in range(10)]
    finally:
        stop.set()
        for t in threads:
            t.join()
    assert values == ["42"] * 10


def test_sweep_of_a_dict_spec_resumes(tmp_path):
    doc = read_json(EXP)
    doc["model"] = os.path.join(ROOT, doc["model"])
    doc["duration"] = 0.5
    grid = {"controller.kd": [400, 800]}
    first = ortholab.sweep(doc, grid=grid, out=tmp_path / "s",
                           base_dir=tmp_path)
    again = ortholab.sweep(doc, grid=grid, out=tmp_path / "s",
                           base_dir=tmp_path)
    assert (first.ran, again.ran, again.skipped) == (2, 0, 2)
    cli_run = ortholab.sweep(EXP, grid=grid, set=SHORT, out=tmp_path / "f")
    # The same runs as the file's sweep (the model named another way).
    assert list(first.summary["ah"]) == list(cli_run.summary["ah"])
    assert os.path.isdir(tmp_path / ".ortholab")


def test_progress_true_without_tqdm_prints_the_clis_lines(tmp_path):
    code = f"""
import sys
sys.modules["tqdm"] = None  # tqdm not importable
import ortholab
ortholab.sweep({EXP!r}, grid={{"controller.kd": [400, 800]}},
               set={{"duration": 0.5}}, out={str(tmp_path)!r}, progress=True)
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    assert "sweep: 2/2 done" in p.stderr


def test_numpy_results_without_pandas(tmp_path):
    code = f"""
import sys
sys.modules["pandas"] = None  # pandas not importable
import numpy as np
import ortholab
r = ortholab.run({EXP!r}, set={{"duration": 0.5}}, out={str(tmp_path)!r})
assert isinstance(r.trace, np.ndarray) and r.trace.dtype.names[0] == "t"
table = ortholab.load({str(tmp_path)!r})
assert isinstance(table, dict) and table["ah"][0] == r.metrics["ah"]
print("numpy ok")
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    assert "numpy ok" in p.stdout


PD = os.path.join(ROOT, "examples", "python", "pd_step.json")


def test_a_python_controller_runs_in_this_interpreter_as_in_the_cli(tmp_path):
    """A .py plugin loaded inside a Python process reuses its interpreter
    (the CLI starts one of its own) and gives the CLI's values; a 2-job
    sweep's workers, forked from this process, run it too."""
    r = ortholab.run(PD, set={"duration": 0.5}, out=tmp_path / "py")
    cli("run", PD, "--set", "duration=0.5", "--out", tmp_path / "cli",
        "--quiet")
    on_disk = read_json(tmp_path / "cli" / "py_pd_step" / "result.json")
    assert r.status == "ok"
    assert r.metrics == on_disk["metrics"]
    assert r.identity["plugins"] == on_disk["identity"]["plugins"]
    assert r.identity["plugins"]["pd_controller.py"]["controllers"] == \
        ["py_pd"]
    assert "Controller" in ortholab.__all__  # the whole package, not the
    # controller API alone that the executable's interpreter imports
    s = ortholab.sweep(PD, grid={"controller.kp": [4e-6, 5e-6]},
                       set={"duration": 0.5}, jobs=2, out=tmp_path / "sw")
    assert (s.total, s.not_ok) == (2, 0)
