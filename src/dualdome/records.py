"""Named records: a block of values declared once, read by name in kernels and in the log.

A :class:`Record` is a list of :class:`Field` declarations (name, shape, unit, frame, one-line
description, dtype and, for a recorded value, its log channel). From it come

* a numpy structured dtype (:attr:`Record.dtype`) that numba compiles against: a kernel takes a
  one-element record array ``buf`` and writes ``r = buf[0]; r.los_body[i] = x; r.range = d``
  (the fields are read and written in place, no copies);
* the log's channel metadata (:meth:`Record.channels`) and the values by channel path
  (:meth:`Record.reader`), so a value's path, unit, axes, components, description and dtype
  are written in one place;
* the name of a non-finite value (:meth:`Record.name_of_word`): the float fields come first in
  memory, so one isfinite pass over the float64 words ``buf.view(np.float64)[:float_words]``
  (:func:`first_nonfinite_nb`) checks every float field, and the index it returns names the field.

A record that Python makes every frame travels as its float64 words (a plain
``np.empty(record.words)``) that the kernel views as the record (``words.view(DTYPE)``, a
global dtype): numpy takes microseconds to make an array of a many-field structured dtype, and
numba's dispatch of a record scalar (``buf[0]``) takes about 5 us; a plain array costs neither.

Every field is a float64 (``"f8"``) unless declared otherwise (``"i8"`` for counts and codes,
``"i1"`` for flags); the record's size is a whole number of float64 words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numba import njit

from .errors import DualdomeInputError

# What first_nonfinite_nb returns when every value is finite.
ALL_FINITE = -1


@dataclass(frozen=True)
class Field:
    """One named value of a record.

    ``name``: what kernels call it; ``description``: one line for the reader. ``shape``: ``()`` for a scalar, ``(n,)`` for a vector. ``unit``: SI unit (``"1"``
    dimensionless). ``frame``: axes of a vector (``"body"``, ``"sphere"``), or ``""``.
    ``components``: names of a vector's components. ``dtype``: ``"f8"``, ``"i8"`` (a count, a
    code) or ``"i1"`` (a flag).
    ``path``: what the value is called under its owner's group, in messages and, where
    ``logged``, as the log channel (``"ses/angles"``); ``name`` where it is empty.
    """

    name: str
    shape: tuple = ()
    unit: str = "1"
    frame: str = ""
    description: str = ""
    components: tuple = ()
    dtype: str = "f8"
    path: str = ""
    logged: bool = False

    @property
    def size(self) -> int:
        """Number of values (1 for a scalar)."""
        return int(np.prod(self.shape)) if self.shape else 1

    @property
    def label(self) -> str:
        """What the value is called in messages and the log: ``path``, else ``name``."""
        return self.path or self.name


_ITEM = {"f8": 8, "i8": 8, "i1": 1}


class Record:
    """A record type declared as ``fields`` (see the module docstring).

    ``name`` says what the record holds (in messages). The memory layout puts the float64
    fields first, in declaration order, then the others; :meth:`channels` keeps the
    declaration order.
    """

    def __init__(self, name: str, fields: Sequence[Field]):
        self.name = name
        self.fields = tuple(fields)
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise DualdomeInputError(f"record {name}: duplicate field names")
        for f in self.fields:
            if f.dtype not in _ITEM or not f.name.isidentifier():
                raise DualdomeInputError(f"record {name}: field {f.name!r}: bad name or dtype {f.dtype!r}")
            if hasattr(np.record, f.name):
                # np.record's own attribute (flags, shape ...) would hide the field from an
                # interpreted kernel (a function's .py_func on a recarray's element).
                raise DualdomeInputError(f"record {name}: field {f.name!r}: the name of a numpy record attribute")
        offsets: dict[str, int] = {}
        at = 0
        # Floats first (the isfinite pass), then the 8-byte integers, then the flags: each aligned.
        for f in sorted(self.fields, key=lambda f: ("f8", "i8", "i1").index(f.dtype)):
            offsets[f.name] = at
            at += _ITEM[f.dtype] * f.size
            if f.dtype == "f8":
                self.float_words = at // 8
        if not any(f.dtype == "f8" for f in self.fields):
            self.float_words = 0
        self.offsets = offsets                      # bytes from the record's start
        self.words = -(-at // 8)
        self.dtype = np.dtype({"names": names,
                               "formats": [(f.dtype, f.shape) if f.shape else f.dtype for f in self.fields],
                               "offsets": [offsets[n] for n in names], "itemsize": 8 * self.words})
        self._by_name = {f.name: f for f in self.fields}

    def __getitem__(self, name: str) -> Field:
        return self._by_name[name]

    def new(self) -> np.ndarray:
        """A one-element record array, zeros (``buf[0]`` in a kernel is the record)."""
        return np.zeros(1, self.dtype)

    def empty(self) -> np.ndarray:
        """A one-element record array, uninitialised (every field is written before it is read)."""
        return np.empty(1, self.dtype)

    def words_of(self, name: str) -> slice:
        """The float64 words of float field ``name`` (reading a frame's words is cheaper than its fields)."""
        f = self._by_name[name]
        if f.dtype != "f8":
            raise DualdomeInputError(f"record {self.name}: field {name} is not a float field")
        w = self.offsets[name] // 8
        return slice(w, w + f.size)

    def name_of_word(self, i: int) -> str:
        """Label of the field holding float64 word ``i`` (an index) of the record (``first_nonfinite_nb``'s)."""
        for f in self.fields:
            if f.dtype == "f8" and self.offsets[f.name] <= 8 * i < self.offsets[f.name] + 8 * f.size:
                return f.label
        return f"{self.name}[{i}]"

    def channels(self, prefix: str, overrides: dict | None = None) -> list[tuple[str, dict]]:
        """``(path, keywords)`` of the log channel of each logged field, in declaration order.

        ``path`` is ``<prefix>/<field path>`` (``prefix``: the owner's group, a station's name); ``keywords`` are those of
        :class:`dualdome.sim.recorder.Channel` (shape, unit, frame, description, components,
        dtype), updated by ``overrides``: field name -> keywords known only at run time (a limit
        from a data file, a description that depends on a mode).
        """
        overrides = overrides or {}
        unknown = set(overrides) - set(self._by_name)
        if unknown:
            raise DualdomeInputError(f"record {self.name}: no fields {sorted(unknown)}")
        out = []
        for f in self.fields:
            if f.logged:
                kw = dict(shape=f.shape, unit=f.unit, frame=f.frame, description=f.description,
                          components=f.components, dtype=f.dtype)
                kw.update(overrides.get(f.name, {}))
                out.append((f"{prefix}/{f.label}", kw))
        return out

    def log_layout(self, prefix: str) -> list[tuple[str, str, int, tuple]]:
        """Where each logged field lives in the record: ``(path, dtype, start, shape)``.

        In declaration order; ``path`` as in :meth:`channels` (under ``prefix``, the owner's
        group); ``dtype`` "f8" or "i1";
        ``start``: the field's first float64 word for "f8", its first byte for "i1" (it takes
        ``prod(shape)`` consecutive ones). The simulator copies these straight into a frame's row.
        """
        out = []
        for f in self.fields:
            if not f.logged:
                continue
            if f.dtype == "f8":
                out.append((f"{prefix}/{f.label}", "f8", self.offsets[f.name] // 8, f.shape))
            elif f.dtype == "i1":
                out.append((f"{prefix}/{f.label}", "i1", self.offsets[f.name], f.shape))
            else:
                raise DualdomeInputError(f"record {self.name}: field {f.name}: only f8 and i1 fields are logged")
        return out

    def reader(self, prefix: str):
        """A function ``(words, out=None) -> {path: value}`` for the logged fields, paths under ``prefix``.

        ``words``: a record's float64 words (``buf.view(np.float64)``, or a float64 array a
        kernel viewed as the record); the values are views into them, no copies.
        """
        floats, others = [], []
        for path, dtype, start, shape in self.log_layout(prefix):
            k = slice(start, start + math.prod(shape)) if shape else start
            (floats if dtype == "f8" else others).append((path, k))

        def read(words: np.ndarray, out: dict | None = None) -> dict:
            """The values of ``words`` by path, added to ``out`` if given (one dict for several records)."""
            if out is None:
                out = {p: words[k] for p, k in floats}
            else:
                for p, k in floats:
                    out[p] = words[k]
            if others:
                octets = words.view(np.int8)
                for p, k in others:
                    out[p] = octets[k]
            return out

        return read


@njit(cache=True)
def first_nonfinite_nb(words: np.ndarray, n: int) -> int:
    """Index of the first NaN or infinity among ``words[:n]`` (``words``: the float64 values
    checked, dimensionless here: only their finiteness matters; ``n`` a count), or ``ALL_FINITE`` (-1)."""
    for i in range(n):
        if not math.isfinite(words[i]):
            return i
    return ALL_FINITE


__all__ = ["ALL_FINITE", "Field", "Record", "first_nonfinite_nb"]
