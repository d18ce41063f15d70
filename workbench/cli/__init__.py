"""Command-line interface: a thin layer over library functions.

Each subcommand is a module with ``add_parser`` and ``run``; packages that
build on the workbench (the controllers) add theirs through the
``seat_workbench.commands`` entry point (:mod:`workbench.plugins`).
"""
