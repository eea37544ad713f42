#!/usr/bin/python3
"""Renders a small `ortholab report` in headless Chromium and checks it.

A few shipped experiments and one small sweep go into a temporary results
folder; the report is written beside them and opened from file:// with
?selftest=1, which makes the page's own script check, after loading, that no
image is broken, that every table-of-contents link names an id of the page
and that sorting a column of numbers reorders its rows both ways; it writes
the outcome into <pre id="selftest">, which --dump-dom prints. At 1280 px
wide it also checks that no two table-of-contents entries' boxes intersect
(the sweeps sit under long folder paths), that each comparison group's
overlay figure (scripts/plot compare) exists and loads (a hand-made robust
tune and front give the "Robust design" section), that the first
figure of every section is visible without unfolding anything, and that
wide tables scroll inside their box instead of running off the page. Script errors
are caught by the page and by Chromium's log. A screenshot is kept as
report_browser.png in the build folder.

Usage: report_browser_test.py SOURCE_DIR BUILD_DIR
Exit 0 pass, 1 fail, 77 when Chromium cannot start (a ctest skip).
"""

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

SKIP = 77
EXPERIMENTS = ("experiments/spring_1dof_impedance.json",
               "experiments/spring_1dof_t1_adaptive.json",
               "experiments/paper_b/tracking_pid.json",
               "experiments/paper_b/tracking_pid_ff.json",
               "experiments/paper_b/drag_pid.json")
SWEEP = "experiments/t1_spring_sweep.json"
# Sweep folders with long paths: their table-of-contents entries wrap.
SWEEP_OUTS = ("sweep_t1",
              "studies/bone_stiffness_and_adaptation_gain/"
              "sweep_over_the_adaptive_impedance_gains_xi1_and_xi2",
              "studies/bone_stiffness_and_adaptation_gain/"
              "sweep_over_the_adaptive_impedance_gains_xi1_and_xi2_again")
WIDTH_PX = 1280


def chromium_binary():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def chromium(binary, args, timeout_s=60):
    """Runs headless Chromium; (exit code, stdout, stderr)."""
    profile = tempfile.mkdtemp(prefix="ortholab-chromium-")
    try:
        proc = subprocess.run(
            [binary, "--headless", "--no-sandbox", "--disable-gpu",
             "--disable-dev-shm-usage", "--no-first-run",
             "--allow-file-access-from-files", "--enable-logging=stderr",
             "--v=0", f"--user-data-dir={profile}"] + args,
            capture_output=True, text=True, timeout=timeout_s)
        return proc.returncode, proc.stdout, proc.stderr
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def run(cmd, cwd):
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True,
                          timeout=120)
    if proc.returncode not in (0,):
        sys.exit(f"FAIL: {' '.join(cmd)} exited {proc.returncode}:\n"
                 f"{proc.stdout}{proc.stderr}")


def build_report(source, build, work):
    results = os.path.join(work, "results")
    bin_ = os.path.join(build, "ortholab")
    for spec in EXPERIMENTS:
        rel = os.path.dirname(os.path.relpath(spec, "experiments"))
        run([bin_, "run", spec, "--trace", "--out",
             os.path.join(results, rel)], source)
    for out in SWEEP_OUTS:
        run([bin_, "sweep", SWEEP, "--out", os.path.join(results, out),
             "--quiet"], source)
    write_robust(os.path.join(results, "robust"))
    page = os.path.join(results, "report.html")
    run([bin_, "report", results, "--out", page], source)
    return page


