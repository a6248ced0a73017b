"""Dataclasses that cross a vector port as one flat vector, their columns named by their fields.

A Drake vector port and a logged array carry floats; a record carries names. Decorate a
dataclass whose fields are ints, floats or fixed-size numpy arrays (their defaults give
the sizes) with :func:`flat_record` and derive it from :class:`FlatRecord`: its
``to_vector`` lays the fields out in declaration order, ``from_vector`` reads them back
(ints rounded), ``columns()`` maps each field to its columns and ``SIZE`` is the length.
"""
from dataclasses import fields

import numpy as np


class FlatRecord:
    """The packing of a :func:`flat_record` dataclass."""
    LAYOUT: tuple = ()
    SIZE: int = 0

    def to_vector(self) -> np.ndarray:
        """The fields, flat, in their declaration order (:meth:`columns` names them)."""
        out = np.empty(self.SIZE)
        for name, cols, kind in self.LAYOUT:
            if kind is np.ndarray:
                out[cols] = getattr(self, name)
            else:
                out[cols.start] = getattr(self, name)
        return out

    def copy(self):
        """An equal record whose arrays are copies."""
        values = self.__dict__.copy()
        for name, _, kind in self.LAYOUT:
            if kind is np.ndarray:
                values[name] = values[name].copy()
        new = object.__new__(type(self))
        new.__dict__.update(values)
        return new

    @classmethod
    def from_vector(cls, x: np.ndarray):
        """The record :meth:`to_vector` wrote (int fields rounded; its arrays are views of one copy of ``x``)."""
        x = np.array(x, float)
        scalars = x.tolist()  # plain floats: cheaper to read one by one than numpy scalars
        values = {}
        for name, cols, kind in cls.LAYOUT:
            if kind is int:
                values[name] = int(round(scalars[cols.start]))
            elif kind is float:
                values[name] = scalars[cols.start]
            else:
                values[name] = x[cols]
        return cls(**values)

    @classmethod
    def columns(cls) -> dict:
        """Field name -> its columns (a slice) in :meth:`to_vector` (and in a log of it)."""
        return {name: cols for name, cols, _ in cls.LAYOUT}

    @classmethod
    def column(cls, name: str) -> int:
        """The column of a one-column field."""
        cols = cls.columns()[name]
        if cols.stop - cols.start != 1:
            raise ValueError(f"{name} spans columns {cols.start}-{cols.stop - 1}; use columns()[{name!r}]")
        return cols.start


def flat_record(cls):
    """Class decorator, above ``@dataclass``: computes ``cls.LAYOUT`` ((name, columns,
    int | float | np.ndarray) per field) and ``cls.SIZE`` from the fields' defaults."""
    layout, start, default = [], 0, cls()
    for f in fields(cls):
        value = getattr(default, f.name)
        kind = np.ndarray if isinstance(value, np.ndarray) else (int if f.type in (int, "int") else float)
        width = value.size if kind is np.ndarray else 1
        layout.append((f.name, slice(start, start + width), kind))
        start += width
    cls.LAYOUT, cls.SIZE = tuple(layout), start
    return cls
