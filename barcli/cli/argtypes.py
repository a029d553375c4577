"""Argument types for the CLI: finite numbers in a range, request fields, and output paths.

Every message says what was expected in plain words ("expected a whole number >= 0, got -3");
``main`` prefixes the flag as the user typed it. Output paths (``OutputPath``) are checked by
``check_outputs`` after parsing and before the command does any work.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any, Callable, Optional

from ..errors import InputError


def _num(x: float) -> str:
    """A bound for a message: 4294967295, not 4.29497e+09."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


def _rule(minimum: Optional[float], maximum: Optional[float], exclusive_minimum: bool = False,
          exclusive_maximum: bool = False) -> str:
    parts = []
    if minimum is not None:
        parts.append(f"{'>' if exclusive_minimum else '>='} {_num(minimum)}")
    if maximum is not None:
        parts.append(f"{'<' if exclusive_maximum else '<='} {_num(maximum)}")
    return (" " + " and ".join(parts)) if parts else ""


def number(what: str, *, minimum: Optional[float] = None, maximum: Optional[float] = None,
           exclusive_minimum: bool = False, scale: float = 1.0) -> Callable[[str], float]:
    """A parser of one finite float within [minimum, maximum] (minimum exclusive if asked), times ``scale``."""
    rule = _rule(minimum, maximum, exclusive_minimum)

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}{rule}, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected {what}{rule}, got {text} (not a finite number)")
        ok = True
        if minimum is not None:
            ok = v > minimum if exclusive_minimum else v >= minimum
        if ok and maximum is not None:
            ok = v <= maximum
        if not ok:
            raise argparse.ArgumentTypeError(f"expected {what}{rule}, got {text}")
        return v * scale

    return parse


def whole_number(what: str = "a whole number", minimum: Optional[int] = 1,
                 maximum: Optional[int] = None) -> Callable[[str], int]:
    """A parser of one integer in [minimum, maximum]."""
    rule = _rule(minimum, maximum)

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}{rule}, got {text!r}") from None
        if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            raise argparse.ArgumentTypeError(f"expected {what}{rule}, got {v}")
        return v

    return parse


positive = number("a positive number", minimum=0.0, exclusive_minimum=True)
positive_length = number("a length in metres", minimum=0.0, exclusive_minimum=True)
positive_seconds = number("a time in seconds", minimum=0.0, exclusive_minimum=True)
non_negative_seconds = number("a time in seconds", minimum=0.0)
angle = number("an angle in radians")


# ------------------------------------------------------------------------------ request fields

def _bounds(field_name: str) -> dict:
    """The numeric bounds of a PlanRequest field, from its pydantic metadata (Gt, Ge, Le, Lt)."""
    from ..model import PlanRequest

    out: dict = {}
    for m in PlanRequest.model_fields[field_name].metadata:
        for key in ("gt", "ge", "lt", "le"):
            if getattr(m, key, None) is not None:
                out[key] = getattr(m, key)
    return out


def request_number(field_name: str, what: str, scale: float = 1.0) -> Callable[[str], Any]:
    """A parser of one value of the PlanRequest field ``field_name``, with the model's range (not retyped)."""
    from ..model import PlanRequest

    b = _bounds(field_name)
    if PlanRequest.model_fields[field_name].annotation is int:
        return whole_number(what, minimum=b.get("ge"), maximum=b.get("le"))
    minimum = b.get("gt", b.get("ge"))
    return number(what, minimum=minimum, maximum=b.get("le"), exclusive_minimum="gt" in b, scale=scale)


def request_default(field_name: str, unit: str = "", scale: float = 1.0) -> str:
    """``(default X unit)`` of a PlanRequest field, read from the model so help never goes stale."""
    from ..model import PlanRequest

    v = PlanRequest.model_fields[field_name].default
    text = f"{v * scale:g}" if isinstance(v, float) else str(v)
    return f"(default {text}{' ' + unit if unit else ''})"


# -------------------------------------------------------------------------------- output paths

OUTPUTS = "_barcli_outputs"  # {dest: (flag as typed, path, directory, unless, example, may_replace)}


