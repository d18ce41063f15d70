"""The tuner: a study's ``[tune]`` run on an Optuna study in SQLite, resumably, on processes or Dask.

``run_tune(spec, DIR)`` keeps every trial in ``DIR/tune.db`` (Optuna's RDB
storage, ``sqlite:///DIR/tune.db``), committed as each trial finishes:

- **tpe** (Optuna's TPE, each trial's constraints set by ``Trial.set_constraint``: its constraint
  violations and failed or unstable cases, so it knows an infeasible trial) and
  **cmaes** (Optuna's CMA-ES sampler on the ``cmaes`` package; no constraints:
  the value is :func:`workbench.tune.evaluate.penalised`) ask and tell in this
  process; ``workers`` trials are asked together, evaluated at once on the
  executor, and told as each finishes.  The sampler is re-created before each
  ask with the seed ``seed * 1000003 + n`` (``n``: finished trials before the
  batch plus the trial's place in it), so the next trial depends only on the
  finished trials, not on this process's history: with ``workers = 1`` a TPE
  tune killed and resumed asks the same trials as an uninterrupted one and
  ends with the same result.  With ``workers = N`` the result is deterministic
  for that ``N`` without an interruption (trials in a batch see the same finished
  trials), differs from ``N = 1``'s, and a resume after a kill mid-batch sees
  some of the batch finished that an uninterrupted run would not.  CMA-ES keeps
  its state in the database (Optuna) and resumes, but only TPE is checked to
  give the same result.
- **de** (``scipy.optimize.differential_evolution``, seeded, deferred updating,
  no polishing) has no ask/tell: every evaluated point is stored as a trial with
  its point (``de_x``); a resumed tune replays the same deterministic search and
  takes the stored trials from that cache keyed by the point, so it evaluates
  only the points not yet stored and ends with the same result.  A log-scaled
  parameter is searched in log10, an integer one linearly with ``integrality``.

A trial running when the process died stays ``RUNNING`` in the database: the
next run marks it ``FAIL``; it does not count against the budget and is never
told.  A second process on the same folder is refused (``DIR/tune.lock``, an
``fcntl.flock`` the kernel releases when the holder dies).
"""

from __future__ import annotations

import concurrent.futures as cf
import fcntl
import json
import math
import os
import sqlite3
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.tune.evaluate import evaluate, penalised

__all__ = ["DB_NAME", "LOCK_NAME", "OPTUNA_STUDY_PREFIX", "check_tune_folder", "run_tune", "study_fingerprint",
           "trial_records", "tune_lock"]

#: The database of a tune folder.
DB_NAME = "tune.db"
#: The lock file of a tune folder.
LOCK_NAME = "tune.lock"
#: Optuna study name of a study's tune: this prefix and the study's name.
OPTUNA_STUDY_PREFIX = "tune:"
#: Files a tune folder may hold (the outputs of :mod:`workbench.tune.outputs` and these).
TUNE_FILES = (DB_NAME, LOCK_NAME, "tune.json", "tuned.toml", "tune.html")


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _stored_studies(db: Path) -> list[tuple[str, dict]]:
    """(Optuna study name, user attributes) of each study in a tune database, read without Optuna."""
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            rows = con.execute("SELECT study_id, study_name FROM studies").fetchall()
            out = []
            for sid, name in rows:
                attrs = dict(con.execute("SELECT key, value_json FROM study_user_attributes WHERE study_id = ?",
                                         (sid,)).fetchall())
                out.append((name, {k: json.loads(v) for k, v in attrs.items()}))
            return out
        finally:
            con.close()
    except (sqlite3.Error, ValueError) as exc:
        raise InputError(f"{db}: is no tune database ({exc})") from None


