#!/usr/bin/env python3
"""Runs a shipped experiment and a 2-job sweep from Python, loads both into
pandas and checks their values against the files the run and the sweep wrote
(result.json, summary.csv): what the CLI's files say, the DataFrames say.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/run_and_sweep.py [OUT]
"""

import json
import os
import sys
import tempfile

import pandas as pd

import ortholab

EXPERIMENT = os.path.join(ortholab.data_dir(), "experiments",
                          "spring_1dof_impedance.json")


def main(out: str) -> None:
    # One run, shortened to 1 simulated second; trace.csv as a DataFrame.
    r = ortholab.run(EXPERIMENT, set={"duration": 1.0}, out=out)
    print(f"run: {r.status}, ah = {r.metrics['ah']:.6g}, "
          f"{len(r.trace)} trace rows -> {r.path}")
    with open(os.path.join(r.path, "result.json")) as f:
        on_disk = json.load(f)
    assert r.metrics == on_disk["metrics"], "run metrics differ from result.json"
    assert r.spec == on_disk["spec"], "resolved spec differs from result.json"
    trace_csv = pd.read_csv(os.path.join(r.path, "trace.csv"),
                            float_precision="round_trip")
    pd.testing.assert_frame_equal(r.trace, trace_csv)

    # A 2-job sweep over the damping, then the folder as one DataFrame.
    sweep_dir = os.path.join(out, "sweep_kd")
    s = ortholab.sweep(EXPERIMENT, grid={"controller.kd": [400, 1600]},
                       set={"duration": 0.5}, jobs=2, out=sweep_dir,
                       progress=lambda done, total, ok: print(
                           f"sweep: {done}/{total}", file=sys.stderr))
    df = ortholab.load(sweep_dir)
    print(df[["controller.kd", "status", "ah"]].to_string(index=False))
    csv = pd.read_csv(os.path.join(sweep_dir, "summary.csv"),
                      float_precision="round_trip")
    assert list(df.columns) == list(csv.columns), "columns differ"
    for column in csv.columns:
        if column == "message":  # empty: "" here, NaN in read_csv
            assert (df[column] == "").all() and csv[column].isna().all()
        elif pd.api.types.is_numeric_dtype(csv[column]):
            assert df[column].astype(float).equals(
                csv[column].astype(float)), f"{column} differs"
        else:
            assert list(df[column]) == list(csv[column]), f"{column} differs"
    assert s.total == 2 and len(df) == 2 and (df["status"] == "ok").all()
    print("ok: the DataFrames equal result.json and summary.csv")


if __name__ == "__main__":
    if len(sys.argv) > 1:
        main(sys.argv[1])
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(tmp)
