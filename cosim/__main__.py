"""``python -m cosim``: the ``cosim`` command, for an environment without its script."""

from cosim.cli import entry

entry()
