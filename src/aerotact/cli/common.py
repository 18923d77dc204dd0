"""What every verb module shares: input errors and failing with status 2, the JSON output, the
flags that are shortcuts for configuration fields, and the configuration layers a verb builds.

A flag that maps to a field of the configuration tree sets that field and nothing more: the
table :data:`FLAGS` declares each (field, type, help) once, a verb takes the ones it wants
with :func:`field_flags`, each defaults to None and is applied only when given
(:func:`flag_layer`). A verb's configuration is ``[the --config file, the flags]``
(:func:`config_layers`) merged by the library, later layers winning; the library validates
it, and :func:`fail` names the flag beside the field in its message.
"""

from __future__ import annotations

import functools
import inspect
import json
import os
import re
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Optional

import typer
from typer.core import TyperGroup

from aerotact.jsonable import jsonable

__all__ = [
    "InputError", "OneLineErrors", "jsonable", "emit", "fail", "one_line", "note", "push_notes", "user_errors",
    "progress_bar", "check_out", "check_out_file", "ForceOpt", "FLAGS", "FLAG_FIELDS", "field_flags", "flag_layer",
    "config_layers", "name_flags", "ConfigOpt", "JsonOpt",
]


class InputError(Exception):
    """Bad input the CLI itself finds (not a configuration field); printed as ``error: ...``."""


def emit(obj: dict) -> None:
    """Print ``obj`` as the one JSON object of a ``--json`` run (plain JSON: NaN becomes null)."""
    sys.stdout.write(json.dumps(jsonable(obj)) + "\n")
    sys.stdout.flush()


# flag -> (the configuration field it sets, its type, its help); `aerotact config --dump` lists the tree
FLAGS: dict[str, tuple[str, type, str]] = {
    "--seed": ("sim.seed", int, "Seed of every noise source."),
    "--duration": ("sim.duration_s", float, "Flight time [s] (default: the scenario's; a mission flies until done)."),
    "--force-source": ("onboard.force_source", str, "The force the controller uses: ft | tactile | fused."),
    "--force-ref": ("onboard.force.F_ref_n", float, "Reference push force [N]."),
    "--wall-tilt-deg": ("world.wall.tilt_deg", float, "Lean of the wall [deg]."),
    "--wall-distance": ("world.wall.distance_m", float, "Distance of the wall face from the world origin [m]."),
    "--wind-mps": ("disturbances.wind_mps", float, "Mean gusting lateral wind [m/s]."),
    "--tactile-bias-n": ("sensors.tactile_camera.force_offset_n", float,
                         "A worn gel: in contact, tactile frames show the true press plus this [N]."),
    "--force-model": ("onboard.tactile.force_model", Path, "Tactile force model file (`aerotact train force`)."),
    "--texture-model": ("onboard.texture.model", Path, "Texture model, .onnx or .pt (`aerotact train texture`)."),
    "--texture-batch": ("onboard.texture.batch", int, "Frames per texture network call: the same estimates, each up "
                        "to batch - 1 frames later (2 batch - 1 threaded); faster on the CPU."),
    "--bias-state": ("onboard.fusion.bias_states", str, "Fused filter's bias states: both (F/T drift and tactile "
                     "offset) | ft | tactile | none (the paper's filter)."),
    "--realism": ("realism.profile", str, "How real the simulated plant is: ideal (the vehicle is its model) | lab "
                  "(model error, Dryden air, rotor and wall aerodynamics, timing; docs/realism.md)."),
    "--tactile-noise": ("onboard.fusion.tactile_noise", str, "Fused filter's tactile noise: calibration (test "
                        "RMSE) | estimator (per-frame spread) | jitter (measured in the contact)."),
}
FLAG_FIELDS = {flag: path for flag, (path, _, _) in FLAGS.items()}


