#!/usr/bin/python3
"""Tests of analysis/ortholab_plot.py on small hand-made fixtures."""

import contextlib
import io
import json
import math
import os
import struct
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import ortholab_plot  # noqa: E402
import plot_runs  # noqa: E402
import plot_sweeps  # noqa: E402

ROOT = os.path.dirname(HERE)

SUMMARY = """index,id,controller.max_speed_mps,controller.xi2,status,message,\
ah,signal,windows.after_change.ah
0,a,0.01,20,ok,,3.0,force,1.0
1,b,0.01,20,ok,,5.0,force,2.0
2,c,0.01,80,ok,,2.0,force,
3,d,0.02,20,ok,,7.0,force,4.0
4,e,0.02,80,error,boom,100.0,force,100.0
5,f,0.04,80,ok,,1.0,force,0.5
6,g,0.04,80,ok,,9.0,force,0.25
"""


def png_size(path):
    """(width, height) from a PNG's IHDR chunk."""
    with open(path, "rb") as handle:
        head = handle.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return struct.unpack(">II", head[16:24])


def write_run(folder, name, gain, events=True):
    """A run folder with a tiny trace.csv and result.json."""
    os.makedirs(folder)
    lines = ["t,ref,traction_force,bone_force,u.rod1,ctl.note"]
    for i in range(50):
        t = i * 0.02
        force = 10.0 * (1.0 - math.exp(-gain * t))
        lines.append(f"{t},10,{force},{force / 2},0.1,x")
    with open(os.path.join(folder, "trace.csv"), "w") as handle:
        handle.write("\n".join(lines) + "\n")
    spec = {"name": name, "metrics": {"signal": "traction_force"},
            "environment": {"events": [
                {"element": "tendon", "field": "stiffness", "name": "bone",
                 "time_s": 0.5, "value": 1500.0}] if events else []}}
    result = {"experiment": name, "status": "ok", "spec": spec,
              "metrics": {"ah": 1.0, "windows": {}}}
    with open(os.path.join(folder, "result.json"), "w") as handle:
        json.dump(result, handle)


HAND_FORCE = [2.0, 4.0, 6.0, 9.0]  # cycled: the fixture's mean is 5.25 N


def write_b_run(folder, controller, lag, columns_out=()):
    """A paper B run folder: joints 2 and 5 track a sine (reference xi_d =
    ref_0..ref_3), plus a drag's hand_force, ee_pos_* and intention_pos_*.
    columns_out: trace columns left out."""
    os.makedirs(folder)
    cols = (["t", "ref_0", "ref_1", "ref_2", "ref_3"]
            + [f"q{i}" for i in range(1, 8)] + [f"qd{i}" for i in range(1, 8)]
            + ["hand_force", "wrist_force_x", "wrist_force_y",
               "wrist_force_z", "ee_pos_x", "ee_pos_y", "ee_pos_z",
               "intention_pos_x", "intention_pos_y", "intention_pos_z",
               "u.m2", "u.m5", f"{controller}.e0"])
    keep = [c not in columns_out for c in cols]
    lines = [",".join(c for c, k in zip(cols, keep) if k)]
    for i in range(80):
        t = i * 0.025
        w = math.pi  # reference velocity changes sign at t = 0.5 and 1.5 s
        ref = [0.4 * math.sin(w * t), 0.2 * math.sin(w * t),
               0.4 * w * math.cos(w * t), 0.2 * w * math.cos(w * t)]
        q = [0.0] * 7
        q[1] = 0.4 * math.sin(w * (t - lag))
        q[4] = 0.2 * math.sin(w * (t - lag))
        qd = [0.0] * 7
        ee = [0.46 + 0.03 * math.sin(t), 0.05 * math.cos(t), 0.3]
        hand = [ee[0] - 0.01, ee[1] + 0.01, 0.3]
        row = ([t] + ref + q + qd + [HAND_FORCE[i % 4], 0.0, 1.0, 2.0]
               + ee + hand + [0.1, 0.2, 0.0])
        lines.append(",".join(str(v) for v, k in zip(row, keep) if k))
    with open(os.path.join(folder, "trace.csv"), "w") as handle:
        handle.write("\n".join(lines) + "\n")
    inner = {"type": controller, "joints": ["j2", "j5"],
             "position_signals": ["q2", "q5"],
             "velocity_signals": ["qd2", "qd5"]}
    if controller == "mpc":
        inner.update({"output_axes": ["x", "y"], "output_min_m": [0.45, None],
                      "output_max_m": [None, 0.06]})
    spec = {"name": f"drag_{controller}",
            "controller": {"type": "admittance", "inner": inner}}
    result = {"experiment": f"drag_{controller}", "status": "ok",
              "spec": spec, "metrics": {}}
    with open(os.path.join(folder, "result.json"), "w") as handle:
        json.dump(result, handle)


