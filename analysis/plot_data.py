"""Reading ortholab results for plotting: runs, sweeps, their columns.

Shared by plot_runs and plot_sweeps; errors are PlotError.
"""

import json
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


EXIT_BAD_INPUT = 2
DEFAULT_DPI = 100
AGGREGATORS = ("mean", "min", "max")


class PlotError(Exception):
    """Bad input: reported as 'plot: <file>: <what>'."""

    def __init__(self, where, what):
        super().__init__(f"{where}: {what}")
        self.where = where
        self.what = what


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


def channel_unit(name):
    """The unit of a trace column from the project's naming, as the report's
    tables give it (src/report/table.cc, SignalUnit); "" when the name does
    not say."""
    for suffix, unit in (("_radps", "rad/s"), ("_Npm", "N/m"), ("_Nm", "N m"),
                         ("_rad", "rad"), ("_mps", "m/s"), ("_N", "N"),
                         ("_m", "m"), ("_s", "s")):
        if name.endswith(suffix):
            return unit
    if "force" in name:
        return "N"
    for prefix, unit in (("qd", "rad/s"), ("q", "rad")):
        if len(name) > len(prefix) and name.startswith(prefix) and \
                name[len(prefix):].isdigit():
            return unit
    if name.startswith("qpos."):
        return "rad or m"
    if name.startswith("qvel."):
        return "rad/s or m/s"
    if name.startswith("u."):
        return "ctrl"
    if "torque" in name or name.startswith("mpc.tau_") or \
            (name.startswith("jt") and "_" in name):
        return "N m"
    if "_pos_" in name or name.startswith("ee_pos_"):
        return "m"
    return ""


def with_unit(text, name):
    """'text [unit]' with the unit of column `name`, or text alone."""
    unit = channel_unit(name)
    return f"{text} [{unit}]" if unit else text


def quiet_ticks(axis, x_bins=6, y_bins=4, prune=None):
    """At most a few ticks per axis, so labels of small panels never
    collide; prune ('lower', 'upper', 'both') drops the y tick at that edge,
    where a stacked panel's tick label would meet its neighbour's."""
    from matplotlib.ticker import MaxNLocator
    axis.xaxis.set_major_locator(MaxNLocator(nbins=x_bins))
    axis.yaxis.set_major_locator(MaxNLocator(nbins=y_bins, prune=prune))
    axis.tick_params(labelsize=8)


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
