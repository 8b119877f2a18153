"""Vectorised text formatting of numeric tables (the gaze writers' hot loop).

Each row is laid out in a fixed-width byte matrix (one row per line), filled
column by column from lookup tables of 3-digit groups; the positions a value
does not use (leading zeros, the sign of a positive number) hold NUL bytes,
which are deleted at the end.  The result is byte for byte what
``"%.{d}f" % value`` writes for each cell, for ``|value| < 1e15 / 10**d``
(the scaled value is rounded half to even, as printf rounds the binary value).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence, Union

import numpy as np
from numpy.typing import NDArray

_POW10 = [10 ** k for k in range(19)]


def _lut(width: int, suppress: str) -> NDArray[np.uint8]:
    """Digits of 0 .. 10**width - 1; ``suppress``: "none", "int" (keep the last
    digit) or "all" (zero is all NUL) blanks leading zeros with NUL."""
    if width > 3 and suppress == "none":   # from 3-digit tables: cheap for 10**6 entries
        hi = _lut(width - 3, "none")
        lo = _lut(3, "none")
        v = np.arange(10 ** width)
        return np.concatenate([hi[v // 1000], lo[v % 1000]], axis=1)
    v = np.arange(10 ** width)
    out = np.zeros((v.size, width), np.uint8)
    for j in range(width):
        out[:, j] = (v // 10 ** (width - 1 - j)) % 10 + 48
    if suppress != "none":
        for j in range(width - (1 if suppress == "int" else 0)):
            lead = v < 10 ** (width - 1 - j)
            out[lead, j] = 0
    return out


_LUTS: dict[tuple[int | str, str], NDArray[np.void]] = {}


def _items(rows: NDArray[np.uint8]) -> NDArray[Any]:
    """Each row of bytes as one item: uint32 / uint64 for 4 / 8 bytes (integer
    copies are about twice as fast as void ones), else ``V<width>``."""
    w = rows.shape[1]
    dt = np.uint32 if w == 4 else np.uint64 if w == 8 else np.dtype(f"V{w}")
    return np.ascontiguousarray(rows).view(dt).ravel()


def _padded(rows: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """``rows`` with NUL bytes appended up to 4 or 8 bytes (when at most 8)."""
    w = rows.shape[1]
    to = 4 if w <= 4 else 8 if w <= 8 else w
    return np.concatenate([rows, np.zeros((rows.shape[0], to - w), np.uint8)], axis=1)


def _table(width: int, suppress: str = "none") -> NDArray[np.void]:
    """:func:`_lut` as one ``V<width>`` item per value (built once, on first use)."""
    key = (width, suppress)
    if key not in _LUTS:
        _LUTS[key] = np.ascontiguousarray(_lut(width, suppress)).view(f"V{width}").ravel()
    return _LUTS[key]


def _fraction(digits: int, dot: bool) -> NDArray[Any]:
    """Zero-padded fraction digits (after a ``.`` if ``dot``), NUL-padded to a 4 or
    8 byte item (built once, on first use)."""
    key = (f"frac{digits}", "dot" if dot else "")
    if key not in _LUTS:
        rows = _lut(digits, "none")
        if dot:
            rows = np.concatenate([np.full((rows.shape[0], 1), 46, np.uint8), rows], axis=1)
        _LUTS[key] = _items(_padded(rows))
    return _LUTS[key]


def _pieces(d: int) -> list[int]:
    """Digit counts of the fraction's table lookups, first (with the dot) to last."""
    if d + 1 <= 8:
        return [d]
    first = d - 6 * ((d - 1) // 6)
    return [first] + [6] * ((d - first) // 6)


def _int3() -> NDArray[np.void]:
    """3-digit integer groups: [all-NUL zero | last digit kept | zero-padded], by selector."""
    if ("int3", "") not in _LUTS:
        _LUTS[("int3", "")] = np.concatenate([_table(3, "all"), _table(3, "int"), _table(3)])
    return _LUTS[("int3", "")]


def _signed3() -> NDArray[np.void]:
    """Sign and a 3-digit integer part with its leading zeros blanked:
    ``"\\0\\0\\05"`` for 5 (item ``5``), ``"\\0-12"`` for -12 (item ``1000 + 12``)."""
    if ("signed3", "") not in _LUTS:
        digits = _lut(3, "int")
        out = np.zeros((2000, 4), np.uint8)
        out[:, 1:] = np.concatenate([digits, digits])
        for v in range(1000):   # the minus sign right before the first digit kept
            first = int(np.flatnonzero(digits[v])[0])
            out[1000 + v, first] = 45
        _LUTS[("signed3", "")] = _items(out)
    return _LUTS[("signed3", "")]


@dataclass(frozen=True)
class Fixed:
    """A float column written with ``decimals`` digits; NaN written ``na``."""
    values: NDArray[np.float64]
    decimals: int
    na: bytes = b""


@dataclass(frozen=True)
class Nanos:
    """Integer nanoseconds written as seconds with 9 decimals (exact)."""
    t_ns: NDArray[np.int64]


@dataclass(frozen=True)
class Codes:
    """Small integer codes written as the strings ``names[code]``."""
    codes: NDArray[np.integer]
    names: tuple[str, ...]


Column = Union[Fixed, Nanos, Codes, bytes]


def _split(col: "Fixed | Nanos") -> tuple[NDArray[np.int64], NDArray[np.int64],
                                         NDArray[np.bool_], NDArray[np.bool_] | None, int]:
    """(integer part, fraction * 10**d, negative, NaN mask or None, d) of a column."""
    if isinstance(col, Nanos):
        t = np.asarray(col.t_ns, dtype=np.int64)
        a = np.abs(t)
        ip = a // _POW10[9]
        return ip, a - ip * _POW10[9], t < 0, None, 9
    x = np.asarray(col.values, dtype=np.float64)
    d = col.decimals
    nan = np.isnan(x)
    has_nan = bool(nan.any())
    scale = float(_POW10[d])
    # float arithmetic is exact here: integers below 2**53, and floor of a
    # correctly rounded quotient of such integers by 10**d is the integer quotient
    q = np.rint(np.abs(np.where(nan, 0.0, x) if has_nan else x) * scale)
    if q.size and not float(q.max()) < 2.0 ** 53:
        raise ValueError(f"a value is too large to write with {d} decimals")
    ipf = np.floor(q / scale)
    neg = np.signbit(x)
    if has_nan:
        neg &= ~nan
    return (ipf.astype(np.int64), (q - ipf * scale).astype(np.int64), neg,
            (nan if has_nan else None), d)


def _slot(m: NDArray[np.uint8], pos: int, dtype: Any) -> NDArray[Any]:
    """The bytes at column ``pos`` of every row of ``m``, as one ``dtype`` item each."""
    return np.ndarray((m.shape[0],), dtype=dtype, buffer=m, offset=pos, strides=(m.shape[1],))


def format_rows(columns: Sequence[Column], sep: bytes) -> bytes:
    """The rows of ``columns`` (equal lengths) as text: cells joined by ``sep``,
    each row ending in ``\\n``.  A ``bytes`` column is a constant cell."""
    n = next(len(c.values if isinstance(c, Fixed) else c.t_ns if isinstance(c, Nanos) else c.codes)
             for c in columns if not isinstance(c, bytes))
    if n == 0:
        return b""
    plan: list[tuple[str, int, Any]] = []
    width = 0
    for k, col in enumerate(columns):
        if k:
            plan.append(("const", width, sep))
            width += len(sep)
        if isinstance(col, bytes):
            plan.append(("const", width, col))
            width += len(col)
        elif isinstance(col, Codes):
            w = max(len(s) for s in col.names)
            tab = np.zeros((len(col.names), w), np.uint8)
            for i, s in enumerate(col.names):
                tab[i, :len(s)] = np.frombuffer(s.encode("ascii"), np.uint8)
            items = _items(_padded(tab))
            plan.append(("codes", width, (items, np.asarray(col.codes))))
            width += items.dtype.itemsize
        else:
            ip, fr, neg, nan, d = _split(col)
            top = int(ip.max()) if n else 0
            groups = max((len(str(top)) + 2) // 3, 1)
            w = 1 + 3 * groups + sum(_fraction(k, i == 0).dtype.itemsize
                                     for i, k in enumerate(_pieces(d) if d else []))
            na = col.na if isinstance(col, Fixed) else b""
            if len(na) > w:
                raise ValueError(f"missing-value text {na!r} is wider than the column")
            plan.append(("num", width, (ip, fr, neg, nan, d, groups, na)))
            width += w
    plan.append(("const", width, b"\n"))
    width += 1
    row = np.zeros(width, np.uint8)      # the constant bytes of every row
    for kind, pos, what in plan:
        if kind == "const":
            row[pos:pos + len(what)] = np.frombuffer(what, np.uint8)
    m = np.empty((n, width), np.uint8)
    m[:] = row
    int3 = _int3()
    signed3 = _signed3()
    for kind, pos, what in plan:
        if kind == "const":
            continue
        elif kind == "codes":
            tab, codes = what
            _slot(m, pos, tab.dtype)[:] = tab.take(codes, mode="clip")
        else:
            ip, fr, neg, nan, d, groups, na = what
            if groups == 1:
                _slot(m, pos, signed3.dtype)[:] = signed3.take(ip + 1000 * neg, mode="clip")
            else:
                m[:, pos] = np.where(neg, 45, 0)
                seen = np.zeros(n, bool)
                for g in range(groups):
                    digits = (ip // _POW10[3 * (groups - 1 - g)]) % 1000
                    sel = np.where(seen, 2, 1 if g == groups - 1 else 0)
                    _slot(m, pos + 1 + 3 * g, int3.dtype)[:] = int3.take(digits + 1000 * sel)
                    seen |= digits > 0
            p = pos + 1 + 3 * groups
            rest = d
            for i, gw in enumerate(_pieces(d) if d else []):
                rest -= gw
                part = fr if gw == d else (fr // _POW10[rest]) % _POW10[gw]
                tab = _fraction(gw, i == 0)
                _slot(m, p, tab.dtype)[:] = tab.take(part, mode="clip")
                p += tab.dtype.itemsize
            if nan is not None:
                cell = np.zeros(p - pos, np.uint8)
                cell[:len(na)] = np.frombuffer(na, np.uint8)
                m[nan, pos:p] = cell
    return m.tobytes().translate(None, b"\0")


def row_lengths(text: bytes) -> NDArray[np.int64]:
    """Byte offsets of the line starts of ``text`` (``n + 1`` entries for ``n`` lines)."""
    ends = np.flatnonzero(np.frombuffer(text, np.uint8) == 10) + 1
    return np.concatenate([[0], ends]).astype(np.int64)


__all__ = ["Fixed", "Nanos", "Codes", "format_rows", "row_lengths"]