def study_fingerprint(spec) -> str:
    """SHA-256 of the study file's TOML without ``[tune] budget``: what the trials depend on (a tune may be
    resumed with a larger budget, not with other cases, parameters or method)."""
    import hashlib
    import tomllib

    doc = tomllib.loads(spec.text)
    doc.get("tune", {}).pop("budget", None)
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def check_tune_folder(out_dir, spec) -> None:
    """Refuse a folder that holds another study's tune, or files that are no tune's.

    A tune of the same study made from a different study file (:func:`study_fingerprint`: anything but
    ``[tune] budget`` changed) is refused too: its trials ran other cases or another search.

    Raises
    ------
    InputError
        One line naming the folder and what it holds.
    """
    out = Path(out_dir)
    if not out.exists():
        return
    if not out.is_dir():
        raise InputError(f"{out}: is not a folder")
    db = out / DB_NAME
    if db.is_file():
        stored = _stored_studies(db)
        names = [n[len(OPTUNA_STUDY_PREFIX):] if n.startswith(OPTUNA_STUDY_PREFIX) else n for n, _ in stored]
        if stored and spec.name not in names:
            raise InputError(f"{out}: holds the tune of study '{names[0]}', not '{spec.name}'; choose another --out")
        for n, attrs in stored:
            if n == OPTUNA_STUDY_PREFIX + spec.name and attrs.get("study_fingerprint") not in (None,
                                                                                          study_fingerprint(spec)):
                raise InputError(f"{out}: holds a tune of study '{spec.name}' made from another version of "
                                 f"{spec.path} (more than [tune] budget changed); choose another --out")
        return
    tune_json = out / "tune.json"
    if tune_json.is_file():
        try:
            old = json.loads(tune_json.read_text())["study"]["name"]
        except (ValueError, KeyError, TypeError):
            old = None
        if old != spec.name:
            raise InputError(f"{out}: holds the tune of study {old!r}, not '{spec.name}'; choose another --out")
        return
    others = [p.name for p in out.iterdir() if p.name not in TUNE_FILES]
    if others:
        raise InputError(f"{out}: is not empty and holds no tune (e.g. {others[0]}); choose another --out")


@contextmanager
def tune_lock(out_dir):
    """Hold ``DIR/tune.lock`` (``fcntl.flock``, exclusive, not waiting) for the block.

    Raises
    ------
    InputError
        Another process holds it.
    """
    path = Path(out_dir) / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"{out_dir}: another 'workbench study tune' is running on this folder "
                             f"({LOCK_NAME} is locked)") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        os.close(fd)  # releases the lock


def _distributions(tune):
    import optuna

    out = {}
    for p in tune.parameters:
        if p.type == "int":
            out[p.name] = optuna.distributions.IntDistribution(int(p.low), int(p.high), log=p.scale == "log")
        else:
            out[p.name] = optuna.distributions.FloatDistribution(p.low, p.high, log=p.scale == "log")
    return out


def _sampler(tune, n: int):
    import optuna

    seed = (tune.seed * 1000003 + n) % (2 ** 32)
    if tune.method == "tpe":
        return optuna.samplers.TPESampler(seed=seed)  # it reads each trial's constraints (Trial.set_constraint)
    return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)


def _user_attrs(result: dict, tune) -> dict:
    attrs = {"objective": result["objective"], "feasible": result["feasible"],
             "violations": result["violations"], "bad_cases": result["bad_cases"],
             "cases": result["cases"], "duration_s": result["duration_s"]}
    return _jsonable(attrs)


def _constraints(result: dict, tune) -> dict:
    """A trial's constraints as Optuna keeps them (<= 0: holds): each constraint's largest violation over the
    cases, and the number of failed or unstable cases."""
    out = {f"{i + 1}: {c.text}": float(v) for i, (c, v) in enumerate(zip(tune.constraints, result["violations"]))}
    out["failed or unstable cases"] = float(result["bad_cases"])
    return out


def _value(result: dict, tune) -> float:
    """The value a sampler sees: the objective (TPE, which has the constraints), else the penalised one."""
    return float(result["objective"] if tune.method == "tpe" else penalised(result))