def field_flags(*names: str):
    """Give a verb the flags ``names`` (keys of :data:`FLAGS`), each an option defaulting to
    None, in place of its ``flags`` parameter; the verb gets their values as ``flags``
    (``{flag: value or None}``), for :func:`config_layers` and :func:`fail`.

    ``@field_flags("--seed", "--force-ref") def fly(out, flags=None, as_json=False)`` is
    ``fly --out DIR --seed N --force-ref F --json``: one declaration per flag (here), one
    meaning (the field), and no way for a verb to use a flag for anything else.
    """
    unknown = [n for n in names if n not in FLAGS]
    if unknown:
        raise ValueError(f"unknown field flags {unknown}; known: {', '.join(FLAGS)}")
    dest = {n: n[2:].replace("-", "_") for n in names}

    def deco(func):
        sig = inspect.signature(func, eval_str=True)
        params = list(sig.parameters.values())
        at = [p.name for p in params].index("flags")
        added = [inspect.Parameter(dest[n], inspect.Parameter.KEYWORD_ONLY, annotation=Optional[FLAGS[n][1]],
                                   default=typer.Option(None, n, help=f"{FLAGS[n][2]} Sets {FLAGS[n][0]}."))
                 for n in names]
        params = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in params]
        new_params = params[:at] + added + params[at + 1:]

        @functools.wraps(func)
        def verb(**kwargs):
            flags = {n: kwargs.pop(dest[n]) for n in names}
            return func(**kwargs, flags=flags)

        verb.__signature__ = sig.replace(parameters=new_params)
        verb.__annotations__ = {p.name: p.annotation for p in new_params}
        return verb

    return deco


def name_flags(message: str, flags: Optional[dict[str, Any]]) -> str:
    """``message`` with the flag named beside each field it mentions that a given flag set:
    ``onboard.force.F_ref_n: ...`` becomes ``onboard.force.F_ref_n (--force-ref): ...``; a value
    ``onboard.force.F_ref_n=30`` becomes ``onboard.force.F_ref_n=30 (--force-ref)``, and so does
    one named from its section in a section's rule: ``onboard.force: F_ref_n=30 ...`` or
    ``onboard: force.F_ref_n=30 ...`` become ``... F_ref_n=30 (--force-ref) ...``."""
    for flag, value in (flags or {}).items():
        if value is None:
            continue
        path = FLAG_FIELDS[flag]
        field = re.compile(rf"(?<![\w.]){re.escape(path)}:")
        if field.search(message):
            message = field.sub(f"{path} ({flag}):", message)  # flags and fields hold no backslash
            continue
        parts = path.split(".")
        for i in range(len(parts)):  # the whole path, then relative to each enclosing section named
            section, rel = ".".join(parts[:i]), ".".join(parts[i:])
            if section and not re.search(rf"(?<![\w.]){re.escape(section)}: ", message):
                continue
            value_at = re.compile(rf"(?<![\w.]){re.escape(rel)}=[^\s,;:]+")
            if value_at.search(message):
                message = value_at.sub(rf"\g<0> ({flag})", message)
                break
    return message


def one_line(text: str) -> str:
    """``text`` on one line: its lines, stripped, joined by ``" | "`` (a library's multi-line
    message, such as a YAML parser's, stays readable as one ``error:`` line)."""
    return " | ".join(ln.strip() for ln in str(text).splitlines() if ln.strip())


def _message(exc: BaseException) -> str:
    """What :func:`fail` says about ``exc``: a pydantic ``ValidationError`` as the configuration
    tree says it (``field: rule (got value)``), a ``KeyError`` without its quotes, an
    ``OSError`` with its file name, else ``str(exc)``."""
    if type(exc).__name__ == "ValidationError" and hasattr(exc, "errors"):
        from aerotact.configbase import format_validation_error

        return format_validation_error(exc).removeprefix("invalid configuration: ")
    if isinstance(exc, KeyError) and exc.args:
        return str(exc.args[0])
    if isinstance(exc, OSError) and exc.filename is not None and str(exc.filename) not in str(exc):
        return f"{exc.strerror or exc}: {str(exc.filename)!r}"
    return str(exc)


