"""Helpers shared by the CLI modules: JSON output, input errors, failing with status 2."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import typer

__all__ = ["_InputError", "_jsonable", "_emit", "_err", "_fail"]


class _InputError(Exception):
    pass


def _jsonable(x: Any) -> Any:
    """Plain JSON types; non-finite floats become null (strict JSON has no Infinity/NaN)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return _jsonable(x.tolist())
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return x


def _emit(obj: dict) -> None:
    sys.stdout.write(json.dumps(_jsonable(obj)) + "\n")
    sys.stdout.flush()


def _err(msg: str) -> None:
    typer.echo(f"error: {msg}", err=True)


def _fail(exc: Exception) -> None:
    msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    _err(str(msg))
    raise typer.Exit(code=2)
