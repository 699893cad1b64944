"""The only code that touches files: bco's parquet tables, safetensors models, JSON, MCAP and
the exports. Commands read through it, call a core, and write through it.

The modules: `files` (atomic writes, JSON, hashes), `tables` (parquet), `models` (safetensors),
`experts` (an expert's summary), `results` (metrics: the report's, an evaluation's), `mcap` and
`interop` (MCAP, Minari, imitation), `datasets` and `dataset_tables` (demos recorded elsewhere,
in other tools' layouts), `onnx` (policies out). The names below are the ones commands and
tests use most.
"""

from bco.io.experts import read_reference
from bco.io.files import (
    Outputs,
    atomic_path,
    check_output,
    file_sha256,
    nearest,
    read_json,
    read_text,
    reading_inputs,
    require_file,
    write_json,
    write_output,
    write_png,
    write_text,
)
from bco.io.models import model_bytes, model_sha256, read_model, write_model
from bco.io.results import read_evaluation
from bco.io.tables import (
    read_demo_actions,
    read_demos,
    read_inferred,
    read_iterations,
    read_returns,
    read_transitions,
    schema_of,
    write_demo_actions,
    write_demos,
    write_inferred,
    write_iterations,
    write_returns,
    write_transitions,
)

__all__ = [
    "Outputs",
    "atomic_path",
    "check_output",
    "file_sha256",
    "model_bytes",
    "model_sha256",
    "nearest",
    "read_demo_actions",
    "read_demos",
    "read_evaluation",
    "read_inferred",
    "read_iterations",
    "read_json",
    "read_model",
    "read_reference",
    "read_returns",
    "read_text",
    "read_transitions",
    "reading_inputs",
    "require_file",
    "schema_of",
    "write_demo_actions",
    "write_demos",
    "write_inferred",
    "write_iterations",
    "write_json",
    "write_model",
    "write_output",
    "write_png",
    "write_returns",
    "write_text",
    "write_transitions",
]