def fail(exc: BaseException, flags: Optional[dict[str, Any]] = None, params: Optional[dict[str, str]] = None) -> None:
    """Print ``error: <message>`` on stderr, one line (naming the given ``flags`` beside their
    fields, and the flag of each library parameter ``params`` maps, ``{"n_presses": "--presses"}``,
    beside its ``n_presses=...``), and exit with status 2."""
    msg = name_flags(_message(exc), flags)
    for name, flag in (params or {}).items():
        msg = re.sub(rf"(?<![\w.]){re.escape(name)}=[^\s,;:]+", rf"\g<0> ({flag})", msg)
    typer.echo(f"error: {one_line(msg)}", err=True)
    raise typer.Exit(code=2)


# the exceptions of click (vendored by recent typer, a dependency of older ones), by name
_CLICK = {c.__name__: c for c in typer.BadParameter.__mro__}


class OneLineErrors(TyperGroup):
    """The root command: a usage error (unknown verb or option, a missing or malformed value)
    is one line ``error: ... (see `aerotact VERB --help`)`` on stderr with exit status 2, like
    every other error of the CLI, instead of click's usage block."""

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        warnings.showwarning = show_warning
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
        except _CLICK["UsageError"] as e:
            if type(e).__name__ == "NoArgsIsHelpError":  # a bare group: its help, as click does
                e.show()
                sys.exit(e.exit_code)
            ctx = getattr(e, "ctx", None)
            hint = f" (see `{ctx.command_path} --help`)" if ctx is not None else ""
            typer.echo(f"error: {one_line(e.format_message())}{hint}", err=True)
            sys.exit(2)
        except _CLICK["ClickException"] as e:
            typer.echo(f"error: {one_line(e.format_message())}", err=True)
            sys.exit(e.exit_code)
        except typer.Abort:
            typer.echo("Aborted!", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """The CLI's form of a Python warning (``warnings.showwarning``): one line ``warning: ...``
    on stderr (the category named unless it is a plain ``UserWarning``), not the file, line and
    source of the code that warned."""
    kind = "" if category is UserWarning else f" ({category.__name__})"
    try:
        print(f"warning{kind}: {one_line(str(message))}", file=sys.stderr if file is None else file)
    except OSError:  # stderr gone (a closed pipe): a warning is not worth an error
        pass


def note(text: str) -> None:
    """Tell the user on stderr what went wrong in a result that is still printed: ``note: ...``."""
    typer.echo(f"note: {one_line(text)}", err=True)


def push_notes(metrics: dict, what: str = "the flight") -> None:
    """The notes of a contact flight's metrics (``sim.metrics.push_metrics``): it ended before
    force control began, or while it ran."""
    end = metrics.get("flight_end_s", float("nan"))
    if metrics.get("ended_before_contact"):
        why = (f"the mission aborted ({metrics['abort_reason']})" if metrics.get("aborted")
               else f"it crashed ({metrics.get('crash_reason', '')})" if metrics.get("crashed")
               else "its duration ran out (sim.duration_s, --duration)")
        note(f"{what} ended at t = {end:.2f} s, before its contact: {why}, so force control never began and the "
             "force and position metrics are null (ended_before_contact); leave the duration unset to fly the "
             "mission until it is done")
    elif metrics.get("ended_during_force"):
        note(f"{what} ended at t = {end:.2f} s while force control ran (sim.duration_s, --duration): the metrics "
             "cover less than onboard.mission.force_time_s (ended_during_force)")


@contextmanager
def user_errors(flags: Optional[dict[str, Any]] = None, interrupted: str = "the flight log is closed and readable"
                ) -> Iterator[None]:
    """Turn bad input (a ``ConfigError`` or other ``ValueError``, an unknown name, a missing
    or unreadable file, an ``InputError``) into :func:`fail`, and Ctrl-C into exit status 130 with a note."""
    try:
        yield
    except KeyboardInterrupt:
        typer.echo(f"\ninterrupted; {interrupted}", err=True)
        raise typer.Exit(code=130) from None
    except (ValueError, KeyError, OSError, InputError) as exc:
        fail(exc, flags)


def progress_bar(total: Optional[int], desc: str, unit: str = "sample", mininterval: float = 0.1):
    """A tqdm bar on stderr."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True, mininterval=mininterval)


def _check_can_create(out: Path, flag: str) -> None:
    """``out`` (absent, or to be replaced) can be written: its nearest existing ancestor folder is a
    folder this process may write in."""
    place = out.absolute().parent
    while not place.exists():
        place = place.parent
    if not place.is_dir():
        raise InputError(f"{flag} {str(out)!r} cannot be made: {str(place)!r} is a file, not a folder")
    if not os.access(place, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {str(out)!r} cannot be written: no permission to write in {str(place)!r}")


def check_out(out: Optional[Path], force: bool = False, flag: str = "--out") -> None:
    """An output folder, checked before any work: a folder (or absent, with a writable parent),
    writable, and empty unless ``force`` (``--force``: write into it, replacing files of the same
    names). Raises ``InputError`` naming it."""
    if out is None:
        return
    if out.exists() and not out.is_dir():
        raise InputError(f"{flag} {str(out)!r} exists and is not a folder; give a folder")
    if not out.is_dir():
        _check_can_create(out, flag)
        return
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {str(out)!r} cannot be written: no permission to write in it")
    if not force and any(out.iterdir()):
        raise InputError(f"{flag} {str(out)!r} exists and is not empty; choose another folder or pass --force")


def check_out_file(out: Optional[Path], force: bool = False, flag: str = "--out", example: str = "") -> None:
    """An output file, checked before any work: not a folder, absent unless ``force``
    (``--force``: replace it), in a folder that can be written. Raises ``InputError`` naming it;
    ``example`` completes "give a file name" (e.g. ``" such as force.h5"``)."""
    if out is None:
        return
    if out.is_dir():
        raise InputError(f"{flag} {str(out)!r} is a folder; give a file name{example}")
    if out.exists() and not force:
        raise InputError(f"{flag} {str(out)!r} exists; choose another name or pass --force to replace it")
    _check_can_create(out, flag)


ForceOpt = typer.Option(False, "--force", help="Replace an existing output (file, or files in a non-empty folder).")


def flag_layer(flags: dict[str, Any]) -> dict[str, Any]:
    """The configuration layer of the flags given (``{flag: value}``, None: not given), a
    partial nested dict such as ``{"onboard": {"force": {"F_ref_n": 7.0}}}``."""
    layer: dict[str, Any] = {}
    for flag, value in flags.items():
        if value is None:
            continue
        *sections, leaf = FLAG_FIELDS[flag].split(".")
        node = layer
        for s in sections:
            node = node.setdefault(s, {})
        node[leaf] = str(value) if isinstance(value, Path) else value
    return layer


def config_layers(config: Optional[Path], flags: Optional[dict[str, Any]] = None) -> list[dict[str, Any]]:
    """``[the --config file, the flags]``, for ``aerotact.config.build_config`` or a scenario's
    ``scenario_config`` (a missing file, bad YAML or a non-mapping raise ``ConfigError``)."""
    from aerotact.config import read_layer

    return [read_layer(config) if config is not None else {}, flag_layer(flags or {})]


ConfigOpt = typer.Option(
    None, "--config", help="YAML config file: any part of the tree that `aerotact config --dump` prints (other "
    "fields keep their defaults); flags given override it.")
JsonOpt = typer.Option(False, "--json", help="Print one JSON object on stdout.")
