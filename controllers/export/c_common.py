"""What every C export shares: the header, the API definitions, the number and array writers.

Every exported controller, linear law or MPC, has the same C API (issue 16),
so a rig program is written once against ``seat_controller.h``::

    #define SEAT_CTRL_NY 3
    extern const char *const seat_ctrl_measurements[SEAT_CTRL_NY];
    extern const double seat_ctrl_sample_time_s;
    void seat_ctrl_reset(void);
    double seat_ctrl_step(const double y[SEAT_CTRL_NY]);   /* force command in N, saturated */
    void seat_ctrl_set_offsets(const double offsets[SEAT_CTRL_NY]);  /* subtracted from y before every step */
    int  seat_ctrl_calibrate(const double *rows, int n);             /* n samples at rest: sets the offsets */
    unsigned long seat_ctrl_fault_count(void);                       /* steps whose y held a non-finite value */

:func:`header_text` writes that header (the last three lines from
:func:`guard_declarations`), :func:`api_definitions` the two constants'
definitions for the ``.c`` file, :func:`guard_c` the offsets, the
calibration and the NaN guard (issue 22; docs/export.md, "Wiring a board") and
:func:`endstop_c` the end-stop guard, each once for every export, from the
templates ``seat_controller.h.in``, ``guard.h.in``, ``api.c.in``, ``guard.c.in`` and
``endstop.c.in`` (:mod:`controllers.export.templates`; :func:`endstop_values` fills
an export template's end-stop fields).  :func:`footprint` compiles an export with
``cc -std=c99 -Os`` and measures it with ``size``.  Numbers are written so the C
constant is the Python value exactly: ``repr(float)`` (the shortest decimal
that reads back as the same double) in double precision, the shortest decimal
of the value rounded to ``float``, with an ``f`` suffix, in single precision.

:func:`compile_shared` builds an export into a shared library with the
system compiler and :class:`CompiledController` drives it through ``ctypes``
as a simulator-compatible controller (the tests and ``benchmarks/bench_mpc.py``).
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Sequence

import numpy as np

from workbench.errors import InputError
from workbench.physics.guard import D_MIN_M, FLOOR_SPEEDS_MPS

from .templates import render

__all__ = [
    "HEADER_NAME",
    "PRECISIONS",
    "SOURCE_NAME",
    "CompiledController",
    "DECAY_S",
    "HOLD_S",
    "CALIBRATE_EMPTY",
    "CALIBRATE_NONFINITE",
    "api_definitions",
    "c_static_array",
    "c_static_int_array",
    "endstop_c",
    "endstop_values",
    "guard_c",
    "guard_declarations",
    "c_array",
    "c_number",
    "c_type",
    "check_precision",
    "compile_shared",
    "c_defines",
    "find_compiler",
    "footprint",
    "header_text",
]

#: File names of the API's header and of the controller's source.
HEADER_NAME = "seat_controller.h"
SOURCE_NAME = "seat_controller.c"
#: Arithmetic an export can be written in.
PRECISIONS = ("double", "single")

_NAME = re.compile(r"^[A-Za-z0-9_]+$")


def check_precision(precision: str) -> str:
    """Return ``precision`` if it is ``"double"`` or ``"single"``.

    Raises
    ------
    InputError
        For anything else.
    """
    if precision not in PRECISIONS:
        raise InputError(f"--precision must be double or single, got {precision!r}")
    return precision


def c_type(precision: str) -> str:
    """The C type of the arithmetic: ``"double"`` or ``"float"``."""
    return "double" if check_precision(precision) == "double" else "float"


def c_number(value: float, precision: str = "double") -> str:
    """One finite number as a C constant equal to ``value`` (rounded to float in single precision).

    Parameters
    ----------
    value : float
    precision : {"double", "single"}

    Returns
    -------
    str
        ``repr`` of the double (always has a ``.`` or an exponent, so it is
        a floating constant); in single precision the shortest text of the
        float32 value with an ``f`` suffix.

    Raises
    ------
    InputError
        For a non-finite value (C99 has no literal for it).
    """
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"C export: cannot write the non-finite number {v!r} as a C constant")
    if check_precision(precision) == "single":
        # numpy's shortest text that reads back as the same float32 (always a '.' or an exponent).
        f32 = np.float32(v)
        if not np.isfinite(f32):
            raise InputError(f"C export: {v!r} overflows single precision")
        return str(f32) + "f"
    return repr(v)


def c_array(values, precision: str = "double", indent: str = "    ", per_line: int | None = None) -> str:
    """A C initialiser ``{...}`` of a 1-D or 2-D array, one row per line.

    Parameters
    ----------
    values : array_like, 1-D or 2-D, not empty
    precision : {"double", "single"}
    indent : str
        Prefix of each row's line in a 2-D initialiser (and of each line of a
        1-D one broken with ``per_line``).
    per_line : int, optional
        For a 1-D array: this many numbers per line (a long flat array, such
        as a matrix stored row-major, stays readable); all on one line if not given.

    Returns
    -------
    str
    """
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1 and per_line:
        chunks = [", ".join(c_number(v, precision) for v in arr[i:i + per_line])
                  for i in range(0, arr.size, per_line)]
        return "{\n" + ",\n".join(indent + c for c in chunks) + "\n}"
    if arr.ndim == 1:
        return "{" + ", ".join(c_number(v, precision) for v in arr) + "}"
    rows = [indent + c_array(row, precision) for row in arr]
    return "{\n" + ",\n".join(rows) + "\n}"


def c_static_array(name: str, values, precision: str, ctype: str = "seat_real") -> str:
    """``static const CTYPE NAME[size] = {...};`` and a newline: an array stored flat (a matrix row-major),
    six numbers per line, for a template's ``@ARRAYS@``.

    Parameters
    ----------
    name : str
        The C name.
    values : array_like
        Flattened row-major.
    precision : {"double", "single"}
    ctype : str
        The element type's C name.

    Returns
    -------
    str
    """
    arr = np.asarray(values, dtype=float).ravel()
    return f"static const {ctype} {name}[{arr.size}] = {c_array(arr, precision, per_line=6)};\n"


def c_static_int_array(name: str, values) -> str:
    """``static const int NAME[size] = {...};`` and a newline, twenty integers per line.

    Parameters
    ----------
    name : str
    values : array_like of int

    Returns
    -------
    str
    """
    arr = [int(v) for v in np.asarray(values).ravel()]
    lines = [", ".join(str(v) for v in arr[i:i + 20]) for i in range(0, len(arr), 20)]
    return f"static const int {name}[{len(arr)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def _check_measurements(measurements: Sequence[str]) -> tuple[str, ...]:
    names = tuple(measurements)
    if not names:
        # C99 has no zero-length arrays (6.7.5.2): the caller pads the law (see c_linear).
        raise InputError("C export: the API needs at least one measurement (SEAT_CTRL_NY >= 1)")
    for n in names:
        if not isinstance(n, str) or not _NAME.match(n):
            raise InputError(f"C export: measurement name {n!r} is not a plain identifier")
    return names


def header_text(measurements: Sequence[str], sample_time_s: float, *, what: str = "",
                declarations: Sequence[str] = ()) -> str:
    """The text of ``seat_controller.h``, the same for every exported controller.

    Parameters
    ----------
    measurements : sequence of str
        What ``y`` holds, in order (at least one name; letters, digits, ``_``).
    sample_time_s : float
        Controller period, s (for the comment; the value is defined in the ``.c``).
    what : str, optional
        One line saying what the controller is (family, design), for the comment.
    declarations : sequence of str, optional
        Lines after the API's declarations, for what a controller offers
        beyond the API (the MPC's fallback counter, with its comment).

    Returns
    -------
    str
    """
    names = _check_measurements(measurements)
    ts = float(sample_time_s)
    return render("seat_controller.h.in", HAS_WHAT=bool(what), WHAT=what, SAMPLE_TIME_S=repr(ts),
                  RATE_HZ=f"{1.0 / ts:g}", MEASUREMENTS=", ".join(names), NY=len(names),
                  GUARD_DECLARATIONS="".join(line + "\n" for line in guard_declarations()),
                  DECLARATIONS="".join(line + "\n" for line in declarations))


def api_definitions(measurements: Sequence[str], sample_time_s: float) -> str:
    """The definitions of ``seat_ctrl_measurements`` and ``seat_ctrl_sample_time_s`` for the ``.c`` file.

    Parameters
    ----------
    measurements : sequence of str
    sample_time_s : float
        Controller period, s (positive, finite).

    Returns
    -------
    str
    """
    names = _check_measurements(measurements)
    ts = float(sample_time_s)
    if not (math.isfinite(ts) and ts > 0):
        raise InputError(f"C export: sample_time_s must be positive and finite, got {ts!r}")
    return render("api.c.in", MEASUREMENTS=", ".join(f'"{n}"' for n in names), SAMPLE_TIME_S=c_number(ts))


#: After a step whose ``y`` held a non-finite value, the command holds for this long, s ...
HOLD_S = 0.02
#: ... then falls linearly to zero over this long, s (and stays there while the fault lasts).
DECAY_S = 0.1
#: ``seat_ctrl_calibrate``'s error codes: ``n < 1`` (or no rows), a non-finite value in a row.
CALIBRATE_EMPTY = -1
CALIBRATE_NONFINITE = -2


def guard_declarations(arg_type: str = "double") -> tuple[str, ...]:
    """The header lines of the offsets, calibration and fault counter every export has (issue 22).

    Parameters
    ----------
    arg_type : str
        The C type ``seat_ctrl_step`` takes ``y`` in (``"double"`` in every export of this
        package; an export whose API takes ``float`` passes ``"float"``).

    Returns
    -------
    tuple of str
        Lines for ``seat_controller.h`` (:func:`header_text` puts them after ``seat_ctrl_step``).
    """
    return tuple(render("guard.h.in", ARG=arg_type, CALIBRATE_EMPTY=CALIBRATE_EMPTY,
                        CALIBRATE_NONFINITE=CALIBRATE_NONFINITE).splitlines())


def guard_c(sample_time_s: float, *, arg_type: str = "double", hold_s: float = HOLD_S,
            decay_s: float = DECAY_S) -> str:
    """C text of the measurement offsets, the calibration and the NaN guard, for an export's ``.c`` file.

    Written once (``templates/guard.c.in``) and used by every export (the linear law's and the MPC's).  It defines
    the API's ``seat_ctrl_set_offsets``, ``seat_ctrl_calibrate`` and ``seat_ctrl_fault_count``
    (declared by :func:`guard_declarations`) and three ``static`` helpers the export's own
    ``seat_ctrl_reset`` and ``seat_ctrl_step`` call::

        static void seat_guard_reset(void);
            /* from seat_ctrl_reset: forgets the last sample, the hold and the fault count (keeps the offsets) */
        static int seat_guard_input(const ARG y[SEAT_CTRL_NY], double yc[SEAT_CTRL_NY]);
            /* yc = y - offsets, each non-finite channel replaced by its last finite value
               (0, i.e. the calibrated rest value, before any); returns 1 when y held a
               non-finite value (and counts the step), else 0 */
        static double seat_guard_output(int faulted, double command);
            /* a sound step: remembers and returns command; a faulted one: the last sound
               command, held for SEAT_CTRL_HOLD_STEPS, then falling linearly to 0 over
               SEAT_CTRL_DECAY_STEPS, then 0 */

    The step then runs its law on ``yc`` (the linear law; the MPC instead skips its Kalman
    measurement update on a faulted step, keeping the observer's prediction) and tells its
    state the command ``seat_guard_output`` returned (the force delivered), so a NaN never
    reaches the state and the law recovers on the first finite sample.  The hold and decay are
    ``round(hold_s / sample_time_s)`` and ``round(decay_s / sample_time_s)`` steps (at least 1),
    macros a build can override (``-DSEAT_CTRL_HOLD_STEPS=...``).
    ``seat_ctrl_calibrate`` checks every value first: for ``n < 1``, ``rows == NULL`` or a
    non-finite value it returns :data:`CALIBRATE_EMPTY` or :data:`CALIBRATE_NONFINITE` and
    changes nothing; else the offsets become each channel's mean over the rows (computed
    about the first row, so 9.81 m/s^2 plus small noise keeps its digits) and it returns 0.

    Parameters
    ----------
    sample_time_s : float
        The controller's period, s.
    arg_type : str
        The C type of ``y`` in ``seat_ctrl_step`` (``"double"``, or ``"float"`` for an API in float).
    hold_s, decay_s : float
        The hold and the decay of the command after a non-finite sample, s (non-negative).

    Returns
    -------
    str
        C99 (no library call; the non-finite test is ``v == v && v - v == 0``, so the
        export must not be compiled with ``-ffast-math``).  It needs ``SEAT_CTRL_NY`` from
        ``seat_controller.h`` and defines names starting ``seat_guard_`` and ``SEAT_CTRL_``.
    """
    ts = float(sample_time_s)
    if not (math.isfinite(ts) and ts > 0):
        raise InputError(f"C export: sample_time_s must be positive and finite, got {ts!r}")
    if not (math.isfinite(hold_s) and math.isfinite(decay_s) and hold_s >= 0 and decay_s >= 0):
        raise InputError(f"C export: hold_s and decay_s must be non-negative, got {hold_s!r}, {decay_s!r}")
    hold = max(1, round(hold_s / ts))
    decay = max(1, round(decay_s / ts))
    return render("guard.c.in", ARG=arg_type, HOLD_STEPS=hold, HOLD_S=f"{hold_s:g}", DECAY_STEPS=decay,
                  DECAY_S=f"{decay_s:g}")


def c_defines(sources: dict[str, str]) -> dict[str, int]:
    """The integer ``#define NAME VALUE`` lines of an export's header and controller source.

    What the operation counts (:func:`controllers.export.c_linear.linear_ops_per_step`,
    :func:`controllers.export.c_mpc.mpc_ops_per_step`) read the sizes from, so they count what was written.
    """
    text = sources.get(HEADER_NAME, "") + "\n" + sources.get(SOURCE_NAME, "")
    return {k: int(v) for k, v in re.findall(r"^#define\s+(\w+)\s+\(?(-?\d+)L?\)?", text, re.M)}


#: Floating-point operations (add, subtract, multiply, divide, compare) of the guard
#: (:func:`guard_c`) per measurement and per step: the offset, the finite test (a
#: subtraction and two comparisons); and of the held or decaying command.
GUARD_OPS_PER_MEASUREMENT = 4
GUARD_OPS = 2


def find_compiler() -> str | None:
    """The system C compiler: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH; ``None`` if none."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def compile_shared(sources: dict[str, str], folder, *, name: str = "seat_controller",
                   flags: Sequence[str] = ()) -> Path:
    """Write an export's files into ``folder`` and build them into a shared library.

    Parameters
    ----------
    sources : dict of str to str
        File name -> text (:func:`controllers.export.c_sources`).
    folder : path-like
        Where the files and the library go (an empty folder of its own: a
        library loaded once is not reloaded from the same path).
    name : str
        The library is ``lib<name>.so``.
    flags : sequence of str
        Extra compiler flags (e.g. ``-Werror``).

    Returns
    -------
    pathlib.Path
        The library, built with ``-std=c99 -O2 -shared -fPIC ... -lm``.

    Raises
    ------
    InputError
        No compiler on the machine, or the compiler failed (its first lines).
    """
    cc = find_compiler()
    if cc is None:
        raise InputError("no C compiler found (set CC, or install cc/gcc/clang)")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for file_name, text in sources.items():
        (folder / file_name).write_text(text, encoding="utf-8")
    lib = folder / f"lib{name}.so"
    c_files = sorted(str(folder / f) for f in sources if f.endswith(".c"))
    cmd = [cc, "-std=c99", "-O2", "-shared", "-fPIC", *flags, "-o", str(lib), *c_files, "-lm"]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0 or run.stderr.strip():
        first = " | ".join(run.stderr.strip().splitlines()[:3])
        raise InputError(f"C export: {' '.join(cmd)} failed: {first}")
    return lib


