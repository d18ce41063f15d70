"""Imported by the fork server of ``workbench study run`` only: runs :func:`workbench.study.warm.warm_compiled`.

A fork server imports its preload modules before it forks the workers; this one's import compiles (or
loads) the stepper once so that the workers start with it (:mod:`workbench.study.warm`).  Importing it
anywhere else only costs that tiny study.
"""

from workbench.study.warm import warm_compiled

WARMED = warm_compiled()
