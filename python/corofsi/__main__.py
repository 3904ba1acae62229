"""``python -m corofsi``: the same as the ``corofsi`` command (see :mod:`corofsi.cli`)."""

from corofsi.cli import console

console()
