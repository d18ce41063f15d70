"""Names users give, as python-control system names, file names and figure text.

Run, rig, study, occupant, input and controller names are labels: whatever
a user or a file system allows (dots, spaces, accents, a leading digit).  The
label is what JSON, reports, file names and messages show.  Three consumers
need more than a label:

python-control system names (:func:`system_name`)
    python-control 0.10 refuses a '.' in a system name (``a.b`` means signal
    ``b`` of system ``a`` in an interconnection), reads a leading '-' in a
    signal spec as a sign, treats ``sys[N]`` as its own generic names (a
    duplicate is copied silently) and appends ``$copy``, ``$sampled``... to
    names itself.  A name of word characters only (letters of any script,
    digits, '_') is none of these.
File stems (:func:`file_stem`)
    A run is ``NAME.csv`` + ``NAME.json``: its name must be a single
    non-empty path component the file system accepts.
File-name slugs (:func:`slug`, :func:`unique_slugs`)
    Study outputs (time-series CSVs, figures) are named after case labels,
    kept readable but free of separators.
Figure text (:func:`literal_text`, :func:`plain_log_ticks`)
    A label in a title or legend is text, never mathtext; so are log axes' tick labels.

This is a shared module: every stage may import it, it imports no stage.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import re
import unicodedata

from workbench.errors import InputError

__all__ = [
    "label_hash",
    "system_name",
    "file_stem",
    "slug",
    "unique_slugs",
    "literal_text",
    "plain_log_ticks",
]

# Characters a python-control system name may hold without any of the
# meanings above: word characters of any script.
_NOT_WORD = re.compile(r"\W")
# Bytes left for the stem of NAME.json under the usual 255-byte limit on a
# file name (ext4, XFS, APFS, NTFS's 255 UTF-16 units are at least as many).
_MAX_STEM_BYTES = 255 - len(".json")


def label_hash(label: str) -> str:
    """A short, stable digest of a label (8 hex digits of its SHA-256).

    Stable across processes and machines (unlike :func:`hash`), so names
    built from it are deterministic.

    Parameters
    ----------
    label : str

    Returns
    -------
    str
    """
    # surrogatepass: a file name that is not valid UTF-8 reaches Python as lone surrogates.
    return hashlib.sha256(label.encode("utf-8", "surrogatepass")).hexdigest()[:8]


def system_name(label: str, suffix: str = "") -> str:
    """A valid, deterministic python-control system name for a label.

    A label of word characters only is its own name; any other has each
    other character replaced by '_' and its :func:`label_hash` appended, so
    that two labels never share a name however they are spelt (``a.b``,
    ``a b`` and ``a_b`` stay apart).

    Parameters
    ----------
    label : str
        A run, rig, study, occupant, input or controller name.
    suffix : str
        Word characters appended after a '_' (``"nominal"``).

    Returns
    -------
    str

    Examples
    --------
    >>> system_name("rig_1", "nominal")
    'rig_1_nominal'
    >>> system_name("passive-0.5", "nominal")
    'passive_0_5_5031ce2a_nominal'
    """
    if _NOT_WORD.search(suffix):
        raise ValueError(f"system_name: suffix must be word characters, got {suffix!r}")
    base = _NOT_WORD.sub("_", label)
    if base != label or not base:
        base = f"{base}_{label_hash(label)}"
    return f"{base}_{suffix}" if suffix else base


def file_stem(owner: str, key: str, value) -> str:
    """``value`` if it can name a file ``value.csv`` / ``value.json`` in one folder.

    Anything a file system allows in one name passes (dots, spaces, accents,
    a leading digit or dot); refused are what no file system allows or what
    would not come back as the same name.

    Parameters
    ----------
    owner : str
        Where the name comes from (file and table), for the message.
    key : str
        The field holding it.
    value : object
        The name.

    Returns
    -------
    str

    Raises
    ------
    InputError
        One line naming ``owner`` and ``key``: not a string, empty, holding
        '/' or a control character (NUL, a line break), or longer than a
        file name may be.
    """
    def fail(what: str) -> InputError:
        return InputError(f"{owner}: '{key}' {what}, got {value!r}")

    if not isinstance(value, str):
        raise fail("must be a string")
    if not value:
        raise fail("must not be empty")
    if "/" in value or (os.altsep and os.altsep in value) or (os.sep != "/" and os.sep in value):
        raise fail("must be a single file name (no path separator)")
    # NUL ends a name at the OS; other control characters pass on POSIX but would break
    # one-line messages and CSV listings, so none is taken.
    if any(unicodedata.category(ch) == "Cc" for ch in value):
        raise fail("must not contain a control character")
    try:
        size = len(os.fsencode(value))
    except UnicodeEncodeError:
        raise fail("cannot be encoded as a file name on this system") from None
    if size > _MAX_STEM_BYTES:
        raise fail(f"is {size} bytes long; a file name allows {_MAX_STEM_BYTES} before '.json'")
    return value


def slug(text: str) -> str:
    """A readable file-name fragment of a label: letters (any script), digits and '.'; the rest '-'.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        Never empty (``"x"`` for a label with no letter or digit); never
        holds '_', so fragments can be joined with it.
    """
    return re.sub(r"(?:[^\w.]|_)+", "-", text).strip("-") or "x"


def unique_slugs(labels) -> dict[str, str]:
    """:func:`slug` of each distinct label, with :func:`label_hash` appended where two would share one.

    Parameters
    ----------
    labels : iterable of str

    Returns
    -------
    dict of str to str
        Label to file-name fragment; different labels get different fragments.
    """
    labels = list(dict.fromkeys(labels))
    slugs = [slug(lab) for lab in labels]
    return {lab: (s if slugs.count(s) == 1 else f"{s}-{label_hash(lab)}") for lab, s in zip(labels, slugs)}


@contextlib.contextmanager
def literal_text():
    """Draw text literally while the context is open: a '$' in a label is a dollar sign, not mathtext.

    Figures put user labels in titles, legends and tick labels; parsed as
    mathtext, a name such as ``x$^$`` stops the figure from drawing.  Wrap
    both the drawing of a figure and its saving (tick labels are made then);
    usable as a decorator, ``@literal_text()``.
    """
    import matplotlib

    with matplotlib.rc_context({"text.parse_math": False}):
        yield


def _plain(value, _pos=None) -> str:
    """A tick value as plain text: ``10``, ``0.5``, ``2e+03`` (no mathtext)."""
    return f"{value:g}"


def _plain_two_five(value, _pos=None) -> str:
    """A minor log tick's label: 2 and 5 of a decade as plain text, the others blank (a module-level function:
    a figure pickles, to be drawn in another process)."""
    return _plain(value) if value > 0 and round(value / 10 ** math.floor(math.log10(value) + 1e-9)) in (2, 5) else ""


def plain_log_ticks(ax, axis: str = "x") -> None:
    """Plain-text tick labels on a log axis: the decades, and 2 and 5 within them when it spans under 2.5 decades.

    Under :func:`literal_text` (``text.parse_math`` off) matplotlib's default
    log formatter shows its mathtext as text (``$\\mathdefault{10^{1}}$``);
    these labels are plain (``10``, ``0.5``).  Call it after the axis limits
    are set (it reads them) and after any ``set_xscale`` (which resets formatters).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    axis : {"x", "y"}
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    target = ax.xaxis if axis == "x" else ax.yaxis
    lo, hi = (ax.get_xlim() if axis == "x" else ax.get_ylim())
    target.set_major_locator(LogLocator(base=10.0))
    target.set_major_formatter(FuncFormatter(_plain))
    span = math.log10(hi / lo) if lo > 0 and hi > 0 else math.inf
    target.set_minor_locator(LogLocator(base=10.0, subs=tuple(range(2, 10))))
    if span < 2.5:
        target.set_minor_formatter(FuncFormatter(_plain_two_five))
    else:
        target.set_minor_formatter(NullFormatter())
