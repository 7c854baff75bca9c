"""The `hexapod` command line: a leaf above every layer (components <- cosim <- learning <- bench <- here).

`main.py` dispatches; each command group is one module with `add_parsers(subparsers)`, which adds its
commands and returns their handlers by name; `output.py` holds what the commands share.
"""


def entry() -> None:
    """The `hexapod` command. Ctrl-C while it starts (its imports take about a second) exits 130 with one line,
    not a traceback."""
    import sys

    try:
        from hexapod_cli.main import main
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        raise SystemExit(130) from None
    raise SystemExit(main())
