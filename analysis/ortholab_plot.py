#!/usr/bin/python3
"""Plots for ortholab results: tracking, interaction, paths and sweeps.

Force tracking (paper A), joint tracking, interaction force and
end-effector paths (paper B), sweep heatmaps and sweep lines.

Usage (see analysis/README.md):
    ortholab_plot.py force RUN_DIR [RUN_DIR...] --out f.png
    ortholab_plot.py estimates RUN_DIR [RUN_DIR...] [--tendon bone] --out e.png
    ortholab_plot.py joints RUN_DIR [RUN_DIR...] [--joint SIG=REF] --out j.png
    ortholab_plot.py compare RUN_DIR [RUN_DIR...] --signal COL --out c.png
    ortholab_plot.py interaction RUN_DIR [RUN_DIR...] --out i.png
    ortholab_plot.py path RUN_DIR [RUN_DIR...] [--xmin V] ... --out p.png
    ortholab_plot.py heatmap SWEEP_DIR --x PATH --y PATH --out h.png
    ortholab_plot.py line SWEEP_DIR --x PATH [--group PATH] --out l.png
    ortholab_plot.py history TUNE_DIR --out h.png
    ortholab_plot.py pareto TUNE_DIR --out p.png

Bad input ends with one line "plot: <file>: <what>" on stderr, exit code 2.
"""

import argparse
import math
import os
import sys

from plot_data import (  # noqa: F401
    AGGREGATORS,
    DEFAULT_DPI,
    EXIT_BAD_INPUT,
    PlotError,
    aggregate_grid,
    aggregate_line,
    channel_unit,
    load_run,
    load_summary,
    numeric,
    run_events,
    run_name,
    run_reference,
    run_signal,
)
from plot_runs import (  # noqa: F401
    constraint_label,
    default_joints,
    mean_label,
    mean_value,
    parse_joint,
    path_limits,
    plot_compare,
    plot_estimates,
    plot_force,
    plot_interaction,
    plot_joints,
    plot_path,
    reference_velocity,
    reversal_times,
    spec_limits,
    step_series,
    true_bone,
)
from plot_sweeps import (  # noqa: F401
    best_cells,
    failed_cells,
    load_pareto,
    objective_unit,
    pareto_classes,
    plot_heatmap,
    plot_history,
    plot_line,
    plot_pareto,
    use_log_scale,
)



class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one PlotError line."""

    def error(self, message):
        raise PlotError(self.prog.split()[-1], message)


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

    comp = kinds.add_parser("compare",
                            help="one signal of several runs overlaid")
    comp.add_argument("runs", nargs="+", metavar="RUN_DIR")
    comp.add_argument("--signal", required=True, help="trace column")
    comp.add_argument("--reference", metavar="COL|VALUE",
                      help="reference column or constant (default: each "
                           "run's metrics.reference when --signal is its "
                           "metrics.signal, else none)")
    comp.add_argument("--label", action="append", default=[],
                      help="legend name, once per run")
    common(comp)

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

    pareto = kinds.add_parser("pareto", help="a tuning's trade-off front")
    pareto.add_argument("tune", metavar="DIR",
                        help="folder holding pareto.json (ortholab tune "
                             "--pareto)")
    common(pareto)
    return parser


PLOTTERS = {"force": plot_force, "estimates": plot_estimates,
            "joints": plot_joints, "compare": plot_compare,
            "interaction": plot_interaction, "path": plot_path,
            "heatmap": plot_heatmap, "line": plot_line,
            "history": plot_history, "pareto": plot_pareto}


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