def footprint(sources: dict[str, str]) -> dict:
    """Code size and static data of an export: compiled with ``cc -std=c99 -Os -c`` and measured with ``size``.

    Parameters
    ----------
    sources : dict of str to str
        File name -> text (:func:`controllers.export.c_sources`).

    Returns
    -------
    dict
        ``code_bytes`` (``size``'s text: code and constants, which a board keeps in flash),
        ``ram_bytes`` (data + bss: the static variables), ``measured`` (True when a compiler
        and ``size`` were there) and ``method`` (how: the command line, or "estimated ...").
        Without a compiler or ``size`` both are estimated from the sources: every numeric
        constant in a ``static const`` initialiser at the arithmetic's width plus 2 KB of code per
        ``.c`` file, and every non-``const`` static array at its declared size; ``measured`` is False.

    Raises
    ------
    InputError
        The compiler failed (its first lines).
    """
    import tempfile

    cc, size = find_compiler(), shutil.which("size")
    c_files = sorted(f for f in sources if f.endswith(".c"))
    if cc is not None and size is not None:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            for file_name, text in sources.items():
                (folder / file_name).write_text(text, encoding="utf-8")
            objects = []
            for f in c_files:
                obj = folder / (f[:-2] + ".o")
                cmd = [cc, "-std=c99", "-Os", "-c", "-o", str(obj), str(folder / f)]
                run = subprocess.run(cmd, capture_output=True, text=True)
                if run.returncode != 0:
                    first = " | ".join(run.stderr.strip().splitlines()[:3])
                    raise InputError(f"C export: {' '.join(cmd)} failed: {first}")
                objects.append(str(obj))
            run = subprocess.run([size, "-B", *objects], capture_output=True, text=True)
            if run.returncode == 0:
                text_b = data_b = bss_b = 0
                for line in run.stdout.splitlines()[1:]:
                    fields = line.split()
                    text_b, data_b, bss_b = text_b + int(fields[0]), data_b + int(fields[1]), bss_b + int(fields[2])
                return {"code_bytes": text_b, "ram_bytes": data_b + bss_b, "measured": True,
                        "method": f"{Path(cc).name} -std=c99 -Os -c, {Path(size).name} -B (text; data + bss)"}
    return _estimated_footprint(sources, c_files)


