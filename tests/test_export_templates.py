"""The one renderer of the exported C (controllers.export.templates, issue 24): its syntax, its refusals,
and that every template file is one an export fills."""

from __future__ import annotations

import re
from importlib import resources

import pytest
from hypothesis import given, settings, strategies as st

import controllers.export.templates as templates
from controllers.export.templates import TemplateError, conditions, fields, render, render_text

#: Lines of C a template may hold (no '@', which only the syntax uses).
_LINE = st.text(st.characters(blacklist_characters="@\n\r", blacklist_categories=("Cs",)), max_size=30)
_LINES = st.lists(_LINE, min_size=1, max_size=4).map(lambda lines: "".join(line + "\n" for line in lines))


def test_fields_are_replaced_once_and_the_rest_passes_unchanged():
    text = "#define NX @NX@\nstatic const double A[@NX@] = {@A@};  /* 100% {} $x ${y} */\n"
    out = render_text(text, "t", {"NX": 3, "A": "1.0, 2.0, @NX@"})
    # The value's own text is not read as a field: one pass over the template.
    assert out == "#define NX 3\nstatic const double A[3] = {1.0, 2.0, @NX@};  /* 100% {} $x ${y} */\n"


@settings(max_examples=60, deadline=None)
@given(before=_LINES, body=_LINES, after=_LINES, keep=st.booleans())
def test_a_block_of_whole_lines_is_kept_or_dropped_without_a_trace(before, body, after, keep):
    text = f"{before}@IF X@\n{body}@END X@\n@IFNOT X@\nelse\n@END X@\n{after}"
    assert render_text(text, "t", {"X": keep}) == before + (body if keep else "else\n") + after


@settings(max_examples=60, deadline=None)
@given(body=_LINE, keep=st.booleans(), inner=st.booleans())
def test_an_inline_block_keeps_its_line_and_blocks_nest(body, keep, inner):
    text = f"{{\n@IF A@{body}@END A@\n@IF A@\nx\n@IF B@\ny\n@END B@\n@END A@\n}}\n"
    want = "{\n" + (body if keep else "") + "\n" + ("x\n" + ("y\n" if inner else "") if keep else "") + "}\n"
    assert render_text(text, "t", {"A": keep, "B": inner}) == want


def test_a_field_inside_a_dropped_block_needs_no_value():
    text = "a\n@IF G@\ns[@I@]\n@END G@\n"
    assert render_text(text, "t", {"G": False}) == "a\n"
    assert render_text(text, "t", {"G": False, "I": 2}) == "a\n"
    assert render_text(text, "t", {"G": True, "I": 2}) == "a\ns[2]\n"


@pytest.mark.parametrize("text, values, message", [
    ("x = @X@; y = @Y@;\n", {"X": 1}, r"template t: fields without a value \['Y'\]"),
    ("x = @X@;\n", {"X": 1, "Z": 2}, r"values for no field \['Z'\]"),
    ("@IF G@\nx\n@END G@\n", {}, r"fields without a value \['G'\]"),
    ("@IF G@\nx\n@END G@\n", {"G": 1}, r"conditions \['G'\] take True or False"),
    ("x = @X@;\n", {"X": True}, r"fields \['X'\] are given a bool"),
    ("@IF G@\nx\n", {"G": True}, r"unbalanced tag @IF G@ \(no @END G@\)"),
    ("@IF G@\n@IF H@\nx\n@END G@\n@END H@\n", {"G": True, "H": True}, r"unbalanced tag @END G@"),
    ("x\n@END G@\n", {}, r"unbalanced tag @END G@"),
    ("@IF G@\n@IF G@\nx\n@END G@\n@END G@\n", {"G": True}, r"@IF G@ inside a block of its own name"),
])
def test_refusals_name_the_template_and_the_names(text, values, message):
    with pytest.raises(TemplateError, match=message) as err:
        render_text(text, "t", values)
    assert str(err.value).startswith("template t: ")


def test_templates_declare_their_names():
    assert {"WHAT", "A", "D", "NX", "API", "GUARD", "ENDSTOP_DEFS", "STROKE_INDEX"} <= fields("linear.c.in")
    assert conditions("linear.c.in") == {"STATE", "LIMIT", "ENDSTOP", "FLOOR", "STIFFEN"}
    assert conditions("endstop.c.in") == {"FRICTION", "MATH", "FLOOR", "CREDIT", "ENGAGE", "FADE", "STIFFEN",
                                              "STVEL", "DFLOOR"}
    with pytest.raises(TemplateError, match=r"template endstop.c.in: fields without a value \['ALPHA'"):
        render("endstop.c.in", FRICTION=False, FLOOR=False, ENGAGE=False)


def test_every_template_is_filled_by_an_export(monkeypatch):
    """Every file of the folder is rendered by one of the frozen exports (none is left behind), and each
    render leaves no '@' of the syntax in the C."""
    from export_frozen_cases import cases

    used = []
    real = templates.render_text

    def recording(text, source, values):
        out = real(text, source, values)
        used.append(source)
        assert not re.search(r"@[A-Z]", out), source
        return out

    monkeypatch.setattr(templates, "render_text", recording)
    for make in cases().values():
        make()
    folder = resources.files("controllers.export.templates")
    assert set(used) == {p.name for p in folder.iterdir() if p.name.endswith(".in")}
