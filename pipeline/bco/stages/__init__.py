"""Stage cores: one module per pipeline stage, typed inputs and outputs, no paths, no file I/O."""
