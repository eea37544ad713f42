"""Figures of single runs: force, estimates, joints, interaction, path."""

import math
import os

import numpy as np

from plot_data import (
    PlotError,
    _column,
    _figure,
    _fmt,
    _save,
    _spec,
    channel_unit,
    load_run,
    numeric,
    quiet_ticks,
    run_events,
    run_name,
    run_reference,
    run_signal,
    with_unit,
)



def plot_force(args):
    """Reference and force of each run (top) and their errors (bottom)."""
    _labels(args)  # --label, when given, names every run once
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
    runs = []
    for label, result, column in _labelled_runs(args):
        series = [column(f"{args.prefix}.{c}") for _, c in ESTIMATE_FIELDS]
        runs.append((label, column("t"), series,
                     true_bone(result, args.tendon)))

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


def _labelled_runs(args):
    """(label, result, series) of each run folder in args.runs: its --label
    or name, its result.json and series(column), a column of its trace.csv
    (PlotError naming the file when it is missing)."""
    labels = _labels(args)
    for index, run_dir in enumerate(args.runs):
        trace, result = load_run(run_dir)
        trace_path = os.path.join(run_dir, "trace.csv")

        def series(column, trace=trace, trace_path=trace_path):
            return _trace_series(trace, column, trace_path)

        yield (labels[index] if labels else run_name(result, run_dir),
               result, series)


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
    controller's), paired in order with ref_0..ref_{m-1}, or with
    ref.q.<joint> of the controller's joints when the spec gives its
    references by joint (joint_reference); a single joint may use a plain
    'ref' column.
    """
    ctl, inner = _controller(result)
    signals = ctl.get("position_signals") or inner.get("position_signals")
    if not isinstance(signals, list) or not signals:
        raise PlotError(result_path, "no spec.controller.position_signals; "
                                     "pass --joint SIGNAL=REFCOL")
    joints = ctl.get("joints") or inner.get("joints")
    if isinstance(joints, list) and len(joints) == len(signals):
        named = [f"ref.q.{j}" for j in joints]
        if all(c in columns for c in named):
            return list(zip((str(s) for s in signals), named))
    if len(signals) == 1 and "ref" in columns and "ref_0" not in columns:
        return [(str(signals[0]), "ref")]
    return [(str(sig), f"ref_{i}") for i, sig in enumerate(signals)]


def reference_velocity(t, ref, columns, trace, ref_col, m, path):
    """The reference's velocity: its xi_d channel ref_{i+m} (ref.qd.<joint>
    for ref.q.<joint>) when present, else the reference's numerical
    derivative."""
    if ref_col.startswith("ref.q."):
        vel_col = "ref.qd." + ref_col[len("ref.q."):]
        if vel_col in columns:
            return _trace_series(trace, vel_col, path)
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
    # Small multiples: up to 3 joints side by side, more in rows of 4, each
    # joint an angle panel over its error panel. Every panel shares t; the
    # error panels share their scale, so joints compare at a glance.
    ncols = count if count <= 3 else min(4, math.ceil(count / 2))
    nrows = math.ceil(count / ncols)
    axes = fig.subplots(2 * nrows, ncols, sharex=True, squeeze=False,
                        gridspec_kw={"height_ratios": [2, 1] * nrows})
    for j in range(count, nrows * ncols):
        r, c = divmod(j, ncols)
        axes[2 * r, c].set_visible(False)
        axes[2 * r + 1, c].set_visible(False)
    small = count > 3
    t0 = runs[0][1]
    for j in range(count):
        r, c = divmod(j, ncols)
        top, bottom = axes[2 * r, c], axes[2 * r + 1, c]
        if j > 0:
            bottom.sharey(axes[1, 0])
        # The lowest panel of a column carries its time labels.
        lowest = j + ncols >= count
        bottom.xaxis.set_tick_params(labelbottom=lowest)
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
        if flips and not args.no_zoom and not small:
            _zoom_inset(top, flips[0], args.zoom, runs, j, colors)
        names = sorted({run[2][j][0] for run in runs})
        unit = channel_unit(names[0]) or "rad"
        # Right-aligned: the offset text ("1e-5+1.57") sits at the left.
        top.set_title(f"{', '.join(names)}", fontsize=9 if small else None,
                      loc="right" if small else "center")
        if c == 0:
            top.set_ylabel(f"angle [{unit}]")
            bottom.set_ylabel(f"error [{unit}]" if small
                              else f"error (q − ref) [{unit}]")
        top.grid(True, alpha=0.3)
        if lowest:
            bottom.set_xlabel("t [s]")
        bottom.grid(True, alpha=0.3)
        # Every joint's angle over its error, and rows of joints over each
        # other: the edge ticks where two panels meet are dropped.
        stacked = nrows > 1
        quiet_ticks(top, prune="both" if stacked else "lower")
        quiet_ticks(bottom, y_bins=3, prune="both" if stacked else "upper")
        bottom.set_xlim(min(r[1][0] for r in runs),
                        max(r[1][-1] for r in runs))
        if j == 0:
            top.legend(loc="upper left", fontsize=7 if small else 8)
            if args.band:
                bottom.legend(loc="upper left", fontsize=8)
    fig.suptitle("Joint tracking")
    _save(fig, dpi, args.out)


def plot_compare(args):
    """One signal of several runs (or controllers) overlaid: the signal and
    its reference (top) and the error (bottom, when there is a reference),
    on shared time axes."""
    _labels(args)  # --label, when given, names every run once
    runs = []
    for index, run_dir in enumerate(args.runs):
        trace, result = load_run(run_dir)
        trace_path = os.path.join(run_dir, "trace.csv")
        t = _trace_series(trace, "t", trace_path)
        y = _trace_series(trace, args.signal, trace_path)
        ref = None
        given = args.reference
        if given is None and run_signal(result) == args.signal:
            given = (_spec(result).get("metrics") or {}).get("reference")
        if given is not None:
            ref = run_reference(trace, trace_path, given, result)
        label = args.label[index] if args.label else run_name(result,
                                                              run_dir)
        runs.append((label, t, y, ref))
    with_ref = all(r[3] is not None for r in runs)
    fig, dpi = _figure(args)
    if with_ref:
        top, bottom = fig.subplots(2, 1, sharex=True,
                                   gridspec_kw={"height_ratios": [2, 1]})
    else:
        top, bottom = fig.subplots(), None
    same_ref = with_ref and all(
        len(r[3]) == len(runs[0][3]) and np.array_equal(r[3], runs[0][3])
        for r in runs)
    if same_ref:
        top.plot(runs[0][1], runs[0][3], color="black", linestyle="--",
                 linewidth=1.5, label="reference")
    for label, t, y, ref in runs:
        line, = top.plot(t, y, linewidth=1.2, label=label)
        if with_ref and not same_ref:
            top.plot(t, ref, color=line.get_color(), linestyle="--",
                     linewidth=1.0)
        if bottom is not None:
            bottom.plot(t, y - ref, linewidth=1.0, color=line.get_color())
    top.set_ylabel(with_unit(args.signal, args.signal))
    top.set_title(f"{args.signal}: {len(runs)} runs"
                  + ("" if same_ref or not with_ref
                     else " (dashed: each run's reference)"))
    top.legend(loc="best", fontsize=8, ncol=2 if len(runs) > 4 else 1)
    top.grid(True, alpha=0.3)
    quiet_ticks(top, prune="lower" if bottom is not None else None)
    last = bottom if bottom is not None else top
    if bottom is not None:
        bottom.axhline(0.0, color="black", linewidth=0.8)
        bottom.set_ylabel(with_unit("error", args.signal))
        bottom.grid(True, alpha=0.3)
        quiet_ticks(bottom, y_bins=3, prune="upper")
    last.set_xlabel("t [s]")
    last.set_xlim(min(r[1][0] for r in runs), max(r[1][-1] for r in runs))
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
    runs = [(label, column("t"), column(args.signal))
            for label, _, column in _labelled_runs(args)]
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
