"""ortholab: batch experiments on compliant force control of orthopedic
surgical robots in MuJoCo, from Python (docs/python.md).

    import ortholab
    r = ortholab.run("experiments/spring_1dof_impedance.json",
                     set={"duration": 2.0})
    r.status, r.metrics["ah"], r.trace.head()
    s = ortholab.sweep("experiments/spring_1dof_impedance.json",
                       grid={"controller.kd": [400, 800]}, jobs=2,
                       out="results/kd")
    df = ortholab.load("results/kd")

Every function calls the C++ code the ``ortholab`` command runs, so the
values equal the CLI's files exactly; bad input raises
:class:`InputError` (file, JSON path, message), a failed run
:class:`RunError`.
"""

from __future__ import annotations

import os as _os
import sys as _sys


def _find_data_dir():
    """share/ortholab (or the checkout) from this package's own location:
    DataDir() looks beside /proc/self/exe, which is python3 here."""
    here = _os.path.dirname(_os.path.abspath(__file__))
    # Build tree: BUILD/python/ortholab, BUILD/ortholab-build-tree names the
    # checkout.
    marker = _os.path.join(here, "..", "..", "ortholab-build-tree")
    if _os.path.isfile(marker):
        with open(marker) as f:
            root = f.read().strip()
        if root:
            return root
    # Installed: P/lib/python3/dist-packages/ortholab -> P/share/ortholab.
    share = _os.path.join(here, "..", "..", "..", "..", "share", "ortholab")
    if _os.path.isdir(share):
        return _os.path.normpath(share)
    return None


# The controller API is pure Python (python/ortholab/controller.py).
from .controller import ConfigError, Controller, Field, Plant  # noqa: E402

_CONTROLLER_API = ["Controller", "Field", "ConfigError", "Plant"]

if getattr(_sys, "_ortholab_host", False):
    # Imported by a .py controller plugin inside the ortholab executable
    # (libortholab_python.so sets sys._ortholab_host): the executable is the
    # host, so the extension module, a second copy of ortholab, stays out.
    __all__ = _CONTROLLER_API
else:
    # Set before the first call into C++, which reads it on every call; an
    # ORTHOLAB_DATA_DIR the user set wins.
    if not _os.environ.get("ORTHOLAB_DATA_DIR"):
        _data = _find_data_dir()
        if _data:
            _os.environ["ORTHOLAB_DATA_DIR"] = _data

    from . import _ortholab  # noqa: F401 (the compiled module first)
    from ._api import (SCHEMA_KINDS, SweepOutcome, TuneOutcome,  # noqa: F401
                       controllers, data_dir, inspect, load_plugins, merge,
                       resolve, run, schema, sweep, tune)
    from .errors import InputError, RunError  # noqa: F401
    from .results import (Result, flatten_metrics, load,  # noqa: F401
                          load_result, load_trace)

    __all__ = ["run", "resolve", "sweep", "tune", "merge", "load",
               "load_result", "load_trace", "controllers", "inspect",
               "schema", "data_dir", "load_plugins", "flatten_metrics",
               "Result", "SweepOutcome", "TuneOutcome", "InputError",
               "RunError", "SCHEMA_KINDS"] + _CONTROLLER_API