def write_7dof_run(folder, name, offset):
    """A 7-joint run: joint j tracks 0.3 j sin(t) (ref_0..ref_6, velocities
    ref_7..ref_13) with an error of `offset` times a small ripple."""
    os.makedirs(folder)
    cols = (["t"] + [f"ref_{i}" for i in range(14)]
            + [f"q{j}" for j in range(1, 8)] + [f"u.motor{j}" for j in
                                                 range(1, 8)])
    lines = [",".join(cols)]
    for i in range(120):
        t = i * 0.05
        pos = [0.3 * (j + 1) * math.sin(t) + 1.57 * (j == 3)
               for j in range(7)]
        vel = [0.3 * (j + 1) * math.cos(t) for j in range(7)]
        q = [p + offset * 1e-5 * math.sin(5 * t) for p in pos]
        u = [10.0 * math.sin(t + j) for j in range(7)]
        lines.append(",".join(str(v) for v in [t] + pos + vel + q + u))
    with open(os.path.join(folder, "trace.csv"), "w") as handle:
        handle.write("\n".join(lines) + "\n")
    spec = {"name": name,
            "controller": {"type": "mpc",
                           "position_signals": [f"q{j}" for j in
                                                range(1, 8)]},
            "metrics": {"signal": "q2", "reference": "ref_1"}}
    with open(os.path.join(folder, "result.json"), "w") as handle:
        json.dump({"experiment": name, "status": "ok", "spec": spec,
                   "metrics": {}}, handle)