def _open_study(spec, out: Path):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{out / DB_NAME}",
                                         engine_kwargs={"connect_args": {"timeout": 60}})
    study = optuna.create_study(storage=storage, study_name=OPTUNA_STUDY_PREFIX + spec.name,
                                direction="minimize", load_if_exists=True, sampler=_sampler(spec.tune, 0))
    if "study_sha256" not in study.user_attrs:
        study.set_user_attr("study_name", spec.name)
        study.set_user_attr("study_sha256", spec.sha256)
        study.set_user_attr("study_fingerprint", study_fingerprint(spec))
        study.set_user_attr("tune", _jsonable(spec.tune.to_dict()))
    # A trial that was running when a process died: failed, never told, not counted.
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        storage.set_trial_system_attr(t._trial_id, "fail_reason", "running when an earlier process died")
        storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL)
    return study


def _finished(study) -> list:
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def _best_text(study) -> str:
    feas = [t.user_attrs["objective"] for t in _finished(study) if t.user_attrs.get("feasible")]
    return f"best {min(feas):.4g}" if feas else "no feasible trial yet"


def _optuna_loop(spec, study, executor, batch: int, bar) -> None:
    import optuna

    tune = spec.tune
    dists = _distributions(tune)
    while (n := len(_finished(study))) < tune.budget:
        k = min(batch, tune.budget - n)
        trials = []
        for i in range(k):
            study.sampler = _sampler(tune, n + i)
            trials.append(study.ask(dists))
        futures = {executor.submit(evaluate, spec, dict(t.params)): t for t in trials}
        told = set()
        try:
            for fut in cf.as_completed(futures):
                t = futures[fut]
                result = fut.result()
                for key, value in _user_attrs(result, tune).items():
                    t.set_user_attr(key, value)
                if tune.method == "tpe":  # CMA-ES has no constraints: its value is penalised
                    for key, value in _constraints(result, tune).items():
                        t.set_constraint(key, value)
                study.tell(t, _value(result, tune))
                told.add(t.number)
                bar.update(1)
                bar.set_postfix_str(_best_text(study), refresh=True)
        finally:
            for t in trials:
                if t.number not in told:  # an exception here (not a kill): the trial failed, not counted
                    study.tell(t, state=optuna.trial.TrialState.FAIL)


class _BudgetSpent(Exception):
    """Differential evolution stops when the budget is spent."""


