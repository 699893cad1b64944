"""The one exception type the CLI turns into a one-line message and a non-zero exit."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


class BcoError(Exception):
    """A problem with the user's input (file, schema, data, environment) that they can fix."""


def first_problem(
    exc: Any, origin: Callable[[tuple[Any, ...]], tuple[Any, ...]] | None = None
) -> str:
    """One line for a pydantic ValidationError: the first problem's key path and message;
    `origin` maps a location to where the user wrote the value (a defaults block).

    An unknown key explains a missing one beside it (a misspelling), so it is named first."""
    place = origin or (lambda loc: loc)
    problems = {
        (place(tuple(e["loc"])), e["type"], e["msg"]): None
        for e in sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    }  # a default's problem is every inheriting domain's: named once, where it is written
    (loc, kind, message), *rest = problems
    where = ".".join(str(p) for p in loc) or "(top level)"
    message = message.removeprefix("Value error, ")
    if kind == "extra_forbidden":
        message = "unknown key (misspelled?)"
    more = f" (and {len(rest)} more)" if rest else ""
    return f"{where}: {message}{more}"