def text_overlaps(fig):
    """Pairs of visible texts of `fig` (tick labels, axis labels, titles,
    offsets, legend) whose boxes intersect."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = []
    for axis in fig.axes:
        if not axis.get_visible():
            continue
        texts = (axis.get_xticklabels() + axis.get_yticklabels()
                 + [axis.xaxis.label, axis.yaxis.label, axis.title,
                    axis._left_title, axis._right_title,
                    axis.xaxis.get_offset_text(),
                    axis.yaxis.get_offset_text()])
        for text in texts:
            if text.get_visible() and text.get_text().strip():
                box = text.get_window_extent(renderer)
                if box.width > 0 and box.height > 0:
                    boxes.append((text.get_text(), box))
    hits = []
    for i, (a, box_a) in enumerate(boxes):
        for b, box_b in boxes[i + 1:]:
            if box_a.overlaps(box_b):
                hits.append((a, b))
    return hits


def write_estimates_run(folder, name, ke_gain):
    """An adaptive_impedance run folder: k~_e rises towards the bone's 800
    N/m, which steps to 1500 N/m at 0.5 s; x~_e falls towards -10 mm."""
    os.makedirs(folder)
    lines = ["t,ref,force,adaptive_impedance.ke_hat_Npm,"
             "adaptive_impedance.xe_hat_m"]
    for i in range(50):
        t = i * 0.02
        ke = 800.0 * (1.0 - math.exp(-ke_gain * t)) + 100.0
        lines.append(f"{t},40,39,{ke},{-0.01 * (1 - math.exp(-t))}")
    with open(os.path.join(folder, "trace.csv"), "w") as handle:
        handle.write("\n".join(lines) + "\n")
    bone = {"element": "tendon", "name": "bone"}
    spec = {"name": name, "metrics": {"signal": "force"},
            "environment": {
                "initial": [dict(bone, field="stiffness", value=800.0),
                            dict(bone, field="spring_length", value=-0.01),
                            {"element": "joint", "name": "x",
                             "field": "qpos", "value": 0.0}],
                "events": [dict(bone, field="stiffness", value=1500.0,
                                time_s=0.5),
                           dict(bone, field="stiffness", value=1200.0,
                                time_s=0.25),
                           {"element": "tendon", "name": "other",
                            "field": "stiffness", "value": 1.0,
                            "time_s": 0.1}]}}
    result = {"experiment": name, "status": "ok", "spec": spec,
              "metrics": {}}
    with open(os.path.join(folder, "result.json"), "w") as handle:
        json.dump(result, handle)


class PlotTest(unittest.TestCase):
    """Each kind renders; bad input exits 2 with one line."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = cls.tmp.name
        cls.run_a = os.path.join(cls.dir, "run_a")
        cls.run_b = os.path.join(cls.dir, "run_b")
        write_run(cls.run_a, "adaptive", 8.0)
        write_run(cls.run_b, "impedance", 3.0, events=False)
        cls.pid3 = os.path.join(cls.dir, "b_pid3")
        cls.mpc = os.path.join(cls.dir, "b_mpc")
        write_b_run(cls.pid3, "pid3", 0.06)
        write_b_run(cls.mpc, "mpc", 0.01)
        cls.est_si = os.path.join(cls.dir, "est_si")
        cls.est_mm = os.path.join(cls.dir, "est_mm")
        write_estimates_run(cls.est_si, "t1_si", 0.1)
        write_estimates_run(cls.est_mm, "t1_mm", 5.0)
        cls.sweep = os.path.join(cls.dir, "sweep")
        os.makedirs(cls.sweep)
        with open(os.path.join(cls.sweep, "summary.csv"), "w") as handle:
            handle.write(SUMMARY)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def out(self, name):
        return os.path.join(self.dir, name)

    def run_main(self, argv):
        """Run the CLI in-process; returns (code, stderr text)."""
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            code = ortholab_plot.main(argv)
        return code, err.getvalue()

    def assert_png(self, path, width, height):
        self.assertTrue(os.path.isfile(path))
        self.assertGreater(os.path.getsize(path), 1000)
        self.assertEqual(png_size(path), (width, height))

    def assert_bad(self, argv, *fragments):
        code, err = self.run_main(argv)
        self.assertEqual(code, 2, err)
        self.assertTrue(err.startswith("plot: "), err)
        self.assertEqual(err.count("\n"), 1, err)
        for fragment in fragments:
            self.assertIn(fragment, err)

    # ------------------------------------------------------------ renders

    def test_force_default_size(self):
        path = self.out("force.png")
        code, err = self.run_main(["force", self.run_a, self.run_b,
                                   "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 1200, 800)

    def test_force_labels_signal_and_size(self):
        path = self.out("force_small.png")
        code, err = self.run_main([
            "force", self.run_a, self.run_b, "--signal", "bone_force",
            "--label", "A", "--label", "B", "--width-px", "640",
            "--height-px", "333", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 640, 333)

    def test_estimates(self):
        path = self.out("estimates.png")
        code, err = self.run_main(["estimates", self.est_si, self.est_mm,
                                   "--label", "SI", "--label", "mm",
                                   "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 1200, 800)

    def test_true_bone_from_initial_and_events(self):
        _, result = ortholab_plot.load_run(self.est_si)
        bone = ortholab_plot.true_bone(result, "bone")
        # Events in time order, other tendons and joints ignored.
        self.assertEqual(bone["stiffness"],
                         [(0.0, 800.0), (0.25, 1200.0), (0.5, 1500.0)])
        self.assertEqual(bone["spring_length"], [(0.0, -0.01)])
        self.assertEqual(ortholab_plot.true_bone(result, "nope"),
                         {"stiffness": [], "spring_length": []})
        times, values = ortholab_plot.step_series(bone["stiffness"], 1.0)
        self.assertEqual(list(times), [0.0, 0.25, 0.25, 0.5, 0.5, 1.0])
        self.assertEqual(list(values),
                         [800.0, 800.0, 1200.0, 1200.0, 1500.0, 1500.0])

    def test_estimates_missing_column(self):
        self.assert_bad(["estimates", self.run_a, "--out", self.out("x.png")],
                        "trace.csv: unknown column "
                        "'adaptive_impedance.ke_hat_Npm'")
        self.assert_bad(["estimates", self.est_si, "--prefix", "ctl",
                         "--out", self.out("x.png")],
                        "unknown column 'ctl.ke_hat_Npm'")

    def test_heatmap(self):
        for agg in ("mean", "min", "max"):
            path = self.out(f"heat_{agg}.png")
            code, err = self.run_main([
                "heatmap", self.sweep, "--x", "controller.xi2",
                "--y", "controller.max_speed_mps", "--agg", agg,
                "--width-px", "801", "--height-px", "601", "--out", path])
            self.assertEqual(code, 0, err)
            self.assert_png(path, 801, 601)

    def test_heatmap_nested_metric_with_nan(self):
        path = self.out("heat_nested.png")
        code, err = self.run_main([
            "heatmap", self.sweep, "--x", "controller.xi2",
            "--y", "controller.max_speed_mps",
            "--metric", "windows.after_change.ah", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 1200, 800)

    def test_line(self):
        path = self.out("line.png")
        code, err = self.run_main([
            "line", self.sweep, "--x", "controller.xi2",
            "--group", "controller.max_speed_mps", "--logx",
            "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 1200, 800)

    def test_line_several_metrics(self):
        path = self.out("line_metrics.png")
        code, err = self.run_main([
            "line", self.sweep, "--x", "controller.max_speed_mps",
            "--metric", "ah", "--metric", "windows.after_change.ah",
            "--width-px", "500", "--height-px", "400", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 500, 400)

    def test_line_two_sweeps(self):
        path = self.out("line_two.png")
        code, err = self.run_main([
            "line", self.sweep, self.sweep, "--x", "controller.xi2",
            "--label", "PID", "--label", "MPC", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 1200, 800)

    def test_wrapper_script(self):
        path = self.out("wrapped.png")
        proc = subprocess.run(
            [os.path.join(ROOT, "scripts", "plot"), "line", self.sweep,
             "--x", "controller.xi2", "--width-px", "300",
             "--height-px", "200", "--out", path],
            capture_output=True, text=True, timeout=60)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assert_png(path, 300, 200)
        proc = subprocess.run(
            [os.path.join(ROOT, "scripts", "plot"), "heatmap",
             self.out("missing"), "--x", "a", "--y", "b", "--out", path],
            capture_output=True, text=True, timeout=60)
        self.assertEqual(proc.returncode, 2)
        self.assertNotIn("Traceback", proc.stderr)
        self.assertIn("no such folder", proc.stderr)

    # ----------------------------------------------------- paper B kinds

    def test_joints(self):
        path = self.out("joints.png")
        code, err = self.run_main([
            "joints", self.pid3, self.mpc, "--label", "pid3", "--label",
            "mpc", "--band", "0.01", "--band", "0.05", "--width-px", "900",
            "--height-px", "700", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 900, 700)

    def test_seven_joints_are_small_multiples_whose_texts_never_collide(self):
        a = os.path.join(self.dir, "seven_a")
        b = os.path.join(self.dir, "seven_b")
        write_7dof_run(a, "mpc7", 1.0)
        write_7dof_run(b, "pid7", 30.0)
        figures = []
        original = plot_runs._save
        plot_runs._save = lambda fig, dpi, out: figures.append(fig)
        try:
            for width, height in ((1200, 800), (900, 700)):
                code, err = self.run_main([
                    "joints", a, b, "--width-px", str(width),
                    "--height-px", str(height), "--out", self.out("j7.png")])
                self.assertEqual(code, 0, err)
        finally:
            plot_runs._save = original
        for fig in figures:
            shown = [ax for ax in fig.axes if ax.get_visible()]
            # Seven angle panels over seven error panels, in 2 rows of 4.
            self.assertEqual(len(shown), 14)
            # Odd grid rows hold the error panels; they share one scale.
            errors = [ax for ax in shown
                      if ax.get_subplotspec().rowspan.start % 2 == 1]
            self.assertEqual(len(errors), 7)
            for ax in errors:
                self.assertEqual(ax.get_ylim(), errors[0].get_ylim())
            # Every panel shares the time axis.
            for ax in shown:
                self.assertEqual(ax.get_xlim(), shown[0].get_xlim())
            self.assertEqual(text_overlaps(fig), [])

    def test_compare_overlays_runs_on_one_figure(self):
        a = os.path.join(self.dir, "cmp_a")
        b = os.path.join(self.dir, "cmp_b")
        write_7dof_run(a, "mpc7", 1.0)
        write_7dof_run(b, "pid7", 30.0)
        figures = []
        original = plot_runs._save
        plot_runs._save = lambda fig, dpi, out: figures.append(fig)
        try:
            code, err = self.run_main(["compare", a, b, "--signal", "q2",
                                       "--label", "MPC", "--label", "PID",
                                       "--out", self.out("c.png")])
            self.assertEqual(code, 0, err)
            # Another signal than the spec's: no reference, one panel.
            code, err = self.run_main(["compare", a, b, "--signal",
                                       "u.motor3", "--out", self.out("u.png")])
            self.assertEqual(code, 0, err)
        finally:
            plot_runs._save = original
        top, bottom = figures[0].axes
        labels = [line.get_label() for line in top.get_lines()]
        self.assertEqual(labels, ["reference", "MPC", "PID"])
        self.assertEqual(top.get_ylabel(), "q2 [rad]")
        self.assertEqual(bottom.get_ylabel(), "error [rad]")
        self.assertEqual(len(bottom.get_lines()), 3)  # two errors and 0
        self.assertEqual(text_overlaps(figures[0]), [])
        (only,) = figures[1].axes
        self.assertEqual(only.get_ylabel(), "u.motor3 [ctrl]")
        self.assertEqual(len(only.get_lines()), 2)
        path = self.out("c2.png")
        code, err = self.run_main(["compare", a, b, "--signal", "q2",
                                   "--width-px", "640", "--height-px", "480",
                                   "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 640, 480)

    def test_compare_bad_input(self):
        a = os.path.join(self.dir, "bad_a")
        write_7dof_run(a, "mpc7", 1.0)
        self.assert_bad(["compare", a, "--signal", "q9", "--out",
                         self.out("x.png")], "q9")
        self.assert_bad(["compare", a, a, "--signal", "q2", "--label", "x",
                         "--out", self.out("x.png")], "--label")

    def test_channel_units(self):
        unit = ortholab_plot.channel_unit
        self.assertEqual(unit("qpos.j2"), "rad or m")
        self.assertEqual(unit("qvel.j2"), "rad/s or m/s")
        self.assertEqual(unit("q3"), "rad")
        self.assertEqual(unit("qd3"), "rad/s")
        self.assertEqual(unit("u.motor1"), "ctrl")
        self.assertEqual(unit("wrist_torque_x"), "N m")
        self.assertEqual(unit("hand_force"), "N")
        self.assertEqual(unit("ee_pos_x"), "m")
        self.assertEqual(unit("mpc.qp_iterations"), "")

    def test_joints_explicit_pairs_and_no_zoom(self):
        path = self.out("joints_one.png")
        code, err = self.run_main([
            "joints", self.mpc, "--joint", "q5=ref_1", "--no-zoom",
            "--width-px", "400", "--height-px", "300", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 400, 300)

    def test_default_joints_come_from_the_spec(self):
        _, result = ortholab_plot.load_run(self.pid3)
        pairs = ortholab_plot.default_joints(result, ["t", "ref_0"], "r")
        self.assertEqual(pairs, [("q2", "ref_0"), ("q5", "ref_1")])
        one = {"spec": {"controller": {"position_signals": ["q1"]}}}
        self.assertEqual(ortholab_plot.default_joints(one, ["t", "ref"], "r"),
                         [("q1", "ref")])
        named = {"spec": {"controller": {"position_signals": ["q2", "q5"],
                                         "joints": ["j2", "j5"]}}}
        self.assertEqual(
            ortholab_plot.default_joints(
                named, ["t", "ref.q.j2", "ref.q.j5", "ref.qd.j2"], "r"),
            [("q2", "ref.q.j2"), ("q5", "ref.q.j5")])
        with self.assertRaises(ortholab_plot.PlotError) as caught:
            ortholab_plot.default_joints({"spec": {}}, ["t"], "r.json")
        self.assertIn("position_signals", caught.exception.what)

    def test_reversal_times(self):
        t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
        v = [1.0, 0.5, 0.0, -0.5, -1.0, 2.0]
        # the zero at t=2 is skipped: flips between t=1 and 3, 4 and 5
        self.assertEqual(ortholab_plot.reversal_times(t, v), [2.0, 4.5])
        self.assertEqual(ortholab_plot.reversal_times(t, [1.0] * 6), [])

    def test_joints_missing_column(self):
        self.assert_bad(["joints", self.pid3, "--joint", "q9=ref_0",
                         "--out", self.out("x.png")],
                        "trace.csv: unknown column 'q9'")
        self.assert_bad(["joints", self.pid3, "--joint", "q2=ref_7",
                         "--out", self.out("x.png")],
                        "unknown column 'ref_7'")
        folder = self.out("b_no_q5")
        write_b_run(folder, "pid3", 0.0, columns_out=("q5",))
        self.assert_bad(["joints", folder, "--out", self.out("x.png")],
                        f"plot: {folder}/trace.csv: unknown column 'q5'")

    def test_joints_bad_arguments(self):
        self.assert_bad(["joints", self.pid3, "--joint", "q2",
                         "--out", self.out("x.png")], "SIGNAL=REFCOL")
        self.assert_bad(["joints", self.pid3, "--band", "-1",
                         "--out", self.out("x.png")], "not positive")
        self.assert_bad(["joints", self.out("nope"),
                         "--out", self.out("x.png")], "no such folder")

    def test_interaction(self):
        path = self.out("interaction.png")
        code, err = self.run_main([
            "interaction", self.pid3, self.mpc, "--label", "pid3",
            "--label", "mpc", "--width-px", "640", "--height-px", "480",
            "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 640, 480)

    def test_interaction_mean_and_legend(self):
        trace, _ = ortholab_plot.load_run(self.pid3)
        mean = ortholab_plot.mean_value(trace["hand_force"])
        # 80 samples cycling 2, 4, 6, 9: (2 + 4 + 6 + 9) / 4
        self.assertEqual(mean, 5.25)
        self.assertEqual(ortholab_plot.mean_label("pid3", mean),
                         "pid3 (mean 5.25 N)")
        self.assertEqual(ortholab_plot.mean_label("pid3", 6.2912),
                         "pid3 (mean 6.29 N)")
        self.assertEqual(ortholab_plot.mean_value([1.0, float("nan"), 3.0]),
                         2.0)
        self.assertTrue(math.isnan(ortholab_plot.mean_value([])))

    def test_interaction_missing_column(self):
        folder = self.out("b_no_hand")
        write_b_run(folder, "mpc", 0.0, columns_out=("hand_force",))
        self.assert_bad(["interaction", self.pid3, folder,
                         "--out", self.out("x.png")],
                        f"plot: {folder}/trace.csv: unknown column "
                        f"'hand_force'")
        self.assert_bad(["interaction", self.pid3, "--signal", "grip",
                         "--out", self.out("x.png")], "unknown column 'grip'")

    def test_path_with_limits(self):
        path = self.out("path.png")
        code, err = self.run_main([
            "path", self.pid3, self.mpc, "--xmin", "0.45", "--ymax", "0.06",
            "--width-px", "700", "--height-px", "700", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 700, 700)
        path = self.out("path_xz.png")
        code, err = self.run_main([
            "path", self.pid3, "--x", "ee_pos_x", "--y", "ee_pos_z",
            "--width-px", "400", "--height-px", "300", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 400, 300)

    def test_path_limits_from_the_spec(self):
        args = ortholab_plot.build_parser().parse_args(
            ["path", self.pid3, "--out", "p.png"])
        _, pid3 = ortholab_plot.load_run(self.pid3)
        _, mpc = ortholab_plot.load_run(self.mpc)
        # the pid3 run has no output bounds: the mpc's (nested in inner)
        self.assertEqual(ortholab_plot.path_limits(args, [pid3, mpc]),
                         {"xmin": 0.45, "xmax": None, "ymin": None,
                          "ymax": 0.06})
        self.assertEqual(ortholab_plot.path_limits(args, [pid3]),
                         {"xmin": None, "xmax": None, "ymin": None,
                          "ymax": None})
        # the command line wins; output_min/output_max also read
        args = ortholab_plot.build_parser().parse_args(
            ["path", self.mpc, "--xmin", "0.4", "--ymin", "-0.1",
             "--out", "p.png"])
        self.assertEqual(ortholab_plot.path_limits(args, [mpc]),
                         {"xmin": 0.4, "xmax": None, "ymin": -0.1,
                          "ymax": 0.06})
        flat = {"spec": {"controller": {"type": "mpc", "output_axes": ["y"],
                                        "output_min": [-0.2],
                                        "output_max": [0.2]}}}
        self.assertEqual(ortholab_plot.spec_limits(flat, "y"), (-0.2, 0.2))
        self.assertEqual(ortholab_plot.spec_limits(flat, "x"), (None, None))

    def test_constraint_labels(self):
        self.assertEqual(ortholab_plot.constraint_label("ee_pos_x", True,
                                                        0.45), "x >= 0.45 m")
        self.assertEqual(ortholab_plot.constraint_label("ee_pos_y", False,
                                                        -0.1), "y <= -0.1 m")
        self.assertEqual(ortholab_plot.constraint_label("px", True, 1.0),
                         "px >= 1 m")

    def test_joint_count_must_match(self):
        folder = self.out("b_one_joint")
        write_b_run(folder, "pid3", 0.0)
        path = os.path.join(folder, "result.json")
        with open(path) as handle:
            result = json.load(handle)
        result["spec"]["controller"]["inner"]["position_signals"] = ["q2"]
        with open(path, "w") as handle:
            json.dump(result, handle)
        self.assert_bad(["joints", self.pid3, folder,
                         "--out", self.out("x.png")],
                        f"plot: {folder}: 1 joints, the first run has 2")

    def test_path_missing_column(self):
        folder = self.out("b_no_ee")
        write_b_run(folder, "mpc", 0.0, columns_out=("ee_pos_y",))
        self.assert_bad(["path", folder, "--out", self.out("x.png")],
                        f"plot: {folder}/trace.csv: unknown column "
                        f"'ee_pos_y'")
        self.assert_bad(["path", self.pid3, "--xmin", "wide",
                         "--out", self.out("x.png")], "not a number")

    # --------------------------------------------------------- aggregation

    def test_aggregate_grid(self):
        frame = pd.read_csv(io.StringIO(SUMMARY))
        frame = frame[frame["status"] == "ok"]
        x, y = "controller.xi2", "controller.max_speed_mps"
        xs, ys, grid = ortholab_plot.aggregate_grid(frame, x, y, "ah",
                                                    "mean")
        self.assertEqual(xs, [20, 80])
        self.assertEqual(ys, [0.01, 0.02, 0.04])
        self.assertEqual(grid[0].tolist(), [4.0, 2.0])
        self.assertEqual(grid[1, 0], 7.0)
        self.assertTrue(math.isnan(grid[1, 1]))  # only an error row
        self.assertTrue(math.isnan(grid[2, 0]))  # never run
        self.assertEqual(grid[2, 1], 5.0)
        _, _, low = ortholab_plot.aggregate_grid(frame, x, y, "ah", "min")
        self.assertEqual((low[0, 0], low[2, 1]), (3.0, 1.0))
        _, _, high = ortholab_plot.aggregate_grid(frame, x, y, "ah", "max")
        self.assertEqual((high[0, 0], high[2, 1]), (5.0, 9.0))
        # an empty cell is skipped, a cell of only empties is NaN
        _, _, nested = ortholab_plot.aggregate_grid(
            frame, x, y, "windows.after_change.ah", "mean")
        self.assertEqual(nested[0, 0], 1.5)
        self.assertTrue(math.isnan(nested[0, 1]))
        self.assertEqual(nested[2, 1], 0.375)

    def test_aggregate_line(self):
        frame = pd.read_csv(io.StringIO(SUMMARY))
        frame = frame[frame["status"] == "ok"]
        xs, values = ortholab_plot.aggregate_line(frame, "controller.xi2",
                                                  "ah", "max")
        self.assertEqual(xs.tolist(), [20.0, 80.0])
        self.assertEqual(values.tolist(), [7.0, 9.0])

    def test_failed_cells_name_their_status(self):
        frame = pd.read_csv(io.StringIO(SUMMARY))
        failed = frame[frame["status"] != "ok"]
        x, y = "controller.xi2", "controller.max_speed_mps"
        cells = ortholab_plot.failed_cells(failed, x, y, [20, 80],
                                           [0.01, 0.02, 0.04])
        self.assertEqual(cells, {(1, 1): "error"})

    def test_every_tied_best_cell(self):
        grid = np.array([[1.0, 3.0], [np.nan, 1.0]])
        self.assertEqual(ortholab_plot.best_cells(grid, "min"),
                         [(0, 0), (1, 1)])
        self.assertEqual(ortholab_plot.best_cells(grid, "max"), [(0, 1)])
        self.assertEqual(ortholab_plot.best_cells(np.full((1, 1), np.nan),
                                                  "min"), [])

    def test_log_scale_when_values_span_two_decades(self):
        self.assertTrue(ortholab_plot.use_log_scale([3e-5, 1e-3, 4.5e-2],
                                                    False))
        self.assertFalse(ortholab_plot.use_log_scale([1.0, 99.0], False))
        self.assertFalse(ortholab_plot.use_log_scale([0.0, 1e3], False))
        self.assertFalse(ortholab_plot.use_log_scale([np.nan], False))
        self.assertTrue(ortholab_plot.use_log_scale([1.0, 2.0], True))

    def test_heatmap_log_and_line_with_failed_variants(self):
        path = self.out("heat_log.png")
        code, err = self.run_main([
            "heatmap", self.sweep, "--x", "controller.xi2",
            "--y", "controller.max_speed_mps", "--log", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 1200, 800)
        # All variants failed: the heatmap and line still draw their cells.
        failed = self.out("all_failed")
        os.makedirs(failed, exist_ok=True)
        with open(os.path.join(failed, "summary.csv"), "w") as handle:
            handle.write("index,id,controller.xi2,status,message,ah\n"
                         "0,a,1,error,boom,\n1,b,2,diverged,nan,\n")
        code, err = self.run_main(["line", failed, "--x", "controller.xi2",
                                   "--out", self.out("line_failed.png")])
        self.assertEqual(code, 0, err)

    def test_history(self):
        tune = self.out("tune")
        os.makedirs(tune, exist_ok=True)
        with open(os.path.join(tune, "history.csv"), "w") as handle:
            handle.write("eval,controller.kd,objective\n0,800,10.9\n"
                         "1,700,12\n2,600,9.5\n3,500,1000000\n")
        path = self.out("history.png")
        code, err = self.run_main(["history", tune, "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 1200, 800)
        self.assert_bad(["history", self.out("nope"), "--out", path],
                        "no such folder")

    def test_pareto_marks_front_dominated_and_infeasible(self):
        tune = self.out("front")
        os.makedirs(tune, exist_ok=True)
        point = {"params": {"controller.w_tau.0": 0.1}, "metrics": {}}
        points = [  # listed out of order: the line runs by the first one
            dict(point, objectives=[3e-3, 0.2], epsilon=0.2,
                 feasible=True, dominated=False),
            dict(point, objectives=[1e-3, 0.6], epsilon=0.6,
                 feasible=True, dominated=False),
            dict(point, objectives=[2e-3, 0.3], epsilon=0.3,
                 feasible=True, dominated=False),
            dict(point, objectives=[4e-3, 0.5], epsilon=0.5,
                 feasible=True, dominated=True),
            dict(point, objectives=[5e-3, 0.1], epsilon=0.1,
                 feasible=False, dominated=False),
            dict(point, objectives=[None, None], epsilon=0.05,
                 feasible=False, dominated=False),
        ]
        with open(os.path.join(tune, "pareto.json"), "w") as handle:
            json.dump({"objectives": ["p95(rms_error_mean_rad)",
                                      "rms_torque_increment_max_Nm"],
                       "points": points}, handle)
        figures = []
        original = plot_sweeps._save
        plot_sweeps._save = lambda fig, dpi, out: figures.append(fig)
        try:
            code, err = self.run_main(["pareto", tune, "--out",
                                       self.out("p.png")])
        finally:
            plot_sweeps._save = original
        self.assertEqual(code, 0, err)
        (axis,) = figures[0].axes
        lines = {line.get_gid(): line for line in axis.get_lines()}
        self.assertEqual(sorted(lines), ["pareto_dominated", "pareto_front",
                                         "pareto_infeasible"])
        front = lines["pareto_front"]
        self.assertEqual(list(front.get_xdata()), [1e-3, 2e-3, 3e-3])
        self.assertEqual(list(front.get_ydata()), [0.6, 0.3, 0.2])
        self.assertEqual(front.get_linestyle(), "-")
        self.assertEqual(list(lines["pareto_dominated"].get_xdata()), [4e-3])
        self.assertEqual(lines["pareto_dominated"].get_linestyle(), "None")
        self.assertEqual(list(lines["pareto_infeasible"].get_xdata()),
                         [5e-3])
        self.assertEqual(lines["pareto_infeasible"].get_marker(), "x")
        legend = [t.get_text() for t in axis.get_legend().get_texts()]
        self.assertEqual(legend, ["front (feasible, non-dominated): 3",
                                  "dominated: 1",
                                  "infeasible: 1 (+1 without a value)"])
        self.assertEqual(axis.get_xlabel(), "p95(rms_error_mean_rad) [rad]")
        self.assertEqual(axis.get_ylabel(), "rms_torque_increment_max_Nm "
                                            "[N m]")
        self.assertEqual(text_overlaps(figures[0]), [])
        path = self.out("pareto.png")
        code, err = self.run_main(["pareto", tune, "--width-px", "640",
                                   "--height-px", "480", "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_png(path, 640, 480)

    def test_objective_units(self):
        unit = ortholab_plot.objective_unit
        self.assertEqual(unit("windows.recovery.overshoot_pct"), "%")
        self.assertEqual(unit("max(windows.step.settling_time_s)"), "s")
        self.assertEqual(unit("energy_J"), "")
        self.assertEqual(unit("rms_error_mean_rad+0.1*energy_J"), "")
        self.assertEqual(unit("|ah - 8.58|/0.5"), "")

    def test_pareto_bad_input(self):
        bad = self.out("bad_front")
        os.makedirs(bad, exist_ok=True)
        path = self.out("x.png")
        self.assert_bad(["pareto", bad, "--out", path], "pareto.json",
                        "no such file")
        cases = [({"objectives": ["a"], "points": []}, "two objectives"),
                 ({"objectives": ["a", "b"], "points": {}}, "'points'"),
                 ({"objectives": ["a", "b"], "points": [
                     {"objectives": [1]}]}, "points.0.objectives"),
                 ({"objectives": ["a", "b"], "points": [
                     {"objectives": [1, "x"]}]}, "not a number"),
                 ({"objectives": ["a", "b"], "points": [
                     {"objectives": [1, 2], "feasible": "yes"}]},
                  "points.0.feasible")]
        for doc, fragment in cases:
            with open(os.path.join(bad, "pareto.json"), "w") as handle:
                json.dump(doc, handle)
            self.assert_bad(["pareto", bad, "--out", path], fragment)

    def test_force_reference_column_or_value(self):
        path = self.out("force_ref.png")
        code, err = self.run_main(["force", self.run_a, "--reference", "0",
                                   "--out", path])
        self.assertEqual(code, 0, err)
        self.assert_bad(["force", self.run_a, "--reference", "nope",
                         "--out", path], "unknown column 'nope'")

    # -------------------------------------------------------------- errors

    def test_missing_run_folder(self):
        missing = self.out("nope")
        self.assert_bad(["force", missing, "--out", self.out("x.png")],
                        f"plot: {missing}: no such folder")

    def test_missing_trace(self):
        folder = self.out("no_trace")
        os.makedirs(folder, exist_ok=True)
        with open(os.path.join(folder, "result.json"), "w") as handle:
            json.dump({"spec": {}}, handle)
        self.assert_bad(["force", folder, "--signal", "f",
                         "--out", self.out("x.png")],
                        "trace.csv: no such file")

    def test_unknown_signal(self):
        self.assert_bad(["force", self.run_a, "--signal", "nope",
                         "--out", self.out("x.png")],
                        "trace.csv: unknown column 'nope'")

    def test_non_numeric_signal(self):
        self.assert_bad(["force", self.run_a, "--signal", "ctl.note",
                         "--out", self.out("x.png")],
                        "'ctl.note' is not numeric")

    def test_label_count(self):
        self.assert_bad(["force", self.run_a, self.run_b, "--label", "A",
                         "--out", self.out("x.png")], "1 labels for 2 runs")

    def test_line_label_count(self):
        self.assert_bad(["line", self.sweep, self.sweep, "--x",
                         "controller.xi2", "--label", "A",
                         "--out", self.out("x.png")], "1 labels for 2 sweeps")

    def test_line_second_sweep_checked(self):
        self.assert_bad(["line", self.sweep, self.run_a, "--x",
                         "controller.xi2", "--out", self.out("x.png")],
                        "summary.csv: no such file")

    def test_missing_summary(self):
        self.assert_bad(["heatmap", self.run_a, "--x", "a", "--y", "b",
                         "--out", self.out("x.png")],
                        "summary.csv: no such file")

    def test_unknown_path(self):
        self.assert_bad(["heatmap", self.sweep, "--x", "controller.nope",
                         "--y", "controller.xi2", "--out", self.out("x.png")],
                        "summary.csv: unknown column 'controller.nope'")
        self.assert_bad(["line", self.sweep, "--x", "controller.xi2",
                         "--group", "bogus", "--out", self.out("x.png")],
                        "unknown column 'bogus'")

    def test_unknown_metric(self):
        self.assert_bad(["line", self.sweep, "--x", "controller.xi2",
                         "--metric", "nope", "--out", self.out("x.png")],
                        "unknown column 'nope'")

    def test_non_numeric_metric(self):
        self.assert_bad(["heatmap", self.sweep, "--x", "controller.xi2",
                         "--y", "controller.max_speed_mps",
                         "--metric", "signal", "--out", self.out("x.png")],
                        "summary.csv: column 'signal' is not numeric")

    def test_bad_arguments(self):
        self.assert_bad(["heatmap", self.sweep, "--x", "controller.xi2",
                         "--out", self.out("x.png")], "--y")
        self.assert_bad(["line", self.sweep, "--x", "controller.xi2",
                         "--width-px", "wide", "--out", self.out("x.png")],
                        "not an integer")
        self.assert_bad(["pie", "--out", self.out("x.png")], "invalid choice")

    def test_missing_output_folder(self):
        self.assert_bad(["line", self.sweep, "--x", "controller.xi2",
                         "--out", self.out("no/dir/x.png")],
                        "output folder does not exist")


if __name__ == "__main__":
    unittest.main()
