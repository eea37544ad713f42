"""Python controllers: the base class, its fields and the plant it binds to.

A controller is a subclass of Controller with a ``type`` name, its config
fields declared once as Field class attributes, and ``reset``/``compute``::

    from ortholab.controller import Controller, Field

    class PD(Controller):
        type = "py_pd"
        kp = Field(1e-4, unit="m/N", min=0, doc="proportional gain")

        def reset(self, plant):
            self.force = plant.channel("force")
            self.drive = plant.actuator("drive")

        def compute(self, obs, reference, dt, ctrl):
            ctrl[self.drive] = self.kp * (reference[0] - obs[self.force])

ortholab loads the file named in a spec's "plugins" (or --plugin): every
such class becomes a controller type whose fields are read, checked and
documented as a C++ controller's are (docs/extending.md, "Python
controllers"). This module is pure Python: it imports without the compiled
ortholab module, in the ortholab executable's embedded interpreter too.
"""

import importlib.util
import math
import os
import sys
import zlib

__all__ = ["Controller", "Field", "ConfigError", "Plant"]

_KINDS = ("number", "integer", "boolean", "string", "number list",
          "string list")


class ConfigError(Exception):
    """Bad input naming a field: ortholab reports it as an InputError (exit
    2) at controller.<field>, the same as a C++ controller's."""

    def __init__(self, field, message):
        super().__init__(f"{field}: {message}" if field else message)
        self.field = field
        self.message = message


def _kind_of(default):
    if isinstance(default, bool):
        return "boolean"
    if isinstance(default, int):
        return "integer"
    if isinstance(default, float):
        return "number"
    if isinstance(default, str):
        return "string"
    if isinstance(default, (list, tuple)):
        if all(isinstance(v, str) for v in default) and default:
            return "string list"
        return "number list"
    return None


class Field:
    """One config field: its default, unit, range and a one-line doc.

    The kind follows the default (float: number, int: integer, bool,
    str, a list of numbers or of strings) unless ``kind`` names one of
    number, integer, boolean, string, number list, string list. ``min`` and
    ``max`` bound a number (each entry of a list); ``min_exclusive`` makes
    the lower bound strict; ``choices`` lists a string's allowed values.
    """

    def __init__(self, default, unit="", min=None, max=None, doc="",
                 choices=None, min_exclusive=False, kind=None):
        kind = kind or _kind_of(default)
        if kind not in _KINDS:
            raise TypeError(
                f"Field: cannot tell the kind of default {default!r}; "
                f"give kind= one of {', '.join(_KINDS)}")
        if kind == "number":
            default = float(default)
        elif kind.endswith("list"):
            default = list(default)
        self.default = default
        self.kind = kind
        self.unit = unit
        self.min = min
        self.max = max
        self.min_exclusive = bool(min_exclusive)
        self.doc = doc
        self.choices = list(choices) if choices is not None else None
        self.name = None  # set by __set_name__

    def __set_name__(self, owner, name):
        self.name = name

    def describe(self):
        """The field as the C++ side reads it (a plain dict)."""
        inf = math.inf
        return {
            "name": self.name,
            "kind": self.kind,
            "default": self.default,
            "unit": self.unit,
            "doc": self.doc,
            "min": -inf if self.min is None else float(self.min),
            "max": inf if self.max is None else float(self.max),
            "min_exclusive": self.min_exclusive,
            "choices": self.choices or [],
        }

    def __repr__(self):
        return f"Field({self.default!r}, unit={self.unit!r})"


class Plant:
    """What ``reset`` binds to: the measured channels (the indices of
    ``obs`` in ``compute``) and the actuators (the indices of ``ctrl``).

    ``channel`` and ``actuator`` raise ConfigError naming ``field`` (a
    config field of the controller) when the model lacks the name, so the
    run reports it as bad input at that field.
    """

    def __init__(self, channels, actuators, nu, timestep_s, period_s,
                 mjcf_path="", missing_channel=None):
        self.channels = list(channels)
        self.actuators = list(actuators)
        self.nu = int(nu)
        self.timestep_s = float(timestep_s)
        self.period_s = float(period_s)
        self.mjcf_path = mjcf_path
        self._channel_index = {n: i for i, n in enumerate(self.channels)}
        self._actuator_index = {n: i for i, n in enumerate(self.actuators)}
        self._missing_channel = missing_channel

    def find_channel(self, name):
        """Index of channel ``name`` in obs, or -1."""
        return self._channel_index.get(name, -1)

    def find_actuator(self, name):
        """Index of actuator ``name`` in ctrl, or -1."""
        return self._actuator_index.get(name, -1)

    def channel(self, name, field=""):
        i = self.find_channel(name)
        if i < 0:
            why = (self._missing_channel(name) if self._missing_channel else
                   f"no channel {name!r}; channels: "
                   f"{', '.join(self.channels) or 'none'}")
            raise ConfigError(field, why)
        return i

    def actuator(self, name, field=""):
        i = self.find_actuator(name)
        if i < 0:
            raise ConfigError(
                field, f"no actuator {name!r}; actuators: "
                f"{', '.join(self.actuators) or 'none'}")
        return i


