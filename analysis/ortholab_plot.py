#!/usr/bin/python3
"""Plots for ortholab results: tracking, interaction, paths and sweeps.

Force tracking (paper A), joint tracking, interaction force and
end-effector paths (paper B), sweep heatmaps and sweep lines.

Usage (see analysis/README.md):
    ortholab_plot.py force RUN_DIR [RUN_DIR...] --out f.png
    ortholab_plot.py estimates RUN_DIR [RUN_DIR...] [--tendon bone] --out e.png
    ortholab_plot.py joints RUN_DIR [RUN_DIR...] [--joint SIG=REF] --out j.png
    ortholab_plot.py interaction RUN_DIR [RUN_DIR...] --out i.png
    ortholab_plot.py path RUN_DIR [RUN_DIR...] [--xmin V] ... --out p.png
    ortholab_plot.py heatmap SWEEP_DIR --x PATH --y PATH --out h.png
    ortholab_plot.py line SWEEP_DIR --x PATH [--group PATH] --out l.png
    ortholab_plot.py history TUNE_DIR --out h.png

Bad input ends with one line "plot: <file>: <what>" on stderr, exit code 2.
"""

import argparse
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.colors  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

EXIT_BAD_INPUT = 2
DEFAULT_DPI = 100
AGGREGATORS = ("mean", "min", "max")


class PlotError(Exception):
    """Bad input: reported as 'plot: <file>: <what>'."""

    def __init__(self, where, what):
        super().__init__(f"{where}: {what}")
        self.where = where
        self.what = what


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one PlotError line."""

    def error(self, message):
        raise PlotError(self.prog.split()[-1], message)


# ---------------------------------------------------------------- loading


def _require_dir(path):
    if not os.path.isdir(path):
        raise PlotError(path, "no such folder")


def _read_csv(path):
    """Read a CSV file or raise PlotError."""
    if not os.path.isfile(path):
        raise PlotError(path, "no such file")
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError,
            UnicodeDecodeError) as err:
        raise PlotError(path, f"not a readable CSV ({_first_line(err)})")
    if frame.empty:
        raise PlotError(path, "no data rows")
    return frame


def _read_json(path):
    """Read a JSON object or raise PlotError."""
    if not os.path.isfile(path):
        raise PlotError(path, "no such file")
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
    except (ValueError, UnicodeDecodeError) as err:
        raise PlotError(path, f"not valid JSON ({_first_line(err)})")
    if not isinstance(data, dict):
        raise PlotError(path, "not a JSON object")
    return data


def _first_line(err):
    return str(err).strip().splitlines()[0] if str(err).strip() else "error"


def _column(frame, name, path, known=None):
    """Return a column, or raise PlotError naming the known columns."""
    if name not in frame.columns:
        options = list(known if known is not None else frame.columns)
        shown = ", ".join(options[:12]) + (", ..." if len(options) > 12
                                           else "")
        raise PlotError(path, f"unknown column '{name}' (have: {shown})")
    return frame[name]


def numeric(series, name, path):
    """Convert a column to float; empty cells become NaN.

    Raises PlotError when a non-empty cell is not a number.
    """
    if series.dtype == bool:
        return series.astype(float)
    values = pd.to_numeric(series, errors="coerce")
    bad = values.isna() & series.notna()
    if bad.any():
        example = series[bad].iloc[0]
        raise PlotError(path, f"column '{name}' is not numeric "
                              f"(value '{example}')")
    return values.astype(float)


def load_run(run_dir):
    """Load one run folder: (trace DataFrame, result dict)."""
    _require_dir(run_dir)
    trace_path = os.path.join(run_dir, "trace.csv")
    result = _read_json(os.path.join(run_dir, "result.json"))
    trace = _read_csv(trace_path)
    return trace, result


def _spec(result):
    spec = result.get("spec")
    return spec if isinstance(spec, dict) else {}


def run_name(result, run_dir):
    """Experiment name of a run, falling back to the folder name."""
    name = result.get("experiment") or _spec(result).get("name")
    return str(name) if name else os.path.basename(os.path.normpath(run_dir))


def run_signal(result):
    """The metrics signal of a run's spec (None when absent)."""
    metrics = _spec(result).get("metrics")
    if isinstance(metrics, dict):
        return metrics.get("signal")
    return None


def run_reference(trace, path, given, result):
    """The reference samples: --reference (a column or a number), else the
    spec's metrics.reference, else the column 'ref'."""
    ref = given
    if ref is None:
        metrics = _spec(result).get("metrics")
        ref = metrics.get("reference") if isinstance(metrics, dict) else None
    if ref is None:
        ref = "ref"
    if isinstance(ref, (int, float)) and not isinstance(ref, bool):
        return np.full(len(trace), float(ref))
    try:
        return np.full(len(trace), float(ref))
    except (TypeError, ValueError):
        name = str(ref)
        return numeric(_column(trace, name, path), name, path).to_numpy()


def run_events(result):
    """Environment events as (time_s, note) pairs, sorted by time."""
    env = _spec(result).get("environment")
    events = env.get("events", []) if isinstance(env, dict) else []
    found = []
    for event in events if isinstance(events, list) else []:
        if not isinstance(event, dict):
            continue
        time_s = event.get("time_s")
        if not isinstance(time_s, (int, float)):
            continue
        what = " ".join(str(event[k]) for k in ("name", "field")
                        if event.get(k) is not None)
        if event.get("value") is not None:
            what += f" \u2192 {_fmt(event['value'])}"
        found.append((float(time_s), what.strip() or "event"))
    return sorted(found)


