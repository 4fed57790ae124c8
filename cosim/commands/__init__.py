"""The subcommands of ``wmr-cosim``, one module each: parse the arguments, call the library, print.

Each module has ``register(subparsers)``; :mod:`..cli` collects them. May import every other
subpackage; nothing imports from here.
"""