class Controller:
    """Base of Python controllers (see the module's doc).

    Class attributes a subclass may set: ``type`` (the controller type,
    required), ``summary`` (one line), ``reference_size`` (the reference
    channels it reads), ``signal_names`` (internal signals ``signals``
    writes, logged in the trace), ``example_mjcf`` (MJCF text, or a file
    relative to the .py file) and ``example_config`` (a dict) for
    ``ortholab controllers TYPE --check``. A joint tracker sets
    ``reference_names`` (``"q.JOINT"``, ``"qd.JOINT"``, ``"qdd.JOINT"``; a
    class attribute, or an instance attribute or property from its config):
    a spec's ``joint_reference`` then fills its reference by name, deriving
    velocities where the spec gives none, and ``reference_size`` is their
    count (docs/spec.md, "References"). Config values are set as
    instance attributes (``self.kp``) before ``reset``; ``self.period_s``
    is the control period (s).
    """

    type = None
    summary = ""
    reference_size = 1
    reference_names = ()
    signal_names = ()
    example_mjcf = None
    example_config = None

    @classmethod
    def fields(cls):
        """The Field attributes, base classes' first, in declaration
        order."""
        out = {}
        for klass in reversed(cls.__mro__):
            for name, value in vars(klass).items():
                if isinstance(value, Field):
                    out.pop(name, None)
                    out[name] = value
        return list(out.values())

    @classmethod
    def configure(cls, values, period_s=0.0):
        """A fresh instance with ``values`` (name -> value) set."""
        self = cls()
        for name, value in values.items():
            setattr(self, name, value)
        self.period_s = period_s
        return self

    def reset(self, plant):
        """Binds names against ``plant`` and clears all state."""

    def compute(self, obs, reference, dt, ctrl):
        """Writes the controls into ``ctrl`` (a numpy view, in place)."""
        raise NotImplementedError(f"{type(self).__name__}.compute")

    def signals(self, out):
        """Writes len(signal_names) values into ``out``."""


def _example_mjcf(cls, folder):
    text = cls.example_mjcf
    if text is None:
        return ""
    if text.lstrip().startswith("<"):
        return text
    path = text if os.path.isabs(text) else os.path.join(folder, text)
    with open(path, encoding="utf-8") as f:
        return f.read()


def load_plugin(path):
    """Runs the .py file at ``path`` and returns (entries, sources):
    one dict per Controller subclass it defines with a ``type``, and the
    .py files it imported from its own folder (itself first)."""
    path = os.path.realpath(path)
    folder = os.path.dirname(path)
    if folder not in sys.path:
        sys.path.insert(0, folder)
    before = set(sys.modules)
    stem = os.path.splitext(os.path.basename(path))[0]
    name = f"ortholab_plugin_{stem}_{zlib.crc32(path.encode()):08x}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    entries = []
    for value in list(vars(module).values()):
        if (isinstance(value, type) and issubclass(value, Controller) and
                value.__module__ == name and value.type):
            entries.append(_describe(value, folder))
    sources = [path]
    for mod_name in sorted(set(sys.modules) - before):
        f = getattr(sys.modules.get(mod_name), "__file__", None)
        if not f or not f.endswith(".py"):
            continue
        f = os.path.realpath(f)
        if f != path and f.startswith(folder + os.sep):
            sources.append(f)
    return entries, sources


def _describe(cls, folder):
    fields = cls.fields()
    example = dict(cls.example_config or {})
    example.setdefault("type", cls.type)
    return {
        "type": str(cls.type),
        "summary": str(cls.summary or (cls.__doc__ or "").strip()
                       .split("\n")[0]),
        "fields": [f.describe() for f in fields],
        "example_mjcf": _example_mjcf(cls, folder),
        "example_config": example,
        "class": cls,
    }
