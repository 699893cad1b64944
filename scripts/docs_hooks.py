"""mkdocs hook (mkdocs.yml `hooks:`): reference parts of pages, generated from the code.

A page holds a marker line, replaced by the generated text:
- `<!-- generated: cli -->`: every command's `--help`, as the command itself prints it;
- `<!-- generated: params -->`: every params.yaml key of a domain, from bco.settings;
- `<!-- generated: study-params -->`: paper/params.yaml's adversarial keys;
- `<!-- generated: schemas -->`: the JSON schemas of the files' metadata (bco.io.schemas);
- `<!-- generated: results -->`: reports/results.md, the report stage's tables.
So the reference cannot drift from the tool: `mkdocs build --strict` runs in CI.
"""

from __future__ import annotations

import re
import types
import typing
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"^<!-- generated: ([a-z-]+) -->$", re.MULTILINE)


FIGURES = {
    "assets/figures": REPO / "reports" / "figures",
    "assets/inference_audits": REPO / "reports" / "inference_audits",
}


def on_files(files: Any, config: Any) -> Any:
    """The committed figures under reports/, served as docs files (they are not copied)."""
    from mkdocs.structure.files import File

    for prefix, folder in FIGURES.items():
        for png in sorted(folder.glob("*.png")):
            files.append(File.generated(config, f"{prefix}/{png.name}", abs_src_path=str(png)))
    return files


def on_page_markdown(markdown: str, **_: Any) -> str:
    return MARKER.sub(lambda m: GENERATORS[m.group(1)]().strip(), markdown)


def _cli() -> str:
    import typer
    from typer.testing import CliRunner

    from bco.cli import app

    runner = CliRunner()
    out = []

    def walk(command: Any, path: list[str]) -> None:
        result = runner.invoke(app, [*path, "--help"], prog_name="bco", terminal_width=100)
        title = " ".join(["bco", *path])
        out.append(f"## `{title}`\n\n```text\n{result.output.rstrip()}\n```\n")
        for name, sub in sorted(getattr(command, "commands", {}).items()):
            if not sub.hidden:
                walk(sub, [*path, name])

    root = typer.main.get_command(app)
    for name, command in root.commands.items():  # in the order `bco --help` lists them
        walk(command, [name])
    return "\n".join(out)


def _type_name(annotation: Any) -> str:
    """`int`, `float | None`, `Literal['none', 'drop']`: the type without its bounds."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in args)
    if args:
        return f"{getattr(origin, '__name__', origin)}[{', '.join(_type_name(a) for a in args)}]"
    return "None" if annotation is type(None) else getattr(annotation, "__name__", str(annotation))


def _section_tables(models: dict[str, Any]) -> str:
    out = []
    for key, model in models.items():
        out.append(f"### `{key}`\n\n{(model.__doc__ or '').strip()}\n")
        out.append("| key | type | default | meaning |\n|---|---|---|---|")
        for name, field in model.model_fields.items():
            value = None if field.is_required() else field.get_default(call_default_factory=True)
            default = "required" if field.is_required() else f"`{value!r}`"
            meaning = " ".join((field.description or "").split()).replace("|", "\\|")
            out.append(f"| `{name}` | `{_type_name(field.annotation)}` | {default} | {meaning} |")
        out.append("")
    return "\n".join(out)


def _params() -> str:
    from pydantic import BaseModel

    from bco.params_files import DomainSettings

    sections = {}
    for name, field in DomainSettings.model_fields.items():
        annotation = field.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            sections[name] = annotation
    top = "\n".join(
        f"- `{name}`: {' '.join((f.description or '').split())}"
        for name, f in DomainSettings.model_fields.items()
        if name not in sections
    )
    return f"A domain's own keys:\n\n{top}\n\n" + _section_tables(sections)


def _study_params() -> str:
    from bco.settings import AdversarialSettings

    return _section_tables({"adversarial.defaults / adversarial.domains.<d>": AdversarialSettings})


def _schemas() -> str:
    """The metadata every bco file carries, as the JSON schemas its readers check it against."""
    import json

    from bco.io.schemas import ExpertSummary, ModelHeader, TableMeta

    out = []
    for title, model in (
        ("The `bco` key of a parquet file's metadata", TableMeta),
        ("The `bco` entry of a safetensors model's header", ModelHeader),
        ("An expert summary, `data/experts/<domain>/expert.json`", ExpertSummary),
    ):
        schema = json.dumps(model.model_json_schema(by_alias=True), indent=2)
        out.append(f"### {title}\n\n```json\n{schema}\n```\n")
    return "\n".join(out)


def _results() -> str:
    return (REPO / "reports" / "results.md").read_text()


GENERATORS = {
    "cli": _cli,
    "params": _params,
    "study-params": _study_params,
    "schemas": _schemas,
    "results": _results,
}
