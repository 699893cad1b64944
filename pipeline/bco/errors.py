"""The one exception type the CLI turns into a one-line message and a non-zero exit."""

from __future__ import annotations

from typing import Any


class BcoError(Exception):
    """A problem with the user's input (file, schema, data, environment) that they can fix."""


def first_problem(exc: Any) -> str:
    """One line for a pydantic ValidationError: the first problem's key path and message.

    An unknown key explains a missing one beside it (a misspelling), so it is named first."""
    errors = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    first = errors[0]
    where = ".".join(str(p) for p in first["loc"]) or "(top level)"
    message = first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        message = "unknown key (misspelled?)"
    more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
    return f"{where}: {message}{more}"
