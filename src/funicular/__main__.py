"""``python -m funicular`` is the ``funicular`` command."""

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the command line itself is still being imported
    import sys

    print("funicular: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