def load_summary(sweep_dir, with_failed=False):
    """Load DIR/summary.csv; returns (ok rows, path, swept column names),
    and with with_failed also the rows whose status is not ok."""
    _require_dir(sweep_dir)
    path = os.path.join(sweep_dir, "summary.csv")
    frame = _read_csv(path)
    cols = list(frame.columns)
    swept = []
    if "id" in cols and "status" in cols:
        swept = cols[cols.index("id") + 1:cols.index("status")]
    failed = frame.iloc[0:0]
    if "status" in frame.columns:
        ok = frame["status"].astype(str) == "ok"
        failed = frame[~ok]
        frame = frame[ok]
        if frame.empty and not with_failed:
            raise PlotError(path, "no rows with status ok")
    if with_failed:
        return frame, path, swept, failed
    return frame, path, swept


# ------------------------------------------------------------ aggregation


def _sort_key(value):
    try:
        return (0, float(value), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(value))


def _fmt(value):
    if isinstance(value, (float, np.floating)):
        if math.isnan(value):
            return "nan"
        return f"{value:.4g}"
    return str(value)


def aggregate_grid(frame, x, y, metric, agg="mean"):
    """Aggregate a metric over the (x, y) grid of a summary frame.

    Returns (x values, y values, 2-D array indexed [y][x]). Duplicated
    (x, y) rows are combined with agg (mean, min or max, NaN skipped);
    a cell with no finite value is NaN.
    """
    if agg not in AGGREGATORS:
        raise ValueError(f"unknown aggregation '{agg}'")
    xs = sorted(frame[x].dropna().unique(), key=_sort_key)
    ys = sorted(frame[y].dropna().unique(), key=_sort_key)
    grid = np.full((len(ys), len(xs)), np.nan)
    grouped = frame.groupby([y, x])[metric].agg(agg)
    for (yv, xv), value in grouped.items():
        grid[ys.index(yv), xs.index(xv)] = value
    return xs, ys, grid


def aggregate_line(frame, x, metric, agg="mean"):
    """Aggregate a metric per x value; returns sorted (xs, values)."""
    if agg not in AGGREGATORS:
        raise ValueError(f"unknown aggregation '{agg}'")
    grouped = frame.groupby(x)[metric].agg(agg).sort_index()
    return grouped.index.to_numpy(dtype=float), grouped.to_numpy(dtype=float)


# ---------------------------------------------------------------- figures


def _figure(args, **kwargs):
    dpi = DEFAULT_DPI
    fig = plt.figure(figsize=(args.width_px / dpi, args.height_px / dpi),
                     dpi=dpi, layout="constrained", **kwargs)
    return fig, dpi


def _save(fig, dpi, out):
    try:
        fig.savefig(out, dpi=dpi, format="png")
    except OSError as err:
        raise PlotError(out, f"cannot write ({err.strerror or err})")
    finally:
        plt.close(fig)


def plot_force(args):
    """Reference and force of each run (top) and their errors (bottom)."""
    if args.label and len(args.label) != len(args.runs):
        raise PlotError("--label", f"{len(args.label)} labels for "
                                   f"{len(args.runs)} runs")
    runs = []
    for index, run_dir in enumerate(args.runs):
        trace, result = load_run(run_dir)
        trace_path = os.path.join(run_dir, "trace.csv")
        signal = args.signal or run_signal(result)
        if not signal:
            raise PlotError(os.path.join(run_dir, "result.json"),
                            "no spec.metrics.signal; pass --signal")
        t = numeric(_column(trace, "t", trace_path), "t", trace_path)
        ref = run_reference(trace, trace_path, args.reference, result)
        force = numeric(_column(trace, signal, trace_path), signal,
                        trace_path)
        label = args.label[index] if args.label else run_name(result,
                                                              run_dir)
        runs.append((label, signal, t.to_numpy(), ref,
                     force.to_numpy(), run_events(result)))

    fig, dpi = _figure(args)
    top, bottom = fig.subplots(2, 1, sharex=True,
                               gridspec_kw={"height_ratios": [2, 1]})
    _, _, t0, ref0, _, _ = runs[0]
    top.plot(t0, ref0, color="black", linestyle="--", linewidth=1.5,
             label="reference")
    signals = sorted({run[1] for run in runs})
    for label, _signal, t, ref, force, _ in runs:
        line, = top.plot(t, force, linewidth=1.2, label=label)
        bottom.plot(t, force - ref, linewidth=1.0, color=line.get_color(),
                    label=label)
    bottom.axhline(0.0, color="black", linewidth=0.8)

    events = {}
    for run in runs:
        for time_s, note in run[5]:
            events.setdefault(time_s, note)
    for time_s, note in sorted(events.items()):
        for axis in (top, bottom):
            axis.axvline(time_s, color="grey", linestyle="--", linewidth=1.2)
        top.annotate(note, xy=(time_s, 1.0),
                     xycoords=("data", "axes fraction"),
                     xytext=(3, -3), textcoords="offset points",
                     ha="left", va="top", fontsize=8, color="dimgrey")

    top.set_ylabel(f"{', '.join(signals)} [N]")
    top.set_title("Force tracking")
    top.legend(loc="lower right", fontsize=9)
    top.grid(True, alpha=0.3)
    bottom.set_ylabel("error (signal \u2212 ref) [N]")
    bottom.set_xlabel("t [s]")
    bottom.grid(True, alpha=0.3)
    bottom.set_xlim(min(r[2][0] for r in runs), max(r[2][-1] for r in runs))
    _save(fig, dpi, args.out)


