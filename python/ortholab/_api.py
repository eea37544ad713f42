"""run, sweep, tune, merge, controllers, inspect, schema: the CLI's
commands as functions (docs/python.md). Each calls the C++ code the CLI
runs, in this process (runs go to forked worker processes, as the CLI's)."""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Union

from . import _ortholab
from .errors import InputError, RunError
from .results import Result, load, load_trace

__all__ = ["run", "resolve", "sweep", "SweepOutcome", "tune", "TuneOutcome",
           "merge", "controllers", "inspect", "schema", "load_plugins",
           "data_dir"]

Spec = Union[str, os.PathLike, Mapping[str, Any]]

# The name a spec given as a dict or JSON text goes by in errors; its
# relative paths resolve from base_dir (the current folder by default).
_INLINE_NAME = "<spec>"


def _is_json_text(spec) -> bool:
    return isinstance(spec, str) and spec.lstrip().startswith("{")


def _spec_source(spec: Spec, base_dir) -> tuple:
    """(text, file): text "" for a file."""
    if isinstance(spec, Mapping):
        text = json.dumps(spec)
    elif _is_json_text(spec):
        text = spec
    else:
        return "", os.fspath(spec)
    base = os.path.abspath(os.fspath(base_dir) if base_dir else os.getcwd())
    return text, os.path.join(base, _INLINE_NAME)


def _spec_file(spec: Spec, base_dir) -> str:
    """A file for the commands that read one (sweep, tune): a dict or JSON
    text is written to BASE/.ortholab/spec-<hash>.json (named by content,
    so a rerun resumes), whose relative paths resolve from BASE."""
    text, file = _spec_source(spec, base_dir)
    if not text:
        return file
    folder = os.path.join(os.path.dirname(file), ".ortholab")
    os.makedirs(folder, exist_ok=True)
    name = "spec-" + hashlib.sha256(text.encode()).hexdigest()[:16] + ".json"
    path = os.path.join(folder, name)
    if not os.path.isfile(path):
        tmp = f"{path}.tmp.{os.getpid()}"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return path


def _value_text(value) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def _sets(sets) -> List[str]:
    """{"controller.kd": 800} or ["controller.kd=800"] -> PATH=VALUE."""
    if not sets:
        return []
    if isinstance(sets, Mapping):
        return [f"{k}={_value_text(v)}" for k, v in sets.items()]
    return [str(s) for s in sets]


def _axes(axes) -> List[str]:
    """{"controller.kd": [400, 800]} or {"controller.kd": "400:1600:4"} or
    ["controller.kd=400,800"] -> the CLI's PATH=SPEC."""
    if not axes:
        return []
    if isinstance(axes, Mapping):
        out = []
        for k, v in axes.items():
            if isinstance(v, (list, tuple)):
                v = ",".join(_value_text(x) if not isinstance(x, (dict, list))
                             else json.dumps(x, separators=(",", ":"))
                             for x in v)
            out.append(f"{k}={_value_text(v)}")
        return out
    return [str(a) for a in axes]


def load_plugins(plugins: Iterable = ()) -> None:
    """Loads controller plugins (as ``--plugin``; paths relative to the
    current folder). A file already loaded is not loaded again."""
    for p in plugins or ():
        _ortholab.load_plugin(os.path.abspath(os.fspath(p)))


def resolve(spec: Spec, set=None, base_dir=None) -> Dict[str, Any]:
    """The resolved spec as a dict (``run --print-spec``)."""
    text, file = _spec_source(spec, base_dir)
    return json.loads(_ortholab.resolve_spec(text, file, _sets(set)))


def run(spec: Spec, set=None, trace: bool = True, out=None, *,
        base_dir=None, check: bool = True, plugins: Iterable = (),
        run_timeout_s: Optional[float] = None,
        run_memory_MB: float = 0.0) -> Result:
    """Runs one experiment as ``ortholab run`` does, into OUT/<name>/.

    ``spec``: a spec file, a dict or JSON text (relative paths from
    ``base_dir``, default the current folder). ``set``: ``{PATH: VALUE}``
    or ``["PATH=VALUE"]`` (``--set``). ``trace``: write and read trace.csv.
    ``out``: the results folder (default ``results``). Returns a
    :class:`Result`; raises :class:`InputError` for bad input (exit 2) and,
    with ``check``, :class:`RunError` when the status is not ok (exit 3)."""
    load_plugins(plugins)
    text, file = _spec_source(spec, base_dir)
    out_dir = os.path.abspath(os.fspath(out) if out is not None else "results")
    folder, result_text = _ortholab.run(text, file, _sets(set), out_dir,
                                        bool(trace), run_timeout_s,
                                        float(run_memory_MB))
    r = Result.from_json(json.loads(result_text), folder)
    if trace and os.path.isfile(os.path.join(folder, "trace.csv")):
        r.trace = load_trace(folder)
    if check and not r.ok:
        raise RunError(r)
    return r


