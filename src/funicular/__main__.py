"""``python -m funicular`` is the ``funicular`` command."""

from .cli import main

raise SystemExit(main())