# ------------------------------------------------- paper A bone estimates

ESTIMATE_FIELDS = (("stiffness", "ke_hat_Npm"), ("spring_length", "xe_hat_m"))


def true_bone(result, tendon):
    """The true bone of a run's resolved spec, as step functions.

    Returns {"stiffness": [(t, value), ...], "spring_length": [...]}: the
    environment.initial setting of the tendon's field at t = 0 (when the
    spec sets it), then every environment event on it in time order. A
    field the spec never sets maps to [] (the model's own value is not in
    the result).
    """
    env = _spec(result).get("environment")
    env = env if isinstance(env, dict) else {}
    steps = {field: [] for field, _ in ESTIMATE_FIELDS}

    def matches(setting):
        return (isinstance(setting, dict) and setting.get("element") == "tendon"
                and setting.get("name") == tendon
                and setting.get("field") in steps
                and isinstance(setting.get("value"), (int, float)))

    initial = env.get("initial")
    for setting in initial if isinstance(initial, list) else []:
        if matches(setting):
            steps[setting["field"]] = [(0.0, float(setting["value"]))]
    events = env.get("events")
    timed = []
    for order, event in enumerate(events if isinstance(events, list) else []):
        if matches(event) and isinstance(event.get("time_s"), (int, float)):
            timed.append((float(event["time_s"]), order, event))
    for time_s, _, event in sorted(timed):
        steps[event["field"]].append((time_s, float(event["value"])))
    return steps


def step_series(steps, t_end):
    """(times, values) drawing a held step function up to t_end."""
    times, values = [], []
    for index, (time_s, value) in enumerate(steps):
        stop = steps[index + 1][0] if index + 1 < len(steps) else t_end
        times += [time_s, stop]
        values += [value, value]
    return np.array(times), np.array(values)


def plot_estimates(args):
    """Bone estimates k~_e, x~_e of each run against the true bone."""
    labels = _labels(args)
    runs = []
    for index, run_dir in enumerate(args.runs):
        trace, result = load_run(run_dir)
        trace_path = os.path.join(run_dir, "trace.csv")
        t = _trace_series(trace, "t", trace_path)
        series = [_trace_series(trace, f"{args.prefix}.{column}", trace_path)
                  for _, column in ESTIMATE_FIELDS]
        label = labels[index] if labels else run_name(result, run_dir)
        runs.append((label, t, series, true_bone(result, args.tendon)))

    fig, dpi = _figure(args)
    axes = fig.subplots(2, 1, sharex=True)
    scales = (1.0, 1000.0)  # N/m as is; m shown in mm
    units = ("k_e [N/m]", "x_e [mm]")
    truths = {}
    for label, t, series, truth in runs:
        for row, (field, _) in enumerate(ESTIMATE_FIELDS):
            line, = axes[row].plot(t, series[row] * scales[row],
                                   linewidth=1.2, label=f"{label} estimate")
            if truth[field]:
                key = (row, tuple(truth[field]))
                truths.setdefault(key, (t[-1], line.get_color()))
    for (row, steps), (t_end, _) in sorted(truths.items()):
        times, values = step_series(list(steps), t_end)
        axes[row].plot(times, values * scales[row], color="black",
                       linestyle="--", linewidth=1.5,
                       label=f"true {args.tendon}")
    for row, axis in enumerate(axes):
        axis.set_ylabel(units[row])
        axis.grid(True, alpha=0.3)
        handles, names = axis.get_legend_handles_labels()
        unique = dict(zip(names, handles))
        axis.legend(unique.values(), unique.keys(), loc="best", fontsize=8)
    axes[0].set_title(f"Bone estimates against the true {args.tendon}")
    axes[1].set_xlabel("t [s]")
    axes[1].set_xlim(min(r[1][0] for r in runs), max(r[1][-1] for r in runs))
    _save(fig, dpi, args.out)


# ------------------------------------------------------- paper B figures


def _labels(args):
    if args.label and len(args.label) != len(args.runs):
        raise PlotError("--label", f"{len(args.label)} labels for "
                                   f"{len(args.runs)} runs")
    return args.label


def _controller(result):
    """spec.controller and, for an admittance run, its inner controller."""
    ctl = _spec(result).get("controller")
    ctl = ctl if isinstance(ctl, dict) else {}
    inner = ctl.get("inner")
    return ctl, (inner if isinstance(inner, dict) else {})


def _trace_series(trace, name, path):
    return numeric(_column(trace, name, path), name, path).to_numpy()


def parse_joint(text):
    """'q2=ref_0' -> ('q2', 'ref_0'); raises PlotError otherwise."""
    signal, sep, ref = text.partition("=")
    if not sep or not signal.strip() or not ref.strip():
        raise PlotError("--joint", f"expected SIGNAL=REFCOL, got '{text}'")
    return signal.strip(), ref.strip()


