"""The one exception type the CLI turns into a one-line message and a non-zero exit."""


class BcoError(Exception):
    """A problem with the user's input (file, schema, data, environment) that they can fix."""