def _progress(progress, total_hint: str):
    """(callback, bar) from `progress`: a callable as it is; True a tqdm
    bar when tqdm is importable, else True (the CLI's lines on stderr);
    None or False nothing."""
    if progress is None or progress is False:
        return None, None
    if callable(progress):
        return progress, None
    try:
        from tqdm import tqdm
    except ImportError:
        return True, None
    bar = tqdm(desc=total_hint)

    def update(done, total, *rest):
        bar.total = total
        bar.n = done
        bar.refresh()
    return update, bar


@dataclass
class SweepOutcome:
    """What a sweep did: counts as the CLI's last line, ``path`` (the sweep
    folder) and ``summary`` (:func:`load` of it; None for a shard)."""

    total: int
    ran: int
    skipped: int
    not_ok: int
    rerun: int
    rerun_message: str
    path: str
    summary: Any = field(default=None, repr=False)


def sweep(spec: Spec, grid=None, zip=None, set=None, jobs: int = 2,
          out="results/sweep", *, trace: bool = False, force: bool = False,
          shard: Optional[str] = None, progress=None, base_dir=None,
          plugins: Iterable = (), run_timeout_s: Optional[float] = None,
          run_memory_MB: float = 0.0, retry_failed: bool = False,
          layout: str = "store") -> SweepOutcome:
    """``ortholab sweep``: runs every variant in ``jobs`` worker processes
    into OUT/results.sqlite (resuming: complete results are reused) and
    writes summary.json / summary.csv. ``layout="folders"``: also a folder
    OUT/<id>/ per variant (``--layout folders``).

    ``grid`` / ``zip``: ``{PATH: [values]}``, ``{PATH: "A:B:N"}`` or the
    CLI's ``["PATH=SPEC"]``, after the spec's own ``sweep`` axes. ``shard``:
    ``"K/N"``. ``progress``: a callable ``(done, total, ok)`` called after
    each variant, or True for a tqdm bar (the CLI's progress lines on
    stderr without tqdm)."""
    load_plugins(plugins)
    file = _spec_file(spec, base_dir)
    k, n = 0, 1
    if shard is not None:
        try:
            k, n = (int(x) for x in str(shard).split("/"))
        except ValueError:
            raise InputError("--shard", "", "expected K/N with 0 <= K < N, "
                             f"got '{shard}'") from None
    out_dir = os.path.abspath(os.fspath(out))
    callback, bar = _progress(progress, "sweep")
    try:
        c = _ortholab.sweep(file, _axes(grid), _axes(zip), _sets(set), out_dir,
                            int(jobs), bool(trace), bool(force), k, n,
                            run_timeout_s, float(run_memory_MB),
                            bool(retry_failed), callback, str(layout))
    finally:
        if bar is not None:
            bar.close()
    o = SweepOutcome(path=out_dir, **c)
    if n == 1:
        o.summary = load(out_dir)
    return o


@dataclass
class TuneOutcome:
    """What a tune did: ``best`` (best.json), counts, ``summary`` (the text
    the CLI prints), ``path`` and ``history`` (history.csv as a DataFrame)."""

    best: Dict[str, Any]
    evaluations: int
    runs_executed: int
    runs_reused: int
    runs_rerun: int
    rerun_message: str
    summary: str
    path: str
    history: Any = field(default=None, repr=False)


