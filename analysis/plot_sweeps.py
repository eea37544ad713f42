"""Figures of sweeps and tunings: heatmap, line, history, pareto."""

import math
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.colors  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from plot_data import (  # noqa: E402
    PlotError,
    _column,
    _figure,
    _fmt,
    _read_csv,
    _read_json,
    _require_dir,
    _save,
    _sort_key,
    aggregate_grid,
    aggregate_line,
    channel_unit,
    load_summary,
    numeric,
)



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


# ------------------------------------------------------------ pareto fronts

AGGREGATE_CALL = re.compile(r"^\s*[A-Za-z][A-Za-z0-9_]*\((.*)\)\s*$")


def objective_unit(name):
    """The unit of a tune objective from its key's naming ("" when it has
    none): `p95(rms_error_mean_rad)` is in rad, `..._Nm` in N m,
    `windows.recovery.overshoot_pct` in %; a weighted sum has no unit."""
    match = AGGREGATE_CALL.match(name)
    key = (match.group(1) if match else name).strip()
    if any(c in key for c in "+*/|^() "):
        return ""
    key = key.split(".")[-1]
    if key.endswith("_pct"):
        return "%"
    return channel_unit(key)


def _objective_label(name):
    unit = objective_unit(name)
    return f"{name} [{unit}]" if unit else name


def load_pareto(tune_dir):
    """DIR/pareto.json: (objective names, points), each point a dict with
    'x', 'y' (floats, NaN when null), 'feasible' and 'dominated'."""
    _require_dir(tune_dir)
    path = os.path.join(tune_dir, "pareto.json")
    data = _read_json(path)
    names = data.get("objectives")
    if not (isinstance(names, list) and len(names) == 2
            and all(isinstance(n, str) and n for n in names)):
        raise PlotError(path, "'objectives' must name two objectives")
    raw = data.get("points")
    if not isinstance(raw, list):
        raise PlotError(path, "'points' must be a list")
    points = []
    for i, point in enumerate(raw):
        where = f"points.{i}"
        if not isinstance(point, dict):
            raise PlotError(path, f"{where} is not an object")
        values = point.get("objectives")
        if not (isinstance(values, list) and len(values) == 2):
            raise PlotError(path, f"{where}.objectives must hold two values")
        xy = []
        for v in values:
            if v is None:
                xy.append(math.nan)
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                xy.append(float(v))
            else:
                raise PlotError(path, f"{where}.objectives: not a number "
                                      f"({v!r})")
        flags = {}
        for key, default in (("feasible", True), ("dominated", False)):
            flag = point.get(key, default)
            if not isinstance(flag, bool):
                raise PlotError(path, f"{where}.{key} is not true or false")
            flags[key] = flag
        points.append({"x": xy[0], "y": xy[1], **flags})
    return names, points


def pareto_classes(points):
    """The points by how they are drawn: 'front' (feasible, not dominated,
    sorted by the first objective: the line), 'dominated' (feasible),
    'infeasible'; and how many have no finite value (not drawn)."""
    classes = {"front": [], "dominated": [], "infeasible": []}
    missing = dict.fromkeys(classes, 0)
    for p in points:
        kind = ("infeasible" if not p["feasible"] else
                "dominated" if p["dominated"] else "front")
        if math.isfinite(p["x"]) and math.isfinite(p["y"]):
            classes[kind].append((p["x"], p["y"]))
        else:
            missing[kind] += 1
    classes["front"].sort()
    return classes, missing


def plot_pareto(args):
    """A tuning's trade-off front: the non-dominated feasible points as a
    line, dominated and infeasible points marked apart."""
    names, points = load_pareto(args.tune)
    classes, missing = pareto_classes(points)
    fig, dpi = _figure(args)
    axis = fig.subplots()
    styles = {
        "front": dict(color="tab:blue", marker="o", linestyle="-",
                      linewidth=1.8, markersize=7),
        "dominated": dict(color="grey", marker="o", linestyle="none",
                          markerfacecolor="none", markersize=7),
        "infeasible": dict(color="red", marker="x", linestyle="none",
                           markersize=8),
    }
    titles = {"front": "front (feasible, non-dominated)",
              "dominated": "dominated", "infeasible": "infeasible"}
    for kind in ("front", "dominated", "infeasible"):
        xy = classes[kind]
        if not xy and not missing[kind]:
            continue
        label = f"{titles[kind]}: {len(xy)}"
        if missing[kind]:
            label += f" (+{missing[kind]} without a value)"
        xs = [p[0] for p in xy]
        ys = [p[1] for p in xy]
        axis.plot(xs, ys, label=label, gid=f"pareto_{kind}", **styles[kind])
    drawn = [p for kind in classes for p in classes[kind]]
    if use_log_scale([p[0] for p in drawn], False):
        axis.set_xscale("log")
    if use_log_scale([p[1] for p in drawn], False):
        axis.set_yscale("log")
    axis.set_xlabel(_objective_label(names[0]))
    axis.set_ylabel(_objective_label(names[1]))
    axis.set_title(f"Trade-off front ({len(points)} points)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=9)
    _save(fig, dpi, args.out)
