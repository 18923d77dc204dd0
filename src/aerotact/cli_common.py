"""Helpers shared by the CLI modules: JSON output, input errors, failing with status 2."""

from __future__ import annotations

import json
import sys

import typer

from aerotact.jsonable import jsonable

__all__ = ["_InputError", "_jsonable", "_emit", "_err", "_fail"]


class _InputError(Exception):
    pass


_jsonable = jsonable


def _emit(obj: dict) -> None:
    sys.stdout.write(json.dumps(_jsonable(obj)) + "\n")
    sys.stdout.flush()


def _err(msg: str) -> None:
    typer.echo(f"error: {msg}", err=True)


def _fail(exc: Exception) -> None:
    msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    _err(str(msg))
    raise typer.Exit(code=2)
