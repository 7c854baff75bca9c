"""The `hexapod` command line: a leaf above every layer (components <- cosim <- learning <- bench <- here).

`main.py` dispatches; each command group is one module with `add_parsers(subparsers)`, which adds its
commands and returns their handlers by name; `output.py` holds what the commands share.
"""