def _de_loop(spec, study, executor, batch: int, bar) -> None:
    import optuna
    from scipy.optimize import differential_evolution

    tune = spec.tune
    dists = _distributions(tune)
    params = tune.parameters
    logs = [p.scale == "log" and p.type != "int" for p in params]
    bounds = [(math.log10(p.low), math.log10(p.high)) if lg else (p.low, p.high) for p, lg in zip(params, logs)]
    integrality = [p.type == "int" for p in params]
    cache = {tuple(t.user_attrs["de_x"]): t for t in _finished(study) if "de_x" in t.user_attrs}
    spent = [0]

    def to_params(x) -> dict:
        out = {}
        for p, lg, v in zip(params, logs, x):
            v = 10.0 ** float(v) if lg else float(v)
            out[p.name] = int(round(v)) if p.type == "int" else min(max(v, p.low), p.high)
        return out

    def evaluate_all(_func, xs):
        xs = [tuple(float(v) for v in x) for x in xs]
        if spent[0] >= tune.budget:
            raise _BudgetSpent
        xs_now = xs[: tune.budget - spent[0]]
        todo = list(dict.fromkeys(x for x in xs_now if x not in cache))
        running: dict = {}
        while todo or running:
            while todo and len(running) < batch:  # at most `batch` in flight: each stored as it finishes
                x = todo.pop(0)
                running[executor.submit(evaluate, spec, to_params(x))] = x
            finished, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                x = running.pop(fut)
                result = fut.result()
                attrs = {**_user_attrs(result, tune), "de_x": list(x)}
                frozen = optuna.trial.create_trial(params=to_params(x), distributions=dists,
                                                   value=penalised(result), user_attrs=attrs,
                                                   constraints=_constraints(result, tune))
                study.add_trial(frozen)
                cache[x] = frozen
                bar.update(1)
                bar.set_postfix_str(_best_text(study), refresh=True)
        spent[0] += len(xs_now)
        values = [cache[x].value for x in xs_now]
        if len(xs_now) < len(xs):
            raise _BudgetSpent
        return values

    ndim = len(params)
    popsize = max(4, min(15, tune.budget // (10 * ndim)))  # about ten generations in the budget
    try:
        differential_evolution(lambda x: 0.0, bounds, maxiter=100000, popsize=popsize, tol=0.0, atol=0.0,
                               rng=np.random.default_rng(tune.seed), polish=False, updating="deferred",
                               workers=evaluate_all, integrality=integrality, init="latinhypercube")
    except _BudgetSpent:
        pass


def trial_records(study) -> list[dict]:
    """Every finished trial of a tune's study as tune.json lists it, in trial order."""
    out = []
    for t in _finished(study):
        a = t.user_attrs
        out.append({"number": t.number, "params": dict(t.params), "objective": a.get("objective"),
                    "feasible": a.get("feasible"), "violations": a.get("violations"),
                    "bad_cases": a.get("bad_cases"), "duration_s": a.get("duration_s"), "value": t.value,
                    "cases": a.get("cases")})
    return sorted(out, key=lambda r: r["number"])


def run_tune(spec, out_dir, *, workers: int = 1, scheduler: str | None = None, progress: bool = True,
             start_method: str = "spawn") -> dict:
    """Run (or resume) a study's tune in ``out_dir`` until its budget of finished trials.

    Parameters
    ----------
    spec : StudySpec
        A loaded study with ``[tune]``.
    out_dir : path-like
        The tune folder (``tune.db``, ``tune.lock``; :func:`workbench.tune.outputs.write_tune` adds the outputs).
    workers : int
        Trials evaluated at once on local processes (1: in this process).
    scheduler : str, optional
        A Dask scheduler's address: the trials run on its cluster (``workers`` at once, at least 1).
    progress : bool
        A progress bar on stderr with the best feasible objective.
    start_method : str
        How local worker processes start (:func:`workbench.study.runner.run_study`).

    Returns
    -------
    dict
        ``trials`` (:func:`trial_records`), ``default`` (the study's own design evaluated the same way),
        ``executor``, ``study`` (the Optuna study).

    Raises
    ------
    InputError
        No ``[tune]``; a folder holding another study's tune (before anything is written); another
        process on the folder.
    """
    from tqdm import tqdm

    from workbench.study.runner import _executor

    if spec.tune is None:
        raise InputError(f"{spec.path}: has no [tune] table (see docs/tuning.md)")
    out = Path(out_dir)
    check_tune_folder(out, spec)
    executor, close, label = _executor(workers, scheduler, start_method)  # refuses a bad --workers first
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tune_lock(out):
            study = _open_study(spec, out)
            done = len(_finished(study))
            bar = tqdm(total=spec.tune.budget, initial=min(done, spec.tune.budget), desc=f"{spec.name}: tune",
                       unit="trial", file=sys.stderr, disable=not progress, dynamic_ncols=True)
            bar.set_postfix_str(_best_text(study))
            try:
                if spec.tune.method == "de":
                    _de_loop(spec, study, executor, max(1, workers), bar)
                else:
                    _optuna_loop(spec, study, executor, max(1, workers), bar)
            finally:
                bar.close()
            if "default" not in study.user_attrs:  # the study's own design, for the report's comparison
                study.set_user_attr("default", _jsonable(evaluate(spec, {})))
            return {"trials": trial_records(study), "default": study.user_attrs["default"], "executor": label,
                    "study": study}
    finally:
        close()