def default_joints(result, columns, result_path):
    """(signal, reference column) pairs of a joint tracking run.

    The signals are spec.controller.position_signals (or the inner
    controller's), paired in order with ref_0..ref_{m-1}; a single joint
    may use a plain 'ref' column.
    """
    ctl, inner = _controller(result)
    signals = ctl.get("position_signals") or inner.get("position_signals")
    if not isinstance(signals, list) or not signals:
        raise PlotError(result_path, "no spec.controller.position_signals; "
                                     "pass --joint SIGNAL=REFCOL")
    if len(signals) == 1 and "ref" in columns and "ref_0" not in columns:
        return [(str(signals[0]), "ref")]
    return [(str(sig), f"ref_{i}") for i, sig in enumerate(signals)]


def reference_velocity(t, ref, columns, trace, ref_col, m, path):
    """The reference's velocity: its xi_d channel ref_{i+m} when present,
    else the reference's numerical derivative."""
    if ref_col.startswith("ref_") and ref_col[4:].isdigit():
        vel_col = f"ref_{int(ref_col[4:]) + m}"
        if vel_col in columns:
            return _trace_series(trace, vel_col, path)
    if len(t) < 2:
        return np.zeros_like(ref)
    return np.gradient(ref, t)


def reversal_times(t, velocity):
    """Times where the velocity changes sign (zeros are skipped over)."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(velocity, dtype=float)
    keep = np.isfinite(v) & (v != 0.0)
    t, v = t[keep], v[keep]
    flips = np.nonzero(np.sign(v[1:]) != np.sign(v[:-1]))[0]
    return [float((t[i] + t[i + 1]) / 2) for i in flips]


def plot_joints(args):
    """Per joint: reference and each run's angle (top, with a zoom around
    the first reversal of the reference) and the error (bottom)."""
    labels = _labels(args)
    overrides = [parse_joint(text) for text in args.joint]
    runs = []
    for index, run_dir in enumerate(args.runs):
        trace, result = load_run(run_dir)
        trace_path = os.path.join(run_dir, "trace.csv")
        columns = list(trace.columns)
        pairs = overrides or default_joints(
            result, columns, os.path.join(run_dir, "result.json"))
        t = _trace_series(trace, "t", trace_path)
        joints = []
        for signal, ref_col in pairs:
            q = _trace_series(trace, signal, trace_path)
            ref = _trace_series(trace, ref_col, trace_path)
            vel = reference_velocity(t, ref, columns, trace, ref_col,
                                     len(pairs), trace_path)
            joints.append((signal, ref_col, q, ref, vel))
        label = labels[index] if labels else run_name(result, run_dir)
        runs.append((label, t, joints))
    count = len(runs[0][2])
    for run_dir, (_, _, joints) in zip(args.runs[1:], runs[1:]):
        if len(joints) != count:
            raise PlotError(run_dir, f"{len(joints)} joints, the first run "
                                     f"has {count}; pass --joint")

    fig, dpi = _figure(args)
    axes = fig.subplots(2, count, sharex="col", squeeze=False,
                        gridspec_kw={"height_ratios": [2, 1]})
    t0 = runs[0][1]
    for j in range(count):
        top, bottom = axes[0, j], axes[1, j]
        signal, ref_col, _, ref0, vel0 = runs[0][2][j]
        top.plot(t0, ref0, color="black", linestyle="--", linewidth=1.5,
                 label=f"reference ({ref_col})")
        colors = []
        for label, t, joints in runs:
            sig, _, q, ref, _ = joints[j]
            line, = top.plot(t, q, linewidth=1.2, label=label)
            colors.append(line.get_color())
            bottom.plot(t, q - ref, linewidth=1.0, color=line.get_color(),
                        label=label)
        bottom.axhline(0.0, color="black", linewidth=0.8)
        for k, band in enumerate(args.band):
            style = ("--", ":", "-.")[k % 3]
            for sign in (1.0, -1.0):
                bottom.axhline(sign * band, color="red", linestyle=style,
                               linewidth=0.9,
                               label=(f"±{_fmt(band)} rad"
                                      if sign > 0 else None))
        flips = reversal_times(t0, vel0)
        for time_s in flips:
            bottom.axvline(time_s, color="grey", linestyle=":",
                           linewidth=0.9)
        if flips and not args.no_zoom:
            _zoom_inset(top, flips[0], args.zoom, runs, j, colors)
        names = sorted({run[2][j][0] for run in runs})
        top.set_title(f"{', '.join(names)}")
        top.set_ylabel("angle [rad]")
        top.grid(True, alpha=0.3)
        bottom.set_ylabel("error (q − ref) [rad]")
        bottom.set_xlabel("t [s]")
        bottom.grid(True, alpha=0.3)
        bottom.set_xlim(min(r[1][0] for r in runs),
                        max(r[1][-1] for r in runs))
        if j == 0:
            top.legend(loc="upper left", fontsize=8)
            if args.band:
                bottom.legend(loc="upper left", fontsize=8)
    fig.suptitle("Joint tracking")
    _save(fig, dpi, args.out)


def _zoom_inset(axis, time_s, half_width, runs, j, colors):
    """A small inset of the angle panel around time_s (reversal)."""
    if half_width is None:
        span = max(r[1][-1] for r in runs) - min(r[1][0] for r in runs)
        half_width = 0.05 * span if span > 0 else 0.05
    lo, hi = time_s - half_width, time_s + half_width
    inset = axis.inset_axes([0.62, 0.06, 0.36, 0.36])
    values = []
    first_t = runs[0][1]
    ref0 = runs[0][2][j][3]
    window = (first_t >= lo) & (first_t <= hi)
    inset.plot(first_t[window], ref0[window], color="black", linestyle="--",
               linewidth=1.2)
    values.append(ref0[window])
    for (_, t, joints), color in zip(runs, colors):
        q = joints[j][2]
        window = (t >= lo) & (t <= hi)
        inset.plot(t[window], q[window], color=color, linewidth=1.0)
        values.append(q[window])
    finite = np.concatenate(values) if values else np.array([])
    finite = finite[np.isfinite(finite)]
    inset.set_xlim(lo, hi)
    if finite.size:
        pad = max(1e-9, 0.1 * (finite.max() - finite.min()))
        inset.set_ylim(finite.min() - pad, finite.max() + pad)
    inset.set_title(f"reversal t = {_fmt(time_s)} s", fontsize=7)
    inset.tick_params(labelsize=6)
    inset.grid(True, alpha=0.3)
    axis.indicate_inset_zoom(inset, edgecolor="dimgrey")


def mean_value(values):
    """Mean of the finite samples of a trace column (NaN if none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def mean_label(label, mean, unit="N"):
    """Legend entry of a run: 'pid3 (mean 6.29 N)'."""
    return f"{label} (mean {mean:.2f} {unit})" if math.isfinite(mean) else (
        f"{label} (mean n/a)")


def plot_interaction(args):
    """Interaction force of each run against time, with its mean."""
    labels = _labels(args)
    runs = []
    for index, run_dir in enumerate(args.runs):
        trace, result = load_run(run_dir)
        trace_path = os.path.join(run_dir, "trace.csv")
        t = _trace_series(trace, "t", trace_path)
        force = _trace_series(trace, args.signal, trace_path)
        label = labels[index] if labels else run_name(result, run_dir)
        runs.append((label, t, force))
    fig, dpi = _figure(args)
    axis = fig.subplots()
    for label, t, force in runs:
        mean = mean_value(force)
        line, = axis.plot(t, force, linewidth=1.2,
                          label=mean_label(label, mean))
        if math.isfinite(mean):
            axis.axhline(mean, color=line.get_color(), linestyle="--",
                         linewidth=1.0)
    axis.set_xlim(min(r[1][0] for r in runs), max(r[1][-1] for r in runs))
    axis.set_xlabel("t [s]")
    axis.set_ylabel(f"{args.signal} [N]")
    axis.set_title("Interaction force (dashed: mean)")
    axis.grid(True, alpha=0.3)
    axis.legend(loc="upper right", fontsize=9)
    _save(fig, dpi, args.out)


def _axis_letter(column):
    """'ee_pos_x' -> 'x' (None when the name has no _x/_y/_z suffix)."""
    if len(column) > 2 and column[-2] == "_" and column[-1] in "xyz":
        return column[-1]
    return None


def spec_limits(result, axis_letter):
    """(min, max) of the mpc's output bound on one axis, None where absent.

    Reads output_axes with output_min_m/output_max_m (or output_min/
    output_max) from spec.controller, or from spec.controller.inner for an
    admittance run.
    """
    lo = hi = None
    if axis_letter is None:
        return lo, hi
    for ctl in _controller(result):
        axes = ctl.get("output_axes")
        if not isinstance(axes, list) or axis_letter not in axes:
            continue
        i = axes.index(axis_letter)
        mins = ctl.get("output_min_m", ctl.get("output_min"))
        maxs = ctl.get("output_max_m", ctl.get("output_max"))
        if isinstance(mins, list) and i < len(mins) and isinstance(
                mins[i], (int, float)):
            lo = float(mins[i])
        if isinstance(maxs, list) and i < len(maxs) and isinstance(
                maxs[i], (int, float)):
            hi = float(maxs[i])
        break
    return lo, hi


def path_limits(args, results):
    """{'xmin': v or None, ...}: command line first, else the first run's
    spec that bounds the axis."""
    limits = {}
    for name, column in (("x", args.x), ("y", args.y)):
        found = (None, None)
        for result in results:
            lo, hi = spec_limits(result, _axis_letter(column))
            if lo is not None or hi is not None:
                found = (lo, hi)
                break
        given = (getattr(args, f"{name}min"), getattr(args, f"{name}max"))
        limits[f"{name}min"] = given[0] if given[0] is not None else found[0]
        limits[f"{name}max"] = given[1] if given[1] is not None else found[1]
    return limits


def constraint_label(column, lower, value):
    """'x >= 0.45 m' (the column's axis letter, else its name)."""
    name = _axis_letter(column) or column
    return f"{name} {'>=' if lower else '<='} {_fmt(value)} m"


def plot_path(args):
    """End-effector path in a plane with the constraint lines."""
    labels = _labels(args)
    runs, results = [], []
    for index, run_dir in enumerate(args.runs):
        trace, result = load_run(run_dir)
        trace_path = os.path.join(run_dir, "trace.csv")
        x = _trace_series(trace, args.x, trace_path)
        y = _trace_series(trace, args.y, trace_path)
        hand = None
        lx, ly = _axis_letter(args.x), _axis_letter(args.y)
        if lx and ly:
            hx, hy = f"{args.intention}_{lx}", f"{args.intention}_{ly}"
            if hx in trace.columns and hy in trace.columns:
                hand = (_trace_series(trace, hx, trace_path),
                        _trace_series(trace, hy, trace_path))
        label = labels[index] if labels else run_name(result, run_dir)
        runs.append((label, x, y, hand))
        results.append(result)
    limits = path_limits(args, results)

    fig, dpi = _figure(args)
    axis = fig.subplots()
    for label, x, y, hand in runs:
        line, = axis.plot(x, y, linewidth=1.4, label=f"{label}: end effector")
        axis.plot(x[:1], y[:1], marker="o", color=line.get_color())
        if hand is not None:
            axis.plot(hand[0], hand[1], linewidth=1.0, linestyle=":",
                      color=line.get_color(), label=f"{label}: intention")
    axis.set_aspect("equal", adjustable="datalim")
    for key, value in limits.items():
        if value is None:
            continue
        text = constraint_label(args.x if key.startswith("x") else args.y,
                                key.endswith("min"), value)
        if key.startswith("x"):
            axis.axvline(value, color="red", linestyle="--", linewidth=1.3,
                         label=text)
        else:
            axis.axhline(value, color="red", linestyle="-.", linewidth=1.3,
                         label=text)
    axis.set_xlabel(f"{args.x} [m]")
    axis.set_ylabel(f"{args.y} [m]")
    axis.set_title("End-effector path (o: start; red: constraints)")
    axis.grid(True, alpha=0.3)
    axis.legend(loc="best", fontsize=8)
    _save(fig, dpi, args.out)


def _sweep_columns(frame, path, swept, names):
    for name in names:
        _column(frame, name, path, known=swept or None)


def failed_cells(failed, x, y, xs, ys):
    """{(row, col): 'status' or 'error, diverged'} of the (x, y) cells that
    have variants that did not end ok."""
    cells = {}
    for _, row in failed.iterrows():
        xv, yv = row[x], row[y]
        if xv in xs and yv in ys:
            key = (ys.index(yv), xs.index(xv))
            cells.setdefault(key, set()).add(str(row["status"]))
    return {k: ", ".join(sorted(v)) for k, v in cells.items()}


def use_log_scale(values, forced):
    """Log colours when asked, or when the finite values are positive and
    span more than two decades."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    if forced:
        return True
    return bool(finite.size and finite.min() > 0
                and finite.max() / finite.min() > 100.0)


def best_cells(grid, best):
    """Every (row, col) holding the best value, ties included."""
    finite = grid[np.isfinite(grid)]
    if not finite.size:
        return []
    target = finite.min() if best == "min" else finite.max()
    return [tuple(int(i) for i in rc) for rc in np.argwhere(grid == target)]


def plot_heatmap(args):
    """Metric over two swept parameters, one annotated cell per pair."""
    frame, path, swept, failed = load_summary(args.sweep, with_failed=True)
    _sweep_columns(frame, path, swept, [args.x, args.y])
    _column(frame, args.metric, path)
    frame = frame.copy()
    frame[args.metric] = numeric(frame[args.metric], args.metric, path)
    all_rows = pd.concat([frame, failed])
    xs = sorted(all_rows[args.x].dropna().unique(), key=_sort_key)
    ys = sorted(all_rows[args.y].dropna().unique(), key=_sort_key)
    grid = np.full((len(ys), len(xs)), np.nan)
    if not frame.empty:
        gx, gy, g = aggregate_grid(frame, args.x, args.y, args.metric,
                                   args.agg)
        for r, yv in enumerate(gy):
            for c, xv in enumerate(gx):
                grid[ys.index(yv), xs.index(xv)] = g[r, c]
    log = use_log_scale(grid, args.log)
    if log and (grid[np.isfinite(grid)] <= 0).any():
        raise PlotError(path, f"--log needs positive '{args.metric}' values")
    failures = failed_cells(failed, args.x, args.y, xs, ys)

    fig, dpi = _figure(args)
    axis = fig.subplots()
    cmap = plt.get_cmap("viridis_r" if args.best == "min" else "viridis")
    cmap = cmap.copy()
    cmap.set_bad("lightgrey")
    masked = np.ma.masked_invalid(grid)
    finite = grid[np.isfinite(grid)]
    norm = None
    if log and finite.size:
        norm = matplotlib.colors.LogNorm(vmin=finite.min(), vmax=finite.max())
    image = axis.imshow(masked, cmap=cmap, aspect="auto", origin="lower",
                        norm=norm)
    colorbar = fig.colorbar(image, ax=axis)
    colorbar.set_label(f"{args.metric} ({args.agg})"
                       + (", log scale" if log else ""))

    if finite.size:
        lo, hi = finite.min(), finite.max()
        mid = math.sqrt(lo * hi) if log else (lo + hi) / 2
    else:
        mid = 0.0
    for row in range(len(ys)):
        for col in range(len(xs)):
            value = grid[row, col]
            status = failures.get((row, col))
            if np.isnan(value):
                text, color = (status or "no value"), "black"
            else:
                text = _fmt(value) + (f"\n(+{status})" if status else "")
                dark = value > mid if args.best == "min" else value < mid
                color = "white" if dark else "black"
            axis.text(col, row, text, ha="center", va="center",
                      fontsize=9, color=color)
    for row, col in best_cells(grid, args.best):
        axis.add_patch(Rectangle((col - 0.5, row - 0.5), 1, 1, fill=False,
                                 edgecolor="red", linewidth=3))
    axis.set_xticks(range(len(xs)), [_fmt(v) for v in xs])
    axis.set_yticks(range(len(ys)), [_fmt(v) for v in ys])
    axis.set_xlabel(args.x)
    axis.set_ylabel(args.y)
    axis.set_title(f"{args.metric} ({args.agg}); best ({args.best}) "
                   f"outlined; grey: no ok variant (its status)")
    _save(fig, dpi, args.out)


def plot_line(args):
    """Metric(s) against one swept parameter, one line per group value and
    per sweep (several sweeps over the same parameter share the axes)."""
    metrics = args.metric or ["ah"]
    sweeps = args.sweep if isinstance(args.sweep, list) else [args.sweep]
    if args.label and len(args.label) != len(sweeps):
        raise PlotError("--label", f"{len(args.label)} labels for "
                                   f"{len(sweeps)} sweeps")
    if len(sweeps) > 1:
        labels = args.label or [os.path.basename(os.path.normpath(s))
                                for s in sweeps]
    else:
        labels = args.label or [None]
    frames, failures = [], []
    for sweep in sweeps:
        frame, path, swept, failed = load_summary(sweep, with_failed=True)
        _sweep_columns(frame, path, swept, [args.x] + ([args.group]
                                                       if args.group else []))
        frame = frame.copy()
        frame[args.x] = numeric(frame[args.x], args.x, path)
        for metric in metrics:
            _column(frame, metric, path)
            frame[metric] = numeric(frame[metric], metric, path)
        failed = failed.copy()
        failed[args.x] = numeric(failed[args.x], args.x, path)
        if args.logx and (pd.concat([frame[args.x], failed[args.x]])
                          <= 0).any():
            raise PlotError(path, f"--logx needs positive '{args.x}' values")
        frames.append(frame)
        failures.append(failed)

    fig, dpi = _figure(args)
    axis = fig.subplots()
    markers = "osD^vP*X"
    index = 0
    for sweep_label, frame in zip(labels, frames):
        if args.group:
            groups = sorted(frame[args.group].dropna().unique(),
                            key=_sort_key)
            parts = [(g, frame[frame[args.group] == g]) for g in groups]
        else:
            parts = [(None, frame)]
        for metric in metrics:
            for group, part in parts:
                xs, values = aggregate_line(part, args.x, metric, args.agg)
                names = [sweep_label] if sweep_label else []
                if len(metrics) > 1 or (group is None and not sweep_label):
                    names.append(metric)
                if group is not None:
                    names.append(f"{args.group}={_fmt(group)}")
                axis.plot(xs, values, marker=markers[index % len(markers)],
                          linewidth=1.5, label=", ".join(names))
                index += 1
    # Variants that did not end ok: a cross on the x axis, with the status.
    drawn = False
    for sweep_label, failed in zip(labels, failures):
        for status, part in failed.groupby(failed["status"].astype(str)):
            xs = part[args.x].dropna().to_numpy(dtype=float)
            name = f"{sweep_label}: {status}" if sweep_label else status
            axis.plot(xs, np.zeros_like(xs), linestyle="none", marker="x",
                      markersize=9, color="red", clip_on=False,
                      transform=axis.get_xaxis_transform(),
                      label=f"{name} ({len(xs)} variant(s), no value)")
            drawn = True
    if args.logx:
        axis.set_xscale("log")
    ticks = sorted(pd.concat([f[args.x] for f in frames + failures])
                   .dropna().unique())
    if len(ticks) <= 12:
        axis.set_xticks(ticks, [_fmt(v) for v in ticks])
        axis.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    axis.set_xlabel(args.x)
    axis.set_ylabel(metrics[0] if len(metrics) == 1 else "value")
    axis.set_title(f"{', '.join(metrics)} vs {args.x}"
                   + (f" ({args.agg} of duplicates)" if args.agg != "mean"
                      else ""))
    axis.grid(True, which="both", alpha=0.3)
    if index > 1 or args.group or drawn:
        axis.legend(fontsize=9)
    _save(fig, dpi, args.out)


def plot_history(args):
    """A tuning's objective per evaluation and the best so far."""
    _require_dir(args.tune)
    path = os.path.join(args.tune, "history.csv")
    frame = _read_csv(path)
    evals = numeric(_column(frame, "eval", path), "eval", path).to_numpy()
    objective = numeric(_column(frame, "objective", path), "objective",
                        path).to_numpy()
    best = np.fmin.accumulate(np.where(np.isfinite(objective), objective,
                                       np.inf))
    fig, dpi = _figure(args)
    axis = fig.subplots()
    axis.plot(evals, objective, linestyle="none", marker="o", markersize=4,
              label="objective")
    axis.step(evals, np.where(np.isfinite(best), best, np.nan), where="post",
              color="black", linewidth=1.5, label="best so far")
    if use_log_scale(objective, False):
        axis.set_yscale("log")
    axis.set_xlabel("evaluation")
    axis.set_ylabel("objective")
    axis.set_title(f"Tuning history ({len(evals)} evaluations)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=9)
    _save(fig, dpi, args.out)


# -------------------------------------------------------------------- CLI


def _positive(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: '{text}'")
    if value <= 0 or value > 20000:
        raise argparse.ArgumentTypeError(f"out of range: {value}")
    return value


def _finite(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: '{text}'")
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not finite: '{text}'")
    return value


def _finite_positive(text):
    value = _finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"not positive: '{text}'")
    return value


def build_parser():
    """The argument parser of all plot kinds."""
    parser = _Parser(prog="plot", description=__doc__.splitlines()[0])
    kinds = parser.add_subparsers(dest="kind", required=True,
                                  parser_class=_Parser)

    def common(sub):
        sub.add_argument("--out", required=True, help="output PNG file")
        sub.add_argument("--width-px", type=_positive, default=1200)
        sub.add_argument("--height-px", type=_positive, default=800)

    force = kinds.add_parser("force", help="force tracking of runs")
    force.add_argument("runs", nargs="+", metavar="RUN_DIR")
    force.add_argument("--signal", help="trace column (default: the "
                                        "spec's metrics.signal)")
    force.add_argument("--reference", metavar="COL|VALUE",
                       help="reference column or constant (default: the "
                            "spec's metrics.reference, else 'ref')")
    force.add_argument("--label", action="append", default=[],
                       help="legend name, once per run")
    common(force)

    est = kinds.add_parser("estimates",
                           help="adaptive bone estimates vs the true bone")
    est.add_argument("runs", nargs="+", metavar="RUN_DIR")
    est.add_argument("--prefix", default="adaptive_impedance",
                     help="controller prefix of the trace columns "
                          "PREFIX.ke_hat_Npm, PREFIX.xe_hat_m")
    est.add_argument("--tendon", default="bone",
                     help="tendon whose stiffness and spring_length are "
                          "the true bone (default bone)")
    est.add_argument("--label", action="append", default=[],
                     help="legend name, once per run")
    common(est)

    joints = kinds.add_parser("joints", help="joint tracking of runs")
    joints.add_argument("runs", nargs="+", metavar="RUN_DIR")
    joints.add_argument("--joint", action="append", default=[],
                        metavar="SIGNAL=REFCOL",
                        help="a joint's trace column and its reference "
                             "column, repeatable (default: the spec's "
                             "controller.position_signals with ref_0...)")
    joints.add_argument("--band", action="append", default=[],
                        type=_finite_positive, metavar="RAD",
                        help="draw +-RAD lines on the error panels, "
                             "repeatable")
    joints.add_argument("--zoom", type=_finite_positive, metavar="S",
                        help="half width of the reversal inset (default 5%% "
                             "of the run)")
    joints.add_argument("--no-zoom", action="store_true",
                        help="no reversal inset")
    joints.add_argument("--label", action="append", default=[],
                        help="legend name, once per run")
    common(joints)

    inter = kinds.add_parser("interaction",
                             help="interaction force of runs")
    inter.add_argument("runs", nargs="+", metavar="RUN_DIR")
    inter.add_argument("--signal", default="hand_force",
                       help="trace column (default hand_force)")
    inter.add_argument("--label", action="append", default=[],
                       help="legend name, once per run")
    common(inter)

    path = kinds.add_parser("path", help="end-effector path in a plane")
    path.add_argument("runs", nargs="+", metavar="RUN_DIR")
    path.add_argument("--x", default="ee_pos_x")
    path.add_argument("--y", default="ee_pos_y")
    path.add_argument("--intention", default="intention_pos",
                      help="prefix of the intention point's columns "
                           "(drawn when PREFIX_x/_y exist)")
    for bound in ("xmin", "xmax", "ymin", "ymax"):
        path.add_argument(f"--{bound}", type=_finite, metavar="V",
                          help="constraint line (default: the spec's "
                               "output_min_m/output_max_m)")
    path.add_argument("--label", action="append", default=[],
                      help="legend name, once per run")
    common(path)

    heat = kinds.add_parser("heatmap", help="metric over two parameters")
    heat.add_argument("sweep", metavar="SWEEP_DIR")
    heat.add_argument("--x", required=True)
    heat.add_argument("--y", required=True)
    heat.add_argument("--metric", default="ah")
    heat.add_argument("--agg", choices=AGGREGATORS, default="mean")
    heat.add_argument("--best", choices=("min", "max"), default="min",
                      help="which extreme is outlined (default min)")
    heat.add_argument("--log", action="store_true",
                      help="log colour scale (automatic when the values "
                           "span more than two decades)")
    common(heat)

    line = kinds.add_parser("line", help="metric vs one parameter")
    line.add_argument("sweep", nargs="+", metavar="SWEEP_DIR")
    line.add_argument("--x", required=True)
    line.add_argument("--metric", action="append", default=[])
    line.add_argument("--group")
    line.add_argument("--agg", choices=AGGREGATORS, default="mean")
    line.add_argument("--logx", action="store_true")
    line.add_argument("--label", action="append", default=[],
                      help="legend name of each sweep, in order")
    common(line)

    hist = kinds.add_parser("history", help="a tuning's objective history")
    hist.add_argument("tune", metavar="TUNE_DIR")
    common(hist)
    return parser


PLOTTERS = {"force": plot_force, "estimates": plot_estimates,
            "joints": plot_joints,
            "interaction": plot_interaction, "path": plot_path,
            "heatmap": plot_heatmap, "line": plot_line,
            "history": plot_history}


def main(argv=None):
    """Run the CLI; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        out_dir = os.path.dirname(os.path.abspath(args.out))
        if not os.path.isdir(out_dir):
            raise PlotError(args.out, "output folder does not exist")
        PLOTTERS[args.kind](args)
    except PlotError as err:
        print(f"plot: {err.where}: {err.what}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


if __name__ == "__main__":
    sys.exit(main())
