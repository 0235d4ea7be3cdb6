"""Record arrays whose fields are cheap to read on the pure-Python path (``NUMBA_DISABLE_JIT=1``).

The numerical core reads records by name (``p.k_xi[a]``, ``cs[i].f[a]``, ``work[i].deg``). In
compiled code that is a load at a fixed offset. In plain Python, on a ``numpy.recarray``, each
such read is ``recarray.__getitem__`` (a new ``numpy.record`` per ``cs[i]``), then
``numpy.record.__getattribute__``, which first fails an ordinary attribute lookup (an
``AttributeError`` raised and caught), then ``numpy.void.getfield``, which builds a new array
view of the field: about 2-3 µs for every ``p.name[a]``. ABRINFTSMC's step reads several hundred
fields per control instant, so that path ran several times slower than with the flat arrays
and index constants used before the named records.

:class:`FieldRows` is a ``recarray`` (fields are still attributes of the whole array) whose
element ``rows[i]`` of a 1-D record array is a :class:`FieldRow` made once per array view: its
subarray fields are array views made once (plain instance attributes), its scalar fields read
and write a one-element view of their column. Every read and write goes to the array's memory,
as a ``numpy.record`` does, and gives the same numpy types (``numpy.float64``, ``numpy.bool``,
an array view), so the pure-Python results are the same bit for bit. Only the pure-Python path
uses it (:func:`quadswarm.simulator.stack`); compiled code receives ordinary structured arrays.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["FieldRow", "FieldRows"]


class FieldRow:
    """One element of a 1-D :class:`FieldRows`: its fields by name (read and written in the
    array's memory, as on a ``numpy.record``)."""

    __slots__ = ("__dict__", "_cells", "dtype")

    def __setattr__(self, name: str, value: Any) -> None:
        cells = self._cells
        if name not in cells:
            raise AttributeError(f"'record' object has no attribute '{name}'")
        cells[name][...] = value

    def __getitem__(self, name: str) -> Any:
        cell = self._cells[name]
        return cell[0] if self.dtype.fields[name][0].shape == () else cell

    def __setitem__(self, name: str, value: Any) -> None:
        self._cells[name][...] = value

    def __repr__(self) -> str:
        return f"FieldRow({', '.join(f'{n}={self[n]!r}' for n in self.dtype.names)})"


_ROW_TYPES: dict[np.dtype, type] = {}


def _row_type(dtype: np.dtype) -> type:
    """The :class:`FieldRow` subclass of ``dtype``: a property per scalar field."""
    cls = _ROW_TYPES.get(dtype)
    if cls is None:
        namespace: dict[str, Any] = {"__slots__": ()}
        for name in dtype.names:
            if dtype.fields[name][0].shape == ():
                namespace[name] = property(lambda self, _n=name: self._cells[_n][0])
        cls = _ROW_TYPES[dtype] = type("FieldRow", (FieldRow,), namespace)
    return cls


def _row(array: FieldRows, i: int) -> FieldRow:
    plain = array.view(np.ndarray)
    row = object.__new__(_row_type(array.dtype))
    cells = {}
    for name in array.dtype.names:
        column = plain[name]
        if array.dtype.fields[name][0].shape == ():
            cells[name] = column[i:i + 1] if i >= 0 else column[i:][:1]
        else:
            cells[name] = row.__dict__[name] = column[i]
    object.__setattr__(row, "_cells", cells)
    object.__setattr__(row, "dtype", array.dtype)
    return row


class FieldRows(np.recarray):
    """A ``recarray`` whose elements (1-D arrays only) are :class:`FieldRow` objects, made once
    per array view; everything else indexes as a ``recarray`` does."""

    def __array_finalize__(self, obj: Any) -> None:
        np.recarray.__array_finalize__(self, obj)
        self._qs_rows = {} if self.ndim == 1 and self.dtype.names is not None else None

    # ordinary attributes first, without recarray's Python-level lookup; fields after
    __getattribute__ = object.__getattribute__

    def __getattr__(self, name: str) -> Any:
        return np.recarray.__getattribute__(self, name)

    def __getitem__(self, index: Any) -> Any:
        rows = self._qs_rows
        if (rows is not None and isinstance(index, int | np.integer)
                and not isinstance(index, bool | np.bool_)  # True would be a mask
                and self.ndim == 1 and self.dtype.names is not None):  # (views keep the dict)
            row = rows.get(index)
            if row is None and -self.shape[0] <= index < self.shape[0]:
                row = rows[index] = _row(self, int(index))
            if row is not None:
                return row
        return np.recarray.__getitem__(self, index)
