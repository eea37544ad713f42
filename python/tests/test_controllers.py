"""Python controllers (docs/extending.md, "Python controllers"): the
example PD passes the contract test, runs in a 2-job sweep and a tune, its
fields are checked like a C++ controller's, a Python exception is a run's
error status, and an edited .py reruns a resumed sweep.

Runs the build tree's ortholab ($ORTHOLAB_BUILD_DIR, default build/).
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("ORTHOLAB_BUILD_DIR", ROOT / "build"))
if not BUILD.is_absolute():
    BUILD = ROOT / BUILD
ORTHOLAB = BUILD / "ortholab"
EXAMPLE = ROOT / "examples" / "python"
CPP_PD = BUILD / "tests" / "plugins" / "libortholab_test_pd_plugin.so"

sys.path.insert(0, str(BUILD / "python"))  # the build tree's package
from ortholab.controller import Controller, Field, load_plugin  # noqa: E402

needs_binary = pytest.mark.skipif(
    not (BUILD / "libortholab_python.so").exists(),
    reason="no build tree with libortholab_python.so")


def ortholab(*args, cwd=ROOT):
    return subprocess.run([str(ORTHOLAB), *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture
def example(tmp_path):
    """A copy of examples/python to edit."""
    d = tmp_path / "ex"
    shutil.copytree(EXAMPLE, d)
    return d


def result_of(folder):
    found = list(pathlib.Path(folder).rglob("result.json"))
    assert len(found) == 1, found
    return json.loads(found[0].read_text())


# --- The pure-Python side -------------------------------------------------

def test_fields_are_declared_once_in_order_with_their_kinds():
    class Base(Controller):
        a = Field(1.0, unit="m", min=0, doc="a")

    class Child(Base):
        type = "child"
        n = Field(3, max=10)
        flag = Field(True)
        names = Field(["x", "y"])
        gains = Field([1, 2])
        a = Field(2.0, unit="m")  # overrides the base's, keeps its place

    kinds = [(f.name, f.kind) for f in Child.fields()]
    assert kinds == [("n", "integer"), ("flag", "boolean"),
                     ("names", "string list"), ("gains", "number list"),
                     ("a", "number")]
    assert Child.fields()[-1].default == 2.0
    with pytest.raises(TypeError, match="kind"):
        Field(object())


def test_load_plugin_lists_the_files_it_imported_from_its_folder(tmp_path):
    (tmp_path / "helper.py").write_text("GAIN = 2.0\n")
    (tmp_path / "ctl.py").write_text(
        "from ortholab.controller import Controller, Field\n"
        "import helper\n"
        "class C(Controller):\n"
        "    type = 'py_helper_test'\n"
        "    k = Field(helper.GAIN)\n")
    entries, sources = load_plugin(str(tmp_path / "ctl.py"))
    assert [e["type"] for e in entries] == ["py_helper_test"]
    assert entries[0]["fields"][0]["default"] == 2.0
    assert sources == [str((tmp_path / "ctl.py").resolve()),
                       str((tmp_path / "helper.py").resolve())]


# --- Through the ortholab executable --------------------------------------

@needs_binary
def test_the_example_passes_the_contract_test():
    p = ortholab("controllers", "py_pd", "--check", "--plugin",
                 EXAMPLE / "pd_controller.py")
    assert p.returncode == 0, p.stderr
    assert "py_pd: 10 of 10 checks passed" in p.stdout


@needs_binary
def test_fields_are_documented_like_a_cpp_controllers():
    p = ortholab("controllers", "py_pd", "--plugin",
                 EXAMPLE / "pd_controller.py")
    assert p.returncode == 0, p.stderr
    kp = next(line for line in p.stdout.splitlines()
              if line.startswith("kp "))
    assert kp.split()[:5] == ["kp", "number", "5e-06", "m/N", ">="]
    assert "proportional gain" in kp


@needs_binary
@pytest.mark.parametrize("setting", ["controller.kp=-1",
                                     "controller.stiffness_Npm=0",
                                     "controller.force_signal=nope",
                                     "controller.no_such_key=1"])
def test_bad_values_are_the_same_errors_as_the_cpp_twins(example, setting):
    py = ortholab("run", example / "pd_step.json", "--out",
                  example / "out_py", "--set", setting)
    cpp_spec = example / "pd_step_cpp.json"
    spec = json.loads(cpp_spec.read_text())
    spec["plugins"] = [str(CPP_PD)]
    cpp_spec.write_text(json.dumps(spec))
    cpp = ortholab("run", cpp_spec, "--out", example / "out_cpp", "--set",
                   setting)
    assert py.returncode == 2 and cpp.returncode == 2, (py.stderr, cpp.stderr)
    line = py.stderr.strip().splitlines()[-1]
    assert ": controller." in line and "pd_step.json" in line
    assert line.replace("pd_step.json", "X").replace("py_pd", "T") == \
        cpp.stderr.strip().splitlines()[-1].replace(
            "pd_step_cpp.json", "X").replace("cpp_pd", "T")


@needs_binary
def test_a_python_exception_is_the_runs_error_and_the_sweep_goes_on(example):
    src = (example / "pd_controller.py").read_text()
    src = src.replace(
        '    signal_names = ("error",)',
        '    fail_after_s = Field(-1.0, unit="s")\n'
        '    signal_names = ("error",)')
    src = src.replace(
        "        e = reference[0] - obs[self.f]",
        "        self.t = getattr(self, 't', 0.0) + dt\n"
        "        if 0 <= self.fail_after_s < self.t:\n"
        "            raise ZeroDivisionError('boom\\nsecond line')\n"
        "        e = reference[0] - obs[self.f]")
    (example / "pd_controller.py").write_text(src)
    run = ortholab("run", example / "pd_step.json", "--out", example / "r",
                   "--set", "controller.fail_after_s=0.5")
    assert run.returncode == 3, run.stderr
    r = result_of(example / "r")
    assert r["status"] == "error"
    assert "ZeroDivisionError: boom second line (in compute)" in r["message"]
    (example / "s.json").write_text(json.dumps({
        "base": "pd_step.json",
        "sweep": {"grid": {"controller.fail_after_s": [-1.0, 0.5, -1.0]}}}))
    sweep = ortholab("sweep", example / "s.json", "--out", example / "s",
                     "--jobs", "2", "--quiet")
    assert sweep.returncode == 0, sweep.stderr
    statuses = [v["status"] for v in json.loads(
        (example / "s" / "summary.json").read_text())["variants"]]
    assert sorted(statuses) == ["error", "ok", "ok"]


@needs_binary
@pytest.mark.parametrize("method", ["reset", "signals"])
def test_an_exception_in_reset_or_signals_is_the_runs_error(example, method):
    src = (example / "pd_controller.py").read_text()
    hook = {"reset": "        self.f = plant.channel",
            "signals": "        out[0] = self.error"}[method]
    src = src.replace(hook, "        raise KeyError('gone')\n" + hook, 1)
    (example / "pd_controller.py").write_text(src)
    run = ortholab("run", example / "pd_step.json", "--out", example / "r")
    assert run.returncode == 3, run.stderr
    r = result_of(example / "r")
    assert r["status"] == "error"
    assert f"KeyError: 'gone' (in {method})" in r["message"]


@needs_binary
def test_a_two_job_sweep_equals_a_one_job_sweep_and_tune_runs(example):
    for jobs in (1, 2):
        p = ortholab("sweep", example / "pd_sweep.json", "--out",
                     example / f"j{jobs}", "--jobs", jobs, "--quiet")
        assert p.returncode == 0, p.stderr
    one, two = (json.loads((example / f"j{j}" / "summary.json").read_text())
                for j in (1, 2))
    assert [v["status"] for v in two["variants"]] == ["ok"] * 4
    assert one["variants"] == two["variants"]
    for d in (example / "j1").iterdir():
        if d.is_dir():
            assert (d / "result.json").read_bytes() == \
                (example / "j2" / d.name / "result.json").read_bytes()
    t = ortholab("tune", example / "pd_step.json", "--param",
                 "controller.kp=1e-6:8e-6", "--max-evals", "4", "--out",
                 example / "t", "--quiet")
    assert t.returncode == 0, t.stderr
    best = json.loads((example / "t" / "best.json").read_text())
    assert "controller.kp" in json.dumps(best)
    # A run of it appears in the report as a C++ controller's does: its
    # row, its spec naming the type, and the figure of its trace.
    p = ortholab("run", example / "pd_step.json", "--trace", "--out",
                 example / "runs", "--quiet")
    assert p.returncode == 0, p.stderr
    r = ortholab("report", example / "runs", "--out", example / "r.html")
    assert r.returncode == 0, r.stderr
    page = (example / "r.html").read_text()
    assert 'id="run-py_pd_step"' in page
    assert "py_pd</" in page or "&quot;py_pd&quot;" in page or \
        '"py_pd"' in page
    assert list((example / "figures").glob("*py_pd_step*.png"))


@needs_binary
def test_editing_the_py_or_a_file_it_imports_reruns_on_resume(example):
    (example / "gains.py").write_text("KP = 5e-6\n")
    src = (example / "pd_controller.py").read_text()
    src = src.replace("from ortholab.controller import Controller, Field",
                      "from ortholab.controller import Controller, Field\n"
                      "import gains")
    (example / "pd_controller.py").write_text(src)

    def sweep():
        p = ortholab("sweep", example / "pd_sweep.json", "--out",
                     example / "s", "--jobs", "2", "--layout", "folders")
        assert p.returncode == 0, p.stderr
        return p.stderr + p.stdout

    assert "(4 run, 0 already done)" in sweep()
    ident = result_of(next(d for d in (example / "s").iterdir()
                           if d.is_dir()))["identity"]["plugins"]
    assert ident["pd_controller.py"]["python"].startswith("CPython 3.")
    assert list(ident["pd_controller.py"]["imports"]) == ["gains.py"]
    assert "(0 run, 4 already done)" in sweep()
    (example / "gains.py").write_text("KP = 6e-6\n")
    out = sweep()
    assert "(4 run, 0 already done)" in out
    assert "plugin pd_controller.py changed" in out
    (example / "pd_controller.py").write_text(src + "\n# edited\n")
    assert "(4 run, 0 already done)" in sweep()


@needs_binary
@pytest.mark.parametrize("source, expected", [
    ("import nope_module\n",
     "the plugin failed to register: ModuleNotFoundError: No module named "
     "'nope_module'"),
    ("x = (\n", "the plugin failed to register: SyntaxError: "),
    ("from ortholab.controller import Controller\n"
     "class A(Controller):\n    type = 'impedance'\n",
     "controller type 'impedance' is already registered by built-in"),
    ("x = 1\n", "the plugin registers no controller"),
])
def test_a_py_plugin_that_cannot_register_is_one_line_exit_2(
        tmp_path, source, expected):
    (tmp_path / "p.py").write_text(source)
    p = ortholab("controllers", "--plugin", tmp_path / "p.py")
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1
    assert f"p.py: {expected}" in p.stderr


TRACKER = '''
from ortholab.controller import Controller, Field


class Tracker(Controller):
    """Position servo on joint x; logs the velocity reference it was given"""

    type = "py_tracker"
    joint = Field("x", doc="the joint it tracks")
    signal_names = ("qd_seen",)

    @property
    def reference_names(self):
        return ("q." + self.joint, "qd." + self.joint)

    def reset(self, plant):
        self.u = plant.actuator("drive", "joint")
        self.qd = 0.0

    def compute(self, obs, reference, dt, ctrl):
        ctrl[self.u] = reference[0]
        self.qd = reference[1]

    def signals(self, out):
        out[0] = self.qd
'''


@needs_binary
def test_a_python_tracker_gets_joint_references_by_name(tmp_path):
    """reference_names makes a Python controller a joint tracker: the spec
    gives positions only and it reads the derived velocity."""
    (tmp_path / "tracker.py").write_text(TRACKER)
    shutil.copy(ROOT / "mjcf" / "spring_1dof.xml", tmp_path / "spring.xml")
    spec = {
        "name": "track", "model": "spring.xml", "duration": 0.05,
        "plugins": ["tracker.py"], "controller": {"type": "py_tracker"},
        "joint_reference": {"joints": [{"joint": "x", "q": {
            "type": "ramp", "initial": 0.0, "slope_per_s": 0.02,
            "start_s": 0.01}}]},
        "metrics": {"signal": "position", "reference": "ref.q.x"}}
    (tmp_path / "track.json").write_text(json.dumps(spec))
    p = ortholab("run", tmp_path / "track.json", "--trace", "--out",
                 tmp_path / "out", "--quiet")
    assert p.returncode == 0, p.stderr
    lines = (tmp_path / "out" / "track" / "trace.csv").read_text().split()
    header = lines[0].split(",")
    rows = [dict(zip(header, map(float, r.split(",")))) for r in lines[1:]]
    assert "ref.qd.x" in header and "py_tracker.qd_seen" in header, header
    late = [r for r in rows if r["t"] > 0.02]
    assert late and all(r["ref.qd.x"] == 0.02 for r in late)
    # The velocity it saw is the one the run derived, step by step.
    assert all(r["py_tracker.qd_seen"] == r["ref.qd.x"] for r in rows[1:])