_STATIC_CONST = re.compile(r"static\s+const\s+(\w+)\s+\w+(?:\[[^\]]*\])+\s*=\s*\{(.*?)\};", re.S)
_STATIC_VAR = re.compile(r"^static\s+(?!const\b)(\w+)\s+\w+((?:\[\s*\w+\s*\])+)\s*;", re.M)
_DEFINE = re.compile(r"^#define\s+(\w+)\s+(\d+)\s*$", re.M)
_WIDTH = {"double": 8, "float": 4, "int": 4, "long": 8, "casadi_real": 8, "casadi_int": 8, "real_t": 8,
          "seat_real": 8, "char": 1}


def _estimated_footprint(sources: dict[str, str], c_files) -> dict:
    """:func:`footprint` without a compiler: constants and static arrays counted in the sources."""
    single = any("typedef float" in sources[f] for f in c_files)
    width = dict(_WIDTH, real_t=4 if single else 8, seat_real=4 if single else 8, casadi_real=4 if single else 8)
    code = ram = 0
    for f in c_files:
        text = sources[f]
        code += 2048
        for ctype, body in _STATIC_CONST.findall(text):
            code += width.get(ctype, 8) * len(re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?f?", body))
        defines = {k: int(v) for k, v in _DEFINE.findall(sources.get(HEADER_NAME, "") + text)}
        for ctype, dims in _STATIC_VAR.findall(text):
            sizes = [int(d) if d.isdigit() else defines.get(d, 1) for d in re.findall(r"\w+", dims)]
            ram += width.get(ctype, 8) * int(np.prod(sizes))
    return {"code_bytes": int(code), "ram_bytes": int(ram), "measured": False,
            "method": "estimated (no C compiler or no size on this machine): constants and static arrays "
                      "counted in the sources"}


class CompiledController:
    """A compiled export driven through ``ctypes``: ``reset``, ``step``, ``measurement_names``, ``sample_time_s``.

    Parameters
    ----------
    library : path-like
        What :func:`compile_shared` built.
    name : str
        For results and messages.
    """

    def __init__(self, library, name: str = "exported C"):
        self._lib = ctypes.CDLL(str(library))
        ny = int(self._lib_ny())
        names = (ctypes.c_char_p * ny).in_dll(self._lib, "seat_ctrl_measurements")
        self.measurement_names = tuple(n.decode() for n in names)
        self.sample_time_s = float(ctypes.c_double.in_dll(self._lib, "seat_ctrl_sample_time_s").value)
        self.name = name
        self._step = self._lib.seat_ctrl_step
        self._step.restype = ctypes.c_double
        self._step.argtypes = [ctypes.POINTER(ctypes.c_double)]
        self._lib.seat_ctrl_reset.restype = None
        self._lib.seat_ctrl_set_offsets.restype = None
        self._lib.seat_ctrl_set_offsets.argtypes = [ctypes.POINTER(ctypes.c_double)]
        self._lib.seat_ctrl_calibrate.restype = ctypes.c_int
        self._lib.seat_ctrl_calibrate.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int]
        self._lib.seat_ctrl_fault_count.restype = ctypes.c_ulong
        self._lib.seat_ctrl_fault_count.argtypes = []
        self._y = (ctypes.c_double * ny)()
        self.n_measurements = ny

    def _lib_ny(self) -> int:
        # SEAT_CTRL_NY is a macro, not a symbol: the array's size is read from the header beside the library.
        header = Path(self._lib._name).parent / HEADER_NAME
        match = re.search(r"#define SEAT_CTRL_NY (\d+)", header.read_text(encoding="utf-8"))
        if match is None:
            raise InputError(f"{header}: no SEAT_CTRL_NY")
        return int(match.group(1))

    def reset(self) -> None:
        """``seat_ctrl_reset()``."""
        self._lib.seat_ctrl_reset()

    def step(self, measurement) -> float:
        """``seat_ctrl_step(y)``: the force command, N."""
        self._y[:] = [float(v) for v in measurement]
        return float(self._step(self._y))

    def set_offsets(self, offsets) -> None:
        """``seat_ctrl_set_offsets(offsets)``: one value per measurement, subtracted from ``y`` before every step.

        Raises
        ------
        InputError
            Not one value per measurement.
        """
        values = np.asarray(offsets, dtype=float).ravel()
        if values.size != self.n_measurements:
            raise InputError(f"{self.name}: set_offsets needs {self.n_measurements} values, got {values.size}")
        self._lib.seat_ctrl_set_offsets((ctypes.c_double * values.size)(*values))

    def calibrate(self, rows) -> int:
        """``seat_ctrl_calibrate(rows, n)`` on an ``(n, SEAT_CTRL_NY)`` array of samples at rest.

        Returns
        -------
        int
            0, or ``SEAT_CTRL_CALIBRATE_EMPTY`` (:data:`CALIBRATE_EMPTY`, ``n < 1``) or
            ``SEAT_CTRL_CALIBRATE_NONFINITE`` (:data:`CALIBRATE_NONFINITE`), the offsets then unchanged.

        Raises
        ------
        InputError
            Rows of another width than the measurements.
        """
        arr = np.ascontiguousarray(np.asarray(rows, dtype=float).reshape(-1, self.n_measurements)
                                   if np.size(rows) else np.zeros((0, self.n_measurements)))
        if arr.ndim != 2 or arr.shape[1] != self.n_measurements:
            raise InputError(f"{self.name}: calibrate needs rows of {self.n_measurements} values")
        buf = (ctypes.c_double * max(1, arr.size))(*arr.ravel())
        return int(self._lib.seat_ctrl_calibrate(buf, int(arr.shape[0])))

    def calibrate_raw(self, n: int, rows=None) -> int:
        """``seat_ctrl_calibrate(rows, n)`` with any ``n``: ``rows`` flat (``None``: a null pointer), for tests
        of the C's own checks."""
        if rows is None:
            return int(self._lib.seat_ctrl_calibrate(None, int(n)))
        flat = np.asarray(rows, dtype=float).ravel()
        return int(self._lib.seat_ctrl_calibrate((ctypes.c_double * max(1, flat.size))(*flat), int(n)))

    @property
    def fault_count(self) -> int:
        """``seat_ctrl_fault_count()``: steps since ``seat_ctrl_reset`` whose ``y`` held a non-finite value."""
        return int(self._lib.seat_ctrl_fault_count())


