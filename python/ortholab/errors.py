"""The exceptions of the ortholab package.

``InputError`` is the CLI's exit code 2 (bad input): it carries the same
file, JSON path and message the CLI prints as ``error: FILE: PATH: MESSAGE``.
``RunError`` is the CLI's exit code 3: a run whose status is not ``ok``.
"""

from __future__ import annotations

__all__ = ["InputError", "RunError"]


class InputError(ValueError):
    """Bad input: ``file`` (a file or an argument such as ``--set``),
    ``path`` (a dotted JSON path inside it, ``""`` for the whole input) and
    ``message``; ``str(e)`` is the CLI's line without ``error: ``."""

    def __init__(self, file: str, path: str, message: str):
        self.file = file
        self.path = path
        self.message = message
        super().__init__(": ".join(p for p in (file, path, message) if p))

    def __reduce__(self):  # picklable (multiprocessing, joblib)
        return (type(self), (self.file, self.path, self.message))


class RunError(RuntimeError):
    """A run that ended with a status other than ``ok`` (diverged,
    safety_limit, timeout, crashed, error, ...). ``result`` is its
    :class:`ortholab.Result` (its files are written)."""

    def __init__(self, result):
        self.result = result
        self.status = result.status
        self.message = result.message
        self.path = result.path
        text = f"{result.spec.get('name', '?')}: {result.status}"
        if result.message:
            text += f": {result.message}"
        super().__init__(f"{text} -> {result.path}/result.json")

    def __reduce__(self):
        return (type(self), (self.result,))
