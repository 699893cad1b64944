"""Command-line options made from declarations: the settings models (bco.settings), so each
setting's type, bound, choices, default and help are declared once, in its model; and path
options whose default lies beside another path (`beside`), so the help and the rule are one.

typer reads a command's options from its signature and has no option groups or models as
options; `command_options` builds the signature from the models' fields (a flag per field,
validated by the field's own pydantic type), hands the command one model per section and
resolves the paths declared `beside` another.
"""

from __future__ import annotations

import functools
import inspect
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, get_args, get_origin

import typer
from pydantic import TypeAdapter, ValidationError

from bco import layout
from bco.errors import BcoError, first_problem
from bco.flags import COMMAND_FLAGS, Flags
from bco.settings import Section


@dataclass(frozen=True)
class Beside:
    """A path option that defaults to the file `name` in the folder of the path option `of`."""

    of: str
    name: str
    help: str
    flag: str = ""
    """The option's flag where it is not the parameter's name."""

    def option(self) -> Any:
        where = f"[default: beside --{self.of.replace('_', '-')}, {self.name}]"
        return typer.Option(*filter(None, [self.flag]), help=f"{self.help} {where}")


def beside(of: str, name: str, help: str, flag: str = "") -> Any:
    """Declare a path option defaulting to `name` beside the path option `of` (its default
    value in the command's signature: `command_options` turns it into the option)."""
    return Beside(of, name, help, flag)


def metrics_beside(of: str, stem: str, help: str = "Training metrics JSON") -> Any:
    """A metrics file option: `metrics/<stem>.json` beside the path option `of`."""
    return Beside(of, f"{layout.METRICS}/{stem}.json", help)


def help_text(model: type[Section], name: str) -> str:
    """A field's help: its docstring (the choices show as the option's metavar)."""
    field = model.model_fields[name]
    return " ".join((field.description or "").split())


def _message(exc: ValidationError) -> str:
    return exc.errors()[0]["msg"].removeprefix("Value error, ")


def _parser(model: type[Section], name: str) -> Callable[[Any], Any]:
    field = model.model_fields[name]
    kind = Annotated[field.annotation, *field.metadata] if field.metadata else field.annotation
    adapter: TypeAdapter[Any] = TypeAdapter(kind)

    def parse(value: Any) -> Any:
        try:
            return adapter.validate_python(value)
        except ValidationError as exc:
            raise typer.BadParameter(_message(exc)) from None

    return parse


def _metavar(model: type[Section], name: str) -> str:
    annotation = model.model_fields[name].annotation
    kinds = [k for k in (annotation, *get_args(annotation)) if k is not type(None)]
    for kind in kinds:
        if get_origin(kind) is Literal:
            return "[" + "|".join(get_args(kind)) + "]"
        if kind in (int, float):
            return "INTEGER" if kind is int else "FLOAT"
    return "TEXT"


def _parameter(group: Flags, name: str, *, overrides: bool) -> inspect.Parameter:
    field = group.model.model_fields[name]
    default = None if overrides else field.get_default(call_default_factory=True)
    help_ = group.label + help_text(group.model, name)
    help_ += " [default: from params]" if overrides else ""
    option = typer.Option(
        group.flag(name),
        help=help_,
        parser=_parser(group.model, name),
        metavar=_metavar(group.model, name),
        show_default=not overrides and default is not None,
    )
    return inspect.Parameter(
        _key(group, name),
        inspect.Parameter.KEYWORD_ONLY,
        default=default,
        annotation=Annotated[Any, option],
    )


def _key(group: Flags, name: str) -> str:
    return f"{group.section}__{name}"


def _own(parameter: inspect.Parameter, hint: Any) -> inspect.Parameter:
    """A parameter of the command itself, a `beside` declaration made an option."""
    if isinstance(parameter.default, Beside):
        hint = Annotated[Path | None, parameter.default.option()]
        parameter = parameter.replace(default=None)
    return parameter.replace(annotation=hint, kind=inspect.Parameter.KEYWORD_ONLY)


def command_options(
    command_name: str, groups: tuple[Flags, ...] | None = None, *, overrides: bool = False
) -> Callable[[Callable], Callable]:
    """Give a command the options of its settings (`COMMAND_FLAGS[command_name]`, or `groups`;
    none for a command without settings) and pass it one model per section, as the keyword
    argument named after the section; resolve its `beside` paths the user left out.

    With `overrides`, the options default to None and the command receives, per section, a
    mapping of only the flags given (to lay over settings read from params.yaml)."""
    groups = groups if groups is not None else COMMAND_FLAGS.get(command_name, ())

    def decorate(command: Callable) -> Callable:
        hints = typing.get_type_hints(command, include_extras=True)
        sections = dict.fromkeys(g.section for g in groups)
        declared = inspect.signature(command).parameters.values()
        besides = {p.name: p.default for p in declared if isinstance(p.default, Beside)}
        own = [_own(p, hints[p.name]) for p in declared if p.name not in sections]
        fields = [(g, n) for g in groups for n in g.names()]
        added = [_parameter(g, n, overrides=overrides) for g, n in fields]

        @functools.wraps(command)
        def run(**values: Any) -> Any:
            for name, path in besides.items():  # in declared order: one may lie beside another
                if values[name] is None:
                    values[name] = values[path.of].parent / path.name
            given: dict[str, dict[str, Any]] = {s: {} for s in sections}
            flags: dict[tuple[str, str], str] = {}
            for group, name in fields:
                value = values.pop(_key(group, name))
                flags[(group.section, name)] = group.flag(name)
                if not overrides or value is not None:
                    given[group.section][name] = value
            if overrides:
                return command(**values, **given)
            models = {g.section: g.model for g in groups}
            built = {s: build(models[s], given[s], flags, s) for s in sections}
            return command(**values, **built)

        params = [*own, *added]
        run.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
        run.__annotations__ = {p.name: p.annotation for p in params}
        del run.__wrapped__  # typer must read the signature above, not the command's
        return run

    return decorate


def build(
    model: type[Section],
    values: dict[str, Any],
    flags: dict[tuple[str, str], str],
    section: str,
) -> Section:
    """The section from the options given, a problem across fields named by its flags."""
    try:
        return model(**values)
    except ValidationError as exc:
        names = {n: f for (s, n), f in flags.items() if s == section}
        where = first_problem(exc, lambda loc: tuple(names.get(p, p) for p in loc))
        raise BcoError(where) from None
