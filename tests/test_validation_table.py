"""The one table validator of the loaders (:class:`workbench.validation.Table`)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import InputError
from workbench.validation import Table, unknown_key_error

KEY = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8)
BAD_NUMBERS = st.sampled_from([math.nan, math.inf, -math.inf, "1.0", True, None, [1.0]])


def test_values_come_back_checked_and_taken_keys_pass_finish():
    t = Table({"a": 2, "b": -1.5, "n": 3, "s": "x", "f": True, "sub": {"k": 1}}, "f.toml", "sec")
    assert t.pop_number("a") == 2.0 and type(t.pop_number("a")) is float
    assert t.pop_number("b", positive=False) == -1.5
    assert t.pop_int("n", minimum=1) == 3 and t.pop_str("s", choices=("x", "y")) == "x"
    assert t.pop_bool("f", False) is True and t.pop_table("sub") == {"k": 1}
    assert t.pop_number("absent", 7.0) == 7.0 and t.pop_str("gone") is None
    t.finish()


@pytest.mark.parametrize("call, message", [
    (lambda t: t.pop_number("x"), "f.toml: [sec] 'x' must be positive, got -1"),
    (lambda t: t.pop_number("z"), "f.toml: [sec] 'z' must be positive, got 0"),
    (lambda t: t.pop_number("z", allow_zero=True) or t.pop_number("x", allow_zero=True),
     "f.toml: [sec] 'x' must be non-negative, got -1"),
    (lambda t: t.pop_number("s"), "f.toml: [sec] 's' must be a finite number, got 'word'"),
    (lambda t: t.pop_int("x", minimum=0), "f.toml: [sec] 'x' must be an integer >= 0, got -1"),
    (lambda t: t.pop_str("s", choices=("a", "b")), "f.toml: [sec] 's' must be one of a, b, got 'word'"),
    (lambda t: t.pop_bool("s", False), "f.toml: [sec] 's' must be true or false, got 'word'"),
    (lambda t: t.pop_number("missing", required=True), "f.toml: [sec] 'missing' is missing"),
    (lambda t: t.pop_table("s"), "f.toml: [sec] 's' must be a table, got 'word'"),
    (lambda t: t.finish(("x", "z")), "f.toml: [sec] unknown key 'x' (expected: x, z)"),
])
def test_every_message_names_file_table_and_key(call, message):
    with pytest.raises(InputError) as err:
        call(Table({"x": -1, "z": 0, "s": "word"}, "f.toml", "sec"))
    assert str(err.value) == message


def test_owner_without_a_section_and_a_table_that_is_not_one():
    assert str(unknown_key_error("run.json:", "q", ())) == "run.json: unknown key 'q' (expected: none)"
    with pytest.raises(InputError, match=r"^run\.json: unknown key 'q' \(expected: a\)$"):
        Table({"q": 1}, "run.json", keys=("a",))
    with pytest.raises(InputError, match=r"^f\.toml: 'sec' must be a table$"):
        Table([1], "f.toml", "sec")


@settings(max_examples=200, deadline=None)
@given(known=st.lists(KEY, unique=True, max_size=6), extra=st.lists(KEY, unique=True, max_size=4),
       order=st.randoms(use_true_random=False), upfront=st.booleans())
def test_an_unknown_key_is_always_named(known, extra, order, upfront):
    unknown = [k for k in extra if k not in known]
    keys = known + unknown
    order.shuffle(keys)
    values = {k: 1.0 for k in keys}

    def load():
        t = Table(values, "f.toml", "sec", keys=known if upfront else None)
        got = {k: t.pop_number(k) for k in known}
        t.finish(known)
        return got

    if not unknown:
        assert load() == {k: 1.0 for k in known}
        return
    with pytest.raises(InputError) as err:
        load()
    first = next(k for k in keys if k not in known)  # the first unknown key in the file's order
    assert str(err.value) == f"f.toml: [sec] unknown key '{first}' (expected: {', '.join(known) or 'none'})"


@settings(max_examples=200, deadline=None)
@given(key=KEY, bad=BAD_NUMBERS, positive=st.booleans(), allow_zero=st.booleans())
def test_a_non_finite_or_non_numeric_value_is_always_refused(key, bad, positive, allow_zero):
    t = Table({key: bad}, "f.toml", "sec")
    with pytest.raises(InputError) as err:
        t.pop_number(key, positive=positive, allow_zero=allow_zero)
    assert str(err.value) == f"f.toml: [sec] '{key}' must be a finite number, got {bad!r}"


@settings(max_examples=200, deadline=None)
@given(value=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12),
       allow_zero=st.booleans())
def test_sign_rule_of_finite_numbers(value, allow_zero):
    t = Table({"v": value}, "f.toml")
    ok = value > 0 or (value == 0 and allow_zero)
    if ok:
        assert t.pop_number("v", allow_zero=allow_zero) == value
    else:
        with pytest.raises(InputError, match=r"^f\.toml: 'v' must be (positive|non-negative)"):
            t.pop_number("v", allow_zero=allow_zero)
    assert Table({"v": value}, "f.toml").pop_number("v", positive=False) == value


@pytest.mark.parametrize("values, message", [
    ({"acc_noise_mps2": -1.0}, "sensors: 'acc_noise_mps2' must be non-negative, got -1"),
    ({"stroke_bias_m": math.nan}, "sensors: 'stroke_bias_m' must be finite, got nan"),
    ({"force_noise_n": "x"}, "sensors: 'force_noise_n' must be a number, got 'x'"),
])
def test_truth_sensors_use_the_shared_number_checks(values, message):
    from workbench.rig.truth import Sensors

    with pytest.raises(InputError) as err:
        Sensors(**values)
    assert str(err.value) == message
    assert Sensors(acc_noise_mps2=0.0, acc_bias_mps2=-0.02).acc_bias_mps2 == -0.02
