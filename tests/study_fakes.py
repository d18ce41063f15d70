"""Stand-in controller families for the study tests, registered by monkeypatching the plugins.

The real families (skyhook, LQR, ...) come from the controllers helper; these
are built from controllers.StateFeedback so the studies can be tested now:
``damper`` adds a sampled damper on the stroke velocity (u = -c v), a linear
law the simulator runs on its fast path.
"""

from __future__ import annotations

import struct
import textwrap
import zlib

import numpy as np

from controllers import StateFeedback, design_passive
from workbench.errors import InputError

CALLS: list = []


def design_damper(context, **options):
    """u = -c stroke_vel at the context's rate; option ``c_ns_per_m`` (default 300)."""
    unknown = set(options) - {"c_ns_per_m", "fail_on"}
    if unknown:
        raise InputError(f"controller 'damper': unknown option {sorted(unknown)[0]}")
    CALLS.append((context.input_name, float(context.human.m1)))
    if options.get("fail_on") == context.input_name:
        raise InputError(f"damper: refusing to design for {context.input_name} (test)")
    return StateFeedback([options.get("c_ns_per_m", 300.0)], ("stroke_vel",), 1.0 / context.controller_rate_hz,
                         name="damper")


class _NanController(StateFeedback):
    def step(self, measurement):
        return float("nan")


def design_nan(context, **options):
    """A controller whose step returns NaN (the case must fail, the others not)."""
    return _NanController([0.0], ("stroke_vel",), 1.0 / context.controller_rate_hz)


FACTORIES = {"passive": design_passive, "damper": design_damper, "nan": design_nan}


def install(monkeypatch, front=None):
    """Register the fake families (and optionally a fake front) in workbench.plugins."""
    import workbench.plugins as plugins

    def factory(name):
        if name not in FACTORIES:
            raise InputError(f"unknown controller '{name}' (known: {', '.join(sorted(FACTORIES))})")
        return FACTORIES[name]

    monkeypatch.setattr(plugins, "controller_factory", factory)
    monkeypatch.setattr(plugins, "controller_names", lambda: sorted(FACTORIES))
    if front is not None:
        real = plugins.analysis

        def analysis(name):
            return front if name == "front" else real(name)

        monkeypatch.setattr(plugins, "analysis", analysis)
    CALLS.clear()


def write_study(path, *, extra: str = "", controllers=("passive", "damper"), inputs=None, occupants=None,
                duration_s: float = 4.0, name: str = "tiny", front_points: int = 5) -> str:
    """A small study file: short records, the fitted occupant, EM1 (and optionally more).

    ``front_points = 0``: no front, neither its analysis nor its figure (for a test that checks neither)."""
    inputs = inputs or ['kind = "iso7096"\nclass = "EM1"']
    occupants = occupants or ['name = "fitted"\nparameters = "default"']
    text = textwrap.dedent(f"""\
        [study]
        name = "{name}"
        duration_s = {duration_s}
        seed = 3
        controller_rate_hz = 500.0
        floor_rate_hz = 250.0
        front_points = {front_points}
        """) + extra
    for o in occupants:
        text += f"\n[[occupants]]\n{o}\n"
    for i in inputs:
        text += f"\n[[inputs]]\n{i}\n"
    for c in controllers:
        text += f'\n[[controllers]]\nname = "{c}"\n'
    path.write_text(text)
    return text


#: A valid 1 x 1 PNG (what :func:`skip_drawing` writes for every figure).
BLANK_PNG = (b"\x89PNG\r\n\x1a\n" + b"".join(
    struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    for kind, data in ((b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0)),
                       (b"IDAT", zlib.compress(b"\x00\x00")), (b"IEND", b""))))


def skip_drawing(monkeypatch, keep=()):
    """Write every report figure as :data:`BLANK_PNG` instead of drawing it (the figures are still built),
    except those whose stem starts with one of ``keep``, drawn as ever.

    Drawing (ticks, layout, rasterising) is most of a small report's cost: about 0.3-0.8 s a figure.  A test
    of a report's metrics, files, time series or messages, whose figures are not what it checks, calls this;
    the same kinds of figure are drawn for real (and checked) in test_report_figures, test_report_metrics
    (byte for byte on worker processes) and test_report_browser (decoded by a browser).

    Parameters
    ----------
    monkeypatch : pytest.MonkeyPatch
        Undoes it (``workbench.report.document.render_pngs`` is replaced).
    keep : sequence of str
        Stem prefixes of the figures still drawn (``("front_",)``, ``("shock",)``).
    """
    import workbench.report.document as document
    from workbench.report.render import render_pngs

    class _Blank:
        def result(self):
            return BLANK_PNG

    def render(figures, pool=None):
        drawn = render_pngs({s: f for s, f in figures.items() if s.startswith(tuple(keep))}, pool)
        return {s: drawn.get(s, _Blank()) for s in figures}

    monkeypatch.setattr(document, "render_pngs", render)


def fake_front(context, n_points=5):
    """A made-up front (monotone points) to exercise the report's front path."""
    s = np.linspace(0.002, 0.02, n_points)
    return [{"stroke_rms_m": float(x), "head_aw_mps2": float(0.2 + 0.001 / x), "seat_value": 0.5,
             "force_rms_n": 100.0} for x in s]
