"""Sub-commands of the ``funicular`` command, one module each (see :mod:`funicular.cli`)."""