def write_robust(folder):
    """A robust tune and a front as `ortholab tune` writes them (the files
    the report reads), for the "Robust design" section."""
    tune = os.path.join(folder, "robust_t1_adaptive")
    front = os.path.join(folder, "robust_tracking_mpc_front")
    os.makedirs(tune)
    os.makedirs(front)
    best = {"objective": 4.25, "objective_spec": "ah", "aggregate": "max",
            "params": {"controller.xi1": 120.5, "controller.xi2": 35.0},
            "start": {"objective": 31.6},
            "aggregates": {"mean": 3.1, "max": 4.25, "p95": 4.2,
                           "success": 0.875},
            "constraints": [{"expression":
                             "windows.recovery.overshoot_pct <= 5",
                             "value": 4.5, "bound": 5, "met": True,
                             "margin": 0.5}]}
    with open(os.path.join(tune, "best.json"), "w") as handle:
        json.dump(best, handle)
    with open(os.path.join(tune, "history.csv"), "w") as handle:
        handle.write("eval,controller.xi1,objective\n0,50,31.6\n"
                     "1,120.5,4.25\n")
    points = [{"params": {"controller.w_dtau.0": 10.0 ** -k},
               "objectives": [1e-4 * (k + 1), 0.9 / (k + 1)],
               "epsilon": 0.9 / (k + 1), "feasible": k < 4,
               "dominated": k == 2} for k in range(5)]
    with open(os.path.join(front, "pareto.json"), "w") as handle:
        json.dump({"objectives": ["rms_error_mean_rad",
                                  "rms_torque_increment_max_Nm"],
                   "points": points}, handle)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    source, build = (os.path.abspath(a) for a in sys.argv[1:])
    binary = chromium_binary()
    if binary is None:
        print("SKIP: no chromium on PATH (scripts/setup installs it)")
        return SKIP
    try:
        code, out, err = chromium(binary, ["--dump-dom", "about:blank"], 30)
    except (OSError, subprocess.TimeoutExpired) as e:
        print(f"SKIP: chromium cannot start: {e}")
        return SKIP
    if code != 0 or "<html" not in out:
        last = (err.strip().splitlines() or ["no output"])[-1]
        print(f"SKIP: chromium cannot start (exit {code}): {last}")
        return SKIP

    start = time.monotonic()
    work = tempfile.mkdtemp(prefix="ortholab-report-browser-")
    failures = []
    try:
        page = build_report(source, build, work)
        built_s = time.monotonic() - start
        url = "file://" + page + "?selftest=1"
        code, dom, err = chromium(binary, ["--virtual-time-budget=20000",
                                           f"--window-size={WIDTH_PX},1000",
                                           "--dump-dom", url])
        match = re.search(r'<pre id="selftest">(.*?)</pre>', dom, re.S)
        if code != 0 or not match:
            failures.append(f"no self-test outcome (exit {code}): the page's "
                            f"script did not run; log: {err[-2000:]}")
        else:
            text = (match.group(1).replace("&quot;", '"')
                    .replace("&lt;", "<").replace("&gt;", ">")
                    .replace("&amp;", "&"))
            st = json.loads(text)
            print("self-test:", json.dumps(st))
            if st["errors"]:
                failures.append(f"script errors: {st['errors']}")
            if st["images"] == 0:
                failures.append("the page has no image")
            if st["broken"]:
                failures.append(f"broken images: {st['broken']}")
            if st["toc"] == 0:
                failures.append("no table-of-contents link")
            if st["toc_missing"]:
                failures.append(f"table-of-contents links without a target: "
                                f"{st['toc_missing']}")
            if not st["sorted"] or not st["sorted"]["ok"] or \
                    not st["sorted"]["moved"]:
                failures.append(f"sorting did not reorder rows: "
                                f"{st['sorted']}")
            for key in ("viewport_px", "toc_overlaps", "overlays",
                        "overlays_broken", "first_figures", "wide_tables",
                        "tables_off_page"):
                if key not in st:
                    failures.append(f"the page's self-test has no '{key}'")
                    st[key] = {"sections": 0, "folded": []} \
                        if key == "first_figures" else (
                            0 if key in ("overlays", "wide_tables",
                                         "viewport_px") else [])
            if st["viewport_px"] > WIDTH_PX:
                failures.append(f"the page is {st['viewport_px']} px wide, "
                                f"not {WIDTH_PX}")
            if st["toc_overlaps"]:
                failures.append(f"table-of-contents entries overlap at "
                                f"{st['viewport_px']} px: "
                                f"{st['toc_overlaps'][:5]}")
            # Two groups of like runs (spring_1dof's force, the xMate's q2).
            if st["overlays"] < 2:
                failures.append(f"{st['overlays']} overlay figures, "
                                f"expected one per comparison group (2)")
            if st["overlays_broken"]:
                failures.append(f"overlay figures that do not load: "
                                f"{st['overlays_broken']}")
            first = st["first_figures"]
            if first["sections"] < 3:
                failures.append(f"only {first['sections']} sections have "
                                f"a figure")
            if first["folded"]:
                failures.append(f"sections whose first figure is folded "
                                f"away: {first['folded']}")
            if st["wide_tables"] == 0:
                failures.append("no table wider than its box: the scroll "
                                "check saw nothing to scroll")
            if st["tables_off_page"]:
                failures.append(f"tables outside a scrolling box or past "
                                f"the page: {st['tables_off_page'][:5]}")
            print(f"page height: {st['height_px']} px folded, "
                  f"{st['height_open_px']} px with every block open")
        for line in err.splitlines():
            if "Uncaught" in line or ("CONSOLE" in line and "ERROR" in line):
                failures.append(f"logged: {line.strip()}")
        shot = os.path.join(build, "report_browser.png")
        code, _, err = chromium(binary, ["--window-size=1280,1600",
                                         f"--screenshot={shot}",
                                         "file://" + page])
        if code != 0 or not os.path.isfile(shot) or \
                os.path.getsize(shot) == 0:
            failures.append(f"no screenshot (exit {code}): {err[-500:]}")
        else:
            print(f"screenshot: {shot}")
        print(f"report built in {built_s:.1f} s, checked in "
              f"{time.monotonic() - start - built_s:.1f} s")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
