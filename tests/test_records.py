"""Named records (dualdome.records): layout, names, channels and values by path, against the declaration."""

import math

import numpy as np
import pytest
from numba import njit

from dualdome.errors import DualdomeInputError
from dualdome.records import ALL_FINITE, Field, Record, first_nonfinite_nb

DEMO = Record("demo", [
    Field("flag", (), "1", "", "a flag", dtype="i1", path="g/flag", logged=True),
    Field("vec", (3,), "m", "body", "a vector", ("x", "y", "z"), path="g/vec", logged=True),
    Field("scratch", (2,), "1", "", "not logged"),
    Field("pair", (2,), "1", "", "two flags", ("a", "b"), "i1", path="g/flags", logged=True),
    Field("s", (), "m/s", "", "a scalar", path="g/s", logged=True),
])


@njit(cache=True)
def _fill(buf, x):
    r = buf[0]
    for i in range(3):
        r.vec[i] = x + i
    r.scratch[0] = -x
    r.scratch[1] = -2.0 * x
    r.s = 10.0 * x
    r.flag = 1
    r.pair[1] = 3


def test_float_fields_come_first_and_the_size_is_whole_words():
    words = DEMO.float_words
    assert words == 3 + 2 + 1
    assert DEMO.dtype.itemsize == 8 * DEMO.words and DEMO.words == words + 1   # 3 int8 in one more word
    for f in DEMO.fields:
        assert (DEMO.offsets[f.name] < 8 * words) == (f.dtype == "f8")
    assert DEMO.dtype.names == tuple(f.name for f in DEMO.fields)


def test_a_kernel_fills_fields_by_name_and_the_reader_gives_them_by_path():
    buf = DEMO.new()
    _fill(buf, 2.0)
    r = buf[0]
    np.testing.assert_array_equal(r["vec"], [2.0, 3.0, 4.0])
    values = DEMO.reader("A")(buf.view(np.float64))
    assert set(values) == {"A/g/flag", "A/g/vec", "A/g/flags", "A/g/s"}
    np.testing.assert_array_equal(values["A/g/vec"], [2.0, 3.0, 4.0])
    assert values["A/g/s"] == 20.0 and values["A/g/flag"] == 1
    np.testing.assert_array_equal(values["A/g/flags"], [0, 3])
    more = DEMO.reader("B")(buf.view(np.float64), {"x": 1})     # added to a dict given
    assert more["x"] == 1 and more["B/g/s"] == 20.0 and len(more) == 5
    # Views, not copies: the reader sees what a later kernel call writes.
    _fill(buf, 5.0)
    assert values["A/g/vec"][0] == 5.0


def test_first_nonfinite_names_the_field_of_the_word():
    buf = DEMO.new()
    _fill(buf, 1.0)
    words = buf.view(np.float64)
    assert first_nonfinite_nb(words, DEMO.float_words) == ALL_FINITE
    for name, i, label in (("vec", 2, "g/vec"), ("scratch", 1, "scratch"), ("s", None, "g/s")):
        b = buf.copy()
        if i is None:
            b[0][name] = math.inf
        else:
            b[0][name][i] = math.nan
        k = first_nonfinite_nb(b.view(np.float64), DEMO.float_words)
        assert k != ALL_FINITE and DEMO.name_of_word(k) == label


def test_channels_follow_the_declaration_with_overrides():
    ch = DEMO.channels("A", {"s": {"limit": 3.0, "description": "overridden"}})
    assert [p for p, _ in ch] == ["A/g/flag", "A/g/vec", "A/g/flags", "A/g/s"]
    kw = dict(ch)
    assert kw["A/g/vec"] == dict(shape=(3,), unit="m", frame="body", description="a vector",
                                 components=("x", "y", "z"), dtype="f8")
    assert kw["A/g/flags"]["dtype"] == "i1"
    assert kw["A/g/s"]["limit"] == 3.0 and kw["A/g/s"]["description"] == "overridden"
    with pytest.raises(DualdomeInputError, match="nope"):
        DEMO.channels("A", {"nope": {}})


def test_bad_declarations_are_refused():
    with pytest.raises(DualdomeInputError, match="duplicate"):
        Record("x", [Field("a"), Field("a")])
    with pytest.raises(DualdomeInputError, match="dtype"):
        Record("x", [Field("a", dtype="f4")])
    with pytest.raises(DualdomeInputError, match="numpy record attribute"):
        Record("x", [Field("flags", (2,), dtype="i1")])



@njit(cache=True)
def _fill_words(words, x):
    _fill(words.view(_DEMO_DTYPE), x)


_DEMO_DTYPE = DEMO.dtype


def test_a_kernel_may_view_plain_words_as_the_record():
    words = np.zeros(DEMO.words)
    _fill_words(words, 3.0)
    r = words.view(DEMO.dtype)[0]
    np.testing.assert_array_equal(r["vec"], [3.0, 4.0, 5.0])
    assert r["pair"][1] == 3 and words[DEMO.words_of("s")][0] == 30.0