#: Worst-case operations of one ``seat_endstop`` call (:func:`endstop_c`), counted on its code as the
#: ops counts count (adds, multiplications, divisions, comparisons 1 each): the velocity filter 6 and its
#: flag 1, sign 2, d 4, a_req 3, the spring and damper 3, a_law 5, the gap weight 10, |s| and |v| 4, the
#: zone's start 2, its weight 10, the brake 5, the return spring 7, the blend 3, the clip 2: 67; a friction
#: compensation adds 59 (the predicted velocity 2, its sign 2, |v_p| and |a_floor| 2, 2 v_s and 2 v_f 2, four
#: smoothsteps 40, 1 - the fade 1, -sign s 2, the five products 5, the sum 1, the clip 2).
ENDSTOP_OPS = 67
ENDSTOP_FRICTION_OPS = 59
#: The floor credit adds 4 (the product, the test, the credit's product and the sum).
ENDSTOP_FLOOR_OPS = 4
#: The shock fade adds 15 (|a_floor| 2, its smoothstep 10 as the gap weight's is counted, the depth's product,
#: the difference from 1 and the force's product 3).
ENDSTOP_FADE_OPS = 15
#: The gradual engagement adds 19 (the correction, two magnitudes and three tests, the velocity's floor, the
#: fraction and its cap, the step, the force and its clip; the distance to the stop is a_req's).
ENDSTOP_ENGAGE_OPS = 19
#: A distance floor that falls with the stroke speed (``min_distance_m`` above D_MIN_M) adds 13 (its smoothstep
#: 10, the difference, the product and the subtraction).
ENDSTOP_DFLOOR_OPS = 13
#: The stroke stiffening adds 20 (the envelope's update 6: the square, the test that picks its pole, the two
#: products, the difference and the sum; the test of df, the square root, its smoothstep 10, the product and the
#: sum), and the caller's stiffening force two per product (``EG_ST_TERMS``).
ENDSTOP_STIFFEN_OPS = 20
#: The stiffening's one-sided velocity factor adds 13 (the test of df's sign and the negation 2, its smoothstep
#: 10, the product).
ENDSTOP_STIFFEN_VELOCITY_OPS = 13