def tune(spec: Spec, params, objective: str = "ah", *, scenarios=(),
         aggregate: str = "mean", algorithm: str = "bobyqa",
         max_evals: int = 50, seed: int = 1, set=None, out="results/tune",
         progress=None, base_dir=None, plugins: Iterable = (),
         run_timeout_s: Optional[float] = None, run_memory_MB: float = 0.0,
         retry_failed: bool = False, constraints: Iterable = (),
         local: str = "bobyqa", draws: Optional[int] = None,
         jobs: int = 1) -> TuneOutcome:
    """``ortholab tune`` (docs/tune.md). ``params``: ``{PATH: (LO, HI)}``,
    ``{PATH: (LO, HI, "log")}`` or ``["PATH=LO:HI[:log]"]``. ``progress``: a
    callable ``(index, max_evals, objective, best)`` or True for tqdm (the
    CLI's lines on stderr without tqdm). ``constraints``: ``["EXPR <= B"]``
    (``--constraint``); ``local``, ``draws`` and ``jobs`` as ``--local``,
    ``--draws`` (None: the uncertainty block's) and ``--jobs``."""
    load_plugins(plugins)
    if isinstance(params, Mapping):
        params = [f"{k}=" + ":".join(str(x) for x in v)
                  for k, v in params.items()]
    callback, bar = _progress(progress, "tune")
    if bar is not None:  # the bar counts evaluations done, not indices
        bar_update = callback
        callback = lambda i, n, objective, best: bar_update(i + 1, n)  # noqa: E731
    out_dir = os.path.abspath(os.fspath(out))
    try:
        c = _ortholab.tune(_spec_file(spec, base_dir), list(params),
                           objective, [_spec_file(s, base_dir)
                                       for s in scenarios],
                           aggregate, algorithm, int(max_evals), int(seed),
                           _sets(set), out_dir, run_timeout_s,
                           float(run_memory_MB), bool(retry_failed), callback,
                           [str(c) for c in constraints], str(local),
                           -1 if draws is None else int(draws), int(jobs))
    finally:
        if bar is not None:
            bar.close()
    c["best"] = json.loads(c["best"])
    o = TuneOutcome(path=out_dir, **c)
    history = os.path.join(out_dir, "history.csv")
    if os.path.isfile(history):
        try:
            import pandas as pd
            o.history = pd.read_csv(history, float_precision="round_trip")
        except ImportError:
            pass
    return o


def merge(inputs: Iterable, out) -> Any:
    """``ortholab merge``: shard folders into ``out``; returns load(out)."""
    out_dir = os.path.abspath(os.fspath(out))
    _ortholab.merge([os.fspath(i) for i in inputs], out_dir)
    return load(out_dir)


def controllers(type: Optional[str] = None, *, plugins: Iterable = ()):
    """The registry: a list of ``{type, summary, source, fields}`` (each
    field ``{name, type, default, unit, range, doc}``), or one type's dict.
    Raises :class:`InputError` for an unknown type."""
    load_plugins(plugins)
    entries = json.loads(_ortholab.controllers())
    if type is None:
        return entries
    for e in entries:
        if e["type"] == type:
            return e
    known = ", ".join(e["type"] for e in entries)
    raise InputError("", "", f"unknown controller type '{type}' (known: "
                     f"{known}; a plugin's types need plugins=[PATH])")


def inspect(model, controller: Optional[str] = None, config=None, *,
            plugins: Iterable = ()) -> Dict[str, Any]:
    """``ortholab inspect MODEL --json`` as a dict: joints, actuators,
    sensors and, with ``controller`` (a type) or ``config`` (a controller
    spec dict, JSON text or file), ``controller.fits`` and its
    ``problems``."""
    load_plugins(plugins)
    if isinstance(config, Mapping):
        config = json.dumps(config)
    return json.loads(_ortholab.inspect(os.fspath(model), controller or "",
                                        os.fspath(config) if config else ""))


SCHEMA_KINDS = ("spec", "sweep", "thresholds", "claims", "result", "summary")


def data_dir() -> str:
    """The data folder (share/ortholab installed, the checkout in a build
    tree) where models, experiments and schemas are found."""
    return _ortholab.data_dir()


def schema(kind: str) -> Dict[str, Any]:
    """The JSON Schema (draft 2020-12) of ``kind`` (spec, sweep, thresholds,
    claims, result, summary), as ``ortholab schema KIND`` prints it, read
    from DATA/schemas/KIND.schema.json."""
    if kind not in SCHEMA_KINDS:
        raise InputError("", "", f"unknown schema '{kind}' (known: "
                         f"{', '.join(SCHEMA_KINDS)})")
    root = data_dir()
    name = f"{kind}.schema.json"
    # Installed: DATA/schemas; a build tree: BUILD/schemas or
    # BUILD/share/ortholab/schemas beside BUILD/python/ortholab.
    build = os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__))))
    candidates = [os.path.join(root, "schemas", name),
                  os.path.join(build, "schemas", name),
                  os.path.join(build, "share", "ortholab", "schemas", name)]
    for path in candidates:
        if os.path.isfile(path):
            with open(path) as f:
                return json.load(f)
    raise FileNotFoundError(
        f"no {kind}.schema.json under {root or '(no data folder)'}/schemas: "
        "this build or install has no schemas (ortholab schema KIND "
        "writes them)")
