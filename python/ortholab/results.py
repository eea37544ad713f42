"""Reading results folders into pandas (numpy without pandas).

Every result is verified by the C++ reader the CLI uses (``table``,
``check``, ``report``): content_fnv1a64, spec_fnv1a64, the trace's size and
checksum, the summary pair. Nothing here decides whether a file is trusted.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List

from . import _ortholab

__all__ = ["Result", "load", "load_trace", "flatten_metrics"]

try:  # pandas is optional
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised without pandas only
    _pd = None


@dataclass
class Result:
    """One run folder's ``result.json``.

    ``status`` (``ok``, ``diverged``, ...), ``message``, ``metrics`` (the
    nested dict of result.json), ``spec`` (the resolved spec), ``identity``
    (the files, build and MuJoCo it came from), ``path`` (the run folder),
    ``trace`` (trace.csv as a DataFrame, or None when not written) and
    ``result`` (the whole document)."""

    status: str
    message: str
    metrics: Dict[str, Any]
    spec: Dict[str, Any]
    identity: Dict[str, Any]
    path: str
    result: Dict[str, Any] = field(repr=False)
    trace: Any = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @classmethod
    def from_json(cls, result: Dict[str, Any], path: str, trace=None):
        return cls(status=result.get("status", "error"),
                   message=result.get("message", ""),
                   metrics=result.get("metrics", {}),
                   spec=result.get("spec", {}),
                   identity=result.get("identity", {}),
                   path=path, result=result, trace=trace)


def flatten_metrics(metrics: Dict[str, Any], prefix: str = "") -> Dict[str, Any]:
    """``{"windows": {"after": {"ah": 1}}}`` -> ``{"windows.after.ah": 1}``:
    summary.csv's column names (objects nested with dots, lists left out)."""
    out: Dict[str, Any] = {}
    for key, value in metrics.items():
        if isinstance(value, dict):
            out.update(flatten_metrics(value, f"{prefix}{key}."))
        elif not isinstance(value, list):
            out[f"{prefix}{key}"] = value
    return out


def _frame(rows: List[Dict[str, Any]], columns: List[str]):
    if _pd is not None:
        return _pd.DataFrame(rows, columns=columns)
    import numpy as np
    return {c: np.array([r.get(c) for r in rows]) for c in columns}


def _load_summary(folder: str):
    summary = json.loads(
        _ortholab.verified_summary(os.path.join(folder, "summary.json")))
    head = summary.get("head", {})
    paths = list(head.get("paths", []))
    keys = list(head.get("metrics", []))
    rows = []
    for v in summary.get("variants", []):
        row = {"index": v.get("index"), "id": v.get("id")}
        row.update(v.get("params", {}))
        row["status"] = v.get("status")
        row["message"] = v.get("message", "")
        row.update(v.get("metrics", {}))
        rows.append(row)
    return _frame(rows, ["index", "id"] + paths + ["status", "message"] + keys)


def _load_store(folder: str):
    paths_text, runs = _ortholab.stored_runs(folder)
    paths = list(json.loads(paths_text))
    rows, keys = [], []
    for index, vid, params, text in runs:
        r = json.loads(text)
        flat = flatten_metrics(r.get("metrics", {}))
        for k in flat:
            if k not in keys:
                keys.append(k)
        row = {"index": index, "id": vid}
        row.update(zip(paths, json.loads(params)))
        row["status"] = r.get("status")
        row["message"] = r.get("message", "")
        row.update(flat)
        rows.append(row)
    return _frame(rows, ["index", "id"] + paths + ["status", "message"]
                  + sorted(keys))


def load(path) -> Any:
    """A DataFrame over a results folder, one row per run.

    * a sweep folder or merged shards (``summary.json`` + ``summary.csv``):
      the summary's rows: ``index``, ``id``, the swept paths, ``status``,
      ``message`` and the flattened metrics, as in summary.csv;
    * a sweep or shard folder with a results store (``results.sqlite``) and
      no summary yet: the same columns from the store's rows (index order,
      metric keys sorted as summary.csv sorts them), each result verified;
    * anything else (a run folder, a folder of runs, a tune folder, a
      ``result.json``): ``id`` (the folder relative to ``path``), ``dir``,
      ``experiment``, ``status``, ``message`` and the flattened metrics.

    Raises :class:`ortholab.InputError` naming the file when a result or the
    summary does not verify (edited, truncated, a trace missing)."""
    path = os.fspath(path)
    if os.path.isfile(os.path.join(path, "summary.json")):
        return _load_summary(path)
    if os.path.isfile(os.path.join(path, "results.sqlite")):
        return _load_store(path)
    rows, keys = [], []
    for rid, rdir, text in _ortholab.collect_results([path], False):
        r = json.loads(text)
        flat = flatten_metrics(r.get("metrics", {}))
        for k in flat:
            if k not in keys:
                keys.append(k)
        row = {"id": rid, "dir": rdir, "experiment": r.get("experiment"),
               "status": r.get("status"), "message": r.get("message", "")}
        row.update(flat)
        rows.append(row)
    return _frame(rows, ["id", "dir", "experiment", "status", "message"] + keys)


def load_result(run) -> Result:
    """The verified :class:`Result` of a run folder (``trace`` not read)."""
    run = os.fspath(getattr(run, "path", run))
    return Result.from_json(json.loads(_ortholab.verified_run(run)), run)


def load_trace(run) -> Any:
    """trace.csv of a run folder (a path or a :class:`Result`) as a
    DataFrame (a numpy structured array without pandas), after the run and
    the trace's checksum verify. Floats are parsed round-trip exactly."""
    run = os.fspath(getattr(run, "path", run))
    _ortholab.verified_run(run)
    csv = os.path.join(run, "trace.csv")
    if _pd is not None:
        return _pd.read_csv(csv, float_precision="round_trip")
    import numpy as np
    return np.genfromtxt(csv, delimiter=",", names=True)