def endstop_ops(sources: dict[str, str]) -> int:
    """Operations of the end-stop guard in an export's ``seat_controller.c`` (0 without it)."""
    text = sources.get(SOURCE_NAME, "")
    if "seat_endstop(" not in text:
        return 0
    stiffen = ENDSTOP_STIFFEN_OPS + 2 * c_defines(sources)["EG_ST_TERMS"] if "EG_ST_B" in text else 0
    stiffen += ENDSTOP_STIFFEN_VELOCITY_OPS if "EG_ST_V" in text else 0
    return (ENDSTOP_OPS + (ENDSTOP_FRICTION_OPS if "EG_FC" in text else 0)
            + (ENDSTOP_FLOOR_OPS if "EG_FLOOR" in text else 0) + (ENDSTOP_ENGAGE_OPS if "EG_ENGAGE" in text else 0)
            + (ENDSTOP_FADE_OPS if "EG_FADE" in text else 0) + stiffen
            + (ENDSTOP_DFLOOR_OPS if "EG_DMIN_FAST" in text else 0))


def endstop_values(guard, stiffening_terms: int = 0) -> dict:
    """The values of an export template's end-stop fields: ``ENDSTOP`` (a guard is there), ``ENDSTOP_DEFS``
    (:func:`endstop_c`, or nothing), ``STROKE_INDEX`` (where the stroke is in ``y``), ``FLOOR`` with
    ``FLOOR_INDEX`` (the floor acceleration the guard's floor credit, shock fade and friction compensation read; ``0.0`` is passed
    in its place without either), and ``STIFFEN`` (the caller passes the law's stiffening force, a sum of
    ``stiffening_terms`` products; :mod:`controllers.stiffening`).

    Every export template (``linear.c.in``, ``mpc.c.in``, ``mpc_mcu.c.in``) places the guard's
    definitions with ``@ENDSTOP_DEFS@`` and its reset and call in ``@IF ENDSTOP@`` blocks.

    Parameters
    ----------
    guard : controllers.endstop.EndstopGuard or None
    stiffening_terms : int, optional
        0: the law has no stiffening.

    Returns
    -------
    dict
    """
    if guard is None:
        return {"ENDSTOP": False, "ENDSTOP_DEFS": "", "FLOOR": False, "STIFFEN": False}
    floor = _reads_floor(guard)
    return {"ENDSTOP": True, "ENDSTOP_DEFS": endstop_c(guard, stiffening_terms), "STROKE_INDEX": int(guard.stroke_index),
            "FLOOR": floor, "FLOOR_INDEX": int(guard.floor_index), "STIFFEN": stiffening_terms > 0}


