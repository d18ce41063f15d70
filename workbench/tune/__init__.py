"""Tuning a controller or a passive seat on a study's truths: ``workbench study tune`` (docs/tuning.md).

:mod:`workbench.study.tune_spec` reads a study's ``[tune]``; :mod:`workbench.tune.evaluate` runs one
trial (the study's whole case set); :mod:`workbench.tune.tuner` runs the trials on an Optuna study in
SQLite, resumably; :mod:`workbench.tune.outputs` writes ``tune.json``, ``tuned.toml`` and ``tune.html``.
"""

from workbench.tune.evaluate import evaluate, trial_study
from workbench.tune.outputs import write_tune
from workbench.tune.tuner import run_tune

__all__ = ["evaluate", "run_tune", "trial_study", "write_tune"]