class OutputPath(argparse.Action):
    """An option naming a file (or, with ``directory=True``, a folder) the command writes.

    Stores the path like ``store`` and records it, with the flag as typed, for ``check_outputs``;
    ``unless="check"`` skips the check when ``args.check`` is set (the command then only reads);
    ``may_replace``: input arguments (dests) this output may overwrite in place (read whole first);
    any other input file named as the output is refused.
    """

    def __init__(self, option_strings: list[str], dest: str, directory: bool = False,
                 unless: Optional[str] = None, may_replace: tuple[str, ...] = (), **kwargs: Any) -> None:
        super().__init__(option_strings, dest, **kwargs)
        self.directory = directory
        self.unless = unless
        self.may_replace = tuple(may_replace)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: Optional[str] = None) -> None:
        setattr(namespace, self.dest, values)
        pending = dict(getattr(namespace, OUTPUTS, None) or {})
        example = self.metavar.lower() if isinstance(self.metavar, str) and "." in self.metavar else "out.json"
        pending[self.dest] = (option_string or self.dest, values, self.directory, self.unless, example,
                              self.may_replace)
        setattr(namespace, OUTPUTS, pending)


def check_output_path(path: str, flag: str, directory: bool = False, example: str = "out.json") -> None:
    """Raise InputError (exit 2) naming ``flag`` unless ``path`` can be written as a file (or a folder).

    A file must not be an existing folder or special file, a folder not an existing file; the nearest
    existing ancestor must be a folder we may write in (missing parents are created by the writers).
    """
    what = "folder" if directory else "file"
    if not str(path).strip():
        raise InputError(f"expected a {what} path, got an empty one", where=flag)
    if "\0" in str(path):
        raise InputError(f"{path!r} contains a NUL byte; give a {what} path", where=flag)
    p = Path(path)
    try:
        if p.is_dir() and not directory:
            raise InputError(f"{path} is an existing folder; give a file path (e.g. {p / example})", where=flag)
        if p.exists() and directory and not p.is_dir():
            raise InputError(f"{path} is an existing file; give a folder path (it is created if missing)",
                             where=flag)
        if p.exists() and not directory and not p.is_file():
            # a device or pipe (e.g. /dev/null): the atomic rename would replace it with a plain file
            raise InputError(f"{path} is not a regular file (a device or pipe); give a file path", where=flag)
        anc = p if (directory and p.is_dir()) else p.parent
        while not anc.exists() and anc != anc.parent:
            anc = anc.parent
        if not anc.is_dir():
            raise InputError(f"cannot create {path}: {anc} is a file, not a folder", where=flag)
        if not os.access(anc, os.W_OK | os.X_OK):
            raise InputError(f"cannot write {path}: no permission to write in {anc}", where=flag)
    except OSError as e:  # name too long, loops of symlinks, ...
        raise InputError(f"cannot write {path}: {e.strerror or e}", where=flag) from None


def check_outputs(args: argparse.Namespace) -> None:
    """Check every output path the parsed command line names (see ``OutputPath``), before any work."""
    for flag, path, directory, unless, example, may_replace in (getattr(args, OUTPUTS, None) or {}).values():
        if unless and getattr(args, unless, False):
            continue
        check_output_path(path, flag, directory, example)
        if not directory:
            _refuse_overwriting_an_input(args, flag, path, may_replace)


def _input_files(args: argparse.Namespace) -> list[tuple[str, str]]:
    """(argument name, path) of every existing file the command line names outside its outputs."""
    outputs = {dest for dest in (getattr(args, OUTPUTS, None) or {})}
    out = []
    for dest, value in vars(args).items():
        if dest == OUTPUTS or dest in outputs:
            continue
        for v in (value if isinstance(value, (list, tuple)) else [value]):
            if isinstance(v, (str, os.PathLike)) and str(v) and "\0" not in str(v):
                try:
                    if Path(v).is_file():
                        out.append((dest, str(v)))
                except OSError:
                    continue
    return out


def _refuse_overwriting_an_input(args: argparse.Namespace, flag: str, path: str, may_replace: tuple[str, ...]) -> None:
    """An output file that is one of the command's input files would destroy it: refuse (exit 2)."""
    p = Path(path)
    if not p.is_file():
        return
    for dest, inp in _input_files(args):
        if dest in may_replace:
            continue
        try:
            same = os.path.samefile(p, inp)
        except OSError:
            continue
        if same:
            raise InputError(f"{path} is also the input {inp} ({dest.replace('_', '-')}); writing there would "
                             "destroy it: give another output path", where=flag)