def mpc_endstop_values(data, precision: str) -> tuple[str, dict]:
    """An MPC export's end-stop fields (:func:`endstop_values`) and the declaration of its stiffening gain
    ``ST_GAIN`` (one product per filter state; "" without stiffening), for ``mpc.c.in`` and ``mpc_mcu.c.in``.

    Parameters
    ----------
    data : controllers.mpc.MpcExportData
    precision : {"double", "single"}

    Returns
    -------
    declaration : str
        For the template's ``@ARRAYS@``.
    values : dict
        :func:`endstop_values` of the MPC's guard.
    """
    gain = data.stiffening_gain
    if gain is None:
        return "", endstop_values(data.guard)
    return c_static_array("ST_GAIN", gain, precision), endstop_values(data.guard, int(np.size(gain)))


def _floor_credited(guard) -> bool:
    """The guard credits the floor's deceleration: a credit above 0 and a floor acceleration it reads."""
    return guard.params.floor_credit > 0 and guard.floor_index >= 0


def _floor_faded(guard) -> bool:
    """The guard fades the law on a shock: a fade above 0 and a floor acceleration it reads."""
    return guard.params.fade_depth > 0 and guard.floor_index >= 0


def _reads_floor(guard) -> bool:
    """The guard's C takes the floor acceleration (its credit, its fade or its friction compensation uses it)."""
    return (_floor_credited(guard) or _floor_faded(guard)
            or (guard.params.friction_n > 0 and guard.floor_index >= 0))


