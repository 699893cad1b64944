"""`bco check-params` and `bco generate-dvc`: the params files against their declared schemas,
and the two dvc.yaml files generated from them. Both run in the pipeline's first stage."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from bco import io, layout, pipelines, sources
from bco.cli.app import app
from bco.cli.common import imported_demos, wrote
from bco.cli.ui import info
from bco.errors import BcoError
from bco.params_files import Params

STAMP = "params.yaml checked: every key known, every value of its type and in range\n"
StudyOpt = Annotated[
    Path | None,
    typer.Option(help="The study's params file (paper/params.yaml), checked against params.yaml."),
]


@app.command("check-params")
def check_params(
    params: Annotated[Path, typer.Argument(help="Params file to check.")] = layout.PARAMS,
    study: StudyOpt = None,
    stamp: Path | None = typer.Option(
        None,
        help="Write a fixed stamp file once the check passes (the stages depend on it, so "
        "`dvc repro` stops before any work on a bad params file).",
    ),
) -> None:
    """Check params.yaml (and paper/params.yaml): unknown or misspelled keys, wrong types and
    out-of-range values are refused, naming the key path.

    Example: bco check-params params.yaml --study paper/params.yaml
    """
    from bco.io import config

    outputs = io.Outputs(*([] if stamp is None else [stamp]))
    checked = config.check_params(params)
    for name, domain in checked.domains.items():
        try:
            domain.env_spec().describe()  # once per domain: an env that cannot be built stops here
        except BcoError as exc:
            raise BcoError(f"{params}: domains.{name}: {exc}") from None
    imported = imported_sources(params.parent, checked)  # each source read: it must fit
    studied = ""
    if study is not None:
        domains = config.check_study(study, checked).adversarial.domains
        studied = f"; {study}: {len(domains)} study domains"
    with outputs.staged() as tmps:
        for tmp in tmps:
            io.write_text(tmp, STAMP)
    sources = f", {len(imported)} demo sources imported" if imported else ""
    info(
        f"{params}: {len(checked.domains)} domains, every key known and in range, "
        f"every environment built{sources}{studied}"
    )
    wrote(*outputs.paths)


@app.command("generate-dvc")
def generate_dvc(
    root: Path = typer.Option(
        Path("."), help="Repository root: reads params.yaml and paper/params.yaml there."
    ),
    check: bool = typer.Option(
        False, help="Write nothing; fail if a dvc.yaml differs from the generated one."
    ),
) -> None:
    """Write dvc.yaml (the tool) and paper/dvc.yaml (the paper's study) from the params files.

    Needed after adding or removing a key or a domain in params.yaml or paper/params.yaml
    (changed values need nothing: the stages read them from the params files).

    Example: bco generate-dvc --check
    """
    from bco.io import config

    params_file, study_file = root / pipelines.ROOT_PARAMS, root / pipelines.STUDY_PARAMS
    checked = config.check_params(params_file)
    config.check_study(study_file, checked)
    params, study = config.load_params(params_file), config.load_study(study_file)
    imported = imported_sources(root, checked)
    texts = pipelines.generated(params, study, config.read_template(), imported)
    if check:
        stale = [
            name
            for name, text in texts.items()
            if not (root / name).is_file()
            or io.read_text(root / name, "pipeline", rewritten=True) != text
        ]
        if stale:
            raise BcoError(
                f"{', '.join(stale)} out of date with the params files: run `bco generate-dvc`"
            )
        info(f"{', '.join(texts)}: up to date with the params files")
        return
    outputs = io.Outputs(*(root / name for name in texts))
    with outputs.staged() as tmps:
        for tmp, text in zip(tmps, texts.values(), strict=True):
            io.write_text(tmp, text)
    wrote(*outputs.paths)


def imported_sources(root: Path, params: Params) -> dict[str, sources.Source]:
    """Every domain whose demos come from demos.source (relative to `root`, the params file's
    folder), the file read as its import stage will read it: what it holds decides the stages
    (actions: the audit and BC; a return: BCO(alpha)), and a file that does not fit its
    environment stops here."""
    out: dict[str, sources.Source] = {}
    for name, domain in params.domains.items():
        if domain.demos.source is None:
            continue
        source = root / domain.demos.source
        try:
            demos, actions = imported_demos(
                source, domain.env_spec().describe(), domain.import_demos
            )
        except BcoError as exc:
            raise BcoError(f"domains.{name}.demos.source: {exc}") from None
        asked = max([domain.demos.used, *domain.bco_alpha.demo_counts])
        if asked > demos.n_episodes:
            raise BcoError(
                f"domains.{name}: {source} holds {demos.n_episodes} trajectories, but "
                f"demos.used or bco_alpha.demo_counts ask for {asked}"
            )
        has_return = "demonstrator_mean_return" in demos.meta
        out[name] = sources.Source(
            has_actions=actions is not None,
            has_return=has_return or domain.reference.demonstrator_return is not None,
        )
    return out
