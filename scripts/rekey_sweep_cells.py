"""Move stored sweep cells from one code version to the current one, without rerunning them.

Only for a change that keeps every cell's numbers: a change of how the code version is computed,
or of code that computes the same numbers in the cells (check by rerunning a few cells, see
docs/guides/sweeps.md). Each cell of the current grid that is stored under the given old
versions is rewritten under its current key; cells of other versions stay (`bco sweep --prune`
deletes those). Without --code, lists the versions the store holds.

    python scripts/rekey_sweep_cells.py --code OLD --adversarial-code OLD_ADV [--dry-run]
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

from bco import layout, pipelines
from bco.io import config
from bco.io import sweeps as store_io
from bco.sweeps import grid


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweeps", type=Path, default=layout.DATA / "sweeps")
    parser.add_argument("--code", help="The code version of the BCO and BC cells to move.")
    parser.add_argument("--adversarial-code", help="That of the GAIL, GAIfO and FEM cells.")
    parser.add_argument("--dry-run", action="store_true")
    args = parser.parse_args()
    store = store_io.CellStore(args.sweeps)
    if args.code is None:
        found = collections.Counter(
            json.loads(p.read_text())["code_version"] for p in store.folder.glob("*/*.json")
        )
        for version, count in found.most_common():
            print(f"{version}  {count} cells")
        return
    params = config.check_params(layout.PARAMS)
    study = config.check_study(pipelines.STUDY_PARAMS, params)
    assert study.sweep is not None
    digests = {}
    for domain in study.sweep.domains:
        *_, hashes = store_io.read_domain_inputs(layout.DATA, domain)
        digests[domain] = grid.digest(hashes)
    old = args.code, args.adversarial_code or args.code
    new = store_io.code_version(), store_io.code_version(adversarial=True)
    before = grid.expand(params, study, inputs=digests, code=old[0], adversarial_code=old[1])
    after = grid.expand(params, study, inputs=digests, code=new[0], adversarial_code=new[1])
    moved = 0
    for was, now in zip(before, after, strict=True):
        assert was.cell == now.cell and was.settings == now.settings
        source = store.path(was.cell.domain, was.key)
        if not source.is_file():
            continue
        record = json.loads(source.read_text())
        stored_as = json.loads(json.dumps(was.settings, default=str))
        assert record["code_version"] == was.code and record["settings"] == stored_as
        moved += 1
        if not args.dry_run:
            row = {**record["row"], "cell": now.key}
            store.save(now.cell.domain, now.key, row, now.settings, now.code)
            source.unlink()
    print(f"{moved} of {len(before)} cells moved from {old[0][:12]} to {new[0][:12]}")


if __name__ == "__main__":
    main()