def endstop_c(guard, stiffening_terms: int = 0) -> str:
    """C99 of the end-stop guard (:mod:`controllers.endstop`), in double precision, called after the law.

    Defines ``static void seat_endstop_reset(void)`` and ``static double seat_endstop(double f,
    double s, double a_floor)`` (the law's force ``f``, N, the stroke ``s``, m, and the floor acceleration
    ``a_floor``, m/s^2, after the offsets; unused without a floor credit, a shock fade or a friction compensation), which run
    :meth:`controllers.endstop.EndstopGuard.apply`'s arithmetic: the filtered stroke difference,
    the shock fade, ``a_req``, the gap and zone weights, the blend, the clip and the friction compensation.  With ``stiffening_terms > 0`` it is ``seat_endstop(f, df, s, a_floor)``: the
    law's stiffening force ``df`` (N) comes second, and the stroke's slow mean square and ``sqrt`` are added
    (:func:`workbench.physics.guard.stiffened_force_n`).

    Parameters
    ----------
    guard : controllers.endstop.EndstopGuard
    stiffening_terms : int, optional
        The products of the caller's stiffening force (0: no stiffening).

    Returns
    -------
    str
    """
    p = guard.params
    num = lambda v: c_number(float(v), "double")  # noqa: E731 - local shorthand
    stiffen = stiffening_terms > 0
    return render("endstop.c.in", FRICTION=p.friction_n > 0, MATH=stiffen, STIFFEN=stiffen,
                  ST_TERMS=int(stiffening_terms), ST_POLE=num(math.exp(-p.sample_time_s / p.stiffen_time_s)),
                  ST_ATTACK_POLE=num(math.exp(-p.sample_time_s / p.stiffen_attack_s)),
                  STVEL=stiffen and p.stiffen_velocity_mps > 0, ST_VELOCITY_MPS=num(p.stiffen_velocity_mps),
                  ST_FROM_M=num(p.stiffen_from_m), ST_TO_M=num(p.stiffen_to_m), ALPHA=num(p.alpha), SAMPLE_TIME_S=num(p.sample_time_s),
                  TRAVEL_M=num(p.travel_m), MARGIN_M=num(p.margin_m), ZONE_M=num(p.zone_m), MASS_KG=num(p.mass_kg),
                  ONSET_MPS2=num(p.onset_mps2), FULL_MPS2=num(p.full_mps2),
                  STIFFNESS_N_PER_M=num(p.stiffness_n_per_m), DAMPING_N_S_PER_M=num(p.damping_n_s_per_m),
                  FRICTION_N=num(p.friction_n), FRICTION_VELOCITY_MPS=num(p.friction_velocity_mps),
                  FRICTION_LEAD_S=num(p.friction_lead_s), FRICTION_ONSET_MPS2=num(p.friction_onset_mps2),
                  FRICTION_FULL_MPS2=num(p.friction_full_mps2), FRICTION_RETURN_M=num(p.friction_return_m),
                  FRICTION_FADE_MPS=num(p.friction_fade_mps),
                  FORCE_LIMIT_N=num(p.force_limit_n), DMIN_M=num(p.min_distance_m), DFLOOR=p.min_distance_m != D_MIN_M,
                  DMIN_FAST_M=num(D_MIN_M), DFLOOR_V1_MPS=num(FLOOR_SPEEDS_MPS[0]), DFLOOR_V2_MPS=num(FLOOR_SPEEDS_MPS[1]), FLOOR=_reads_floor(guard),
                  CREDIT=_floor_credited(guard), FLOOR_CREDIT=num(p.floor_credit), ENGAGE=p.engage_fraction > 0,
                  ENGAGE_FRACTION=num(p.engage_fraction), FADE=_floor_faded(guard), FADE_DEPTH=num(p.fade_depth),
                  FADE_ONSET_MPS2=num(p.fade_onset_mps2), FADE_FULL_MPS2=num(p.fade_full_mps2))
