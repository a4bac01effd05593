"""A table's CSV text, compiled (numba): the shortest decimal that reads back as the
same double (Ryu), in ``repr``'s layout."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "EPS",
    "csv_rows",
    "put_repr",
]

EPS = np.finfo(np.float64).eps

# --------------------------------------------------------------------------- a table's text
#
# The shortest decimal that reads back as the same double, as Python's ``repr`` writes it:
# Ryu (Adams, "Ryu: fast float-to-string conversion", PLDI 2018, its d2s.c), then repr's
# layout (exponent when the decimal point lies before the 4th digit after it or beyond the
# 16th digit, ``float_repr_style`` short).  For :mod:`rodsim.files.table_text`: repr costs
# 0.6 us a value, and a run's tables are tens of thousands of them.

_POW5_INV_BITS = 125
_POW5_BITS = 125


def _pow5_tables() -> tuple[np.ndarray, np.ndarray]:
    """Ryu's 125-bit tables, as (low, high) 64-bit words: ``ceil(2^(len(5^i) - 1 + 125) /
    5^i)`` for i < 342 and the top 125 bits of ``5^i`` for i < 326 (exact integers)."""
    inverse = np.zeros((342, 2), dtype=np.uint64)
    for i in range(342):
        v = (1 << ((5**i).bit_length() - 1 + _POW5_INV_BITS)) // 5**i + 1
        inverse[i] = (v & (2**64 - 1), v >> 64)
    direct = np.zeros((326, 2), dtype=np.uint64)
    for i in range(326):
        n = (5**i).bit_length()
        v = 5**i >> (n - _POW5_BITS) if n >= _POW5_BITS else 5**i << (_POW5_BITS - n)
        direct[i] = (v & (2**64 - 1), v >> 64)
    return inverse, direct


_POW5_INV, _POW5 = _pow5_tables()
_U0, _U1, _U2, _U5, _U10 = (np.uint64(k) for k in (0, 1, 2, 5, 10))
_LOW32, _U32, _U64 = np.uint64(0xFFFFFFFF), np.uint64(32), np.uint64(64)


@njit(cache=True)
def _umul128(a, b):
    """The 128-bit product of two uint64, as (low, high) words."""
    a_lo, a_hi, b_lo, b_hi = a & _LOW32, a >> _U32, b & _LOW32, b >> _U32
    b00 = a_lo * b_lo
    mid1 = a_hi * b_lo + (b00 >> _U32)
    mid2 = a_lo * b_hi + (mid1 & _LOW32)
    return (mid2 << _U32) | (b00 & _LOW32), a_hi * b_hi + (mid1 >> _U32) + (mid2 >> _U32)


@njit(cache=True)
def _mul_shift(m, low, high, j):
    """``(m * (high 2^64 + low)) >> j`` for 64 < j < 128 (Ryu's mulShift64)."""
    lo0, hi0 = _umul128(m, low)
    lo2, hi2 = _umul128(m, high)
    s = hi0 + lo2
    hi = hi2 + (_U1 if s < hi0 else _U0)
    d = np.uint64(j - 64)
    return (hi << (_U64 - d)) | (s >> d)


@njit(cache=True)
def _pow5_factor(v):
    count = 0
    while v % _U5 == _U0:
        v = v // _U5
        count += 1
    return count


@njit(cache=True)
def _pow5_bits(e):
    """``ceil(log2(5^e))`` (1 for e = 0), for 0 <= e <= 3528."""
    return ((e * 1217359) >> 19) + 1


@njit(cache=True)
def _ryu_bounds(m2, e2, mm_shift):
    """Ryu's steps 2 and 3: the interval ``(vm, vp)`` of decimals that round to the double
    ``m2 2^e2``, its centre ``vr``, all scaled by ``10^-e10``, and whether the low end and the
    centre drop only zeros when digits are removed."""
    accept = (m2 & _U1) == _U0
    mv = np.uint64(4) * m2
    mm = mv - _U1 - np.uint64(mm_shift)
    vm_tz = False
    vr_tz = False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)
        e10 = q
        i = -e2 + q + _POW5_INV_BITS + _pow5_bits(q) - 1
        low, high = _POW5_INV[q, 0], _POW5_INV[q, 1]
        vr, vp = _mul_shift(mv, low, high, i), _mul_shift(mv + _U2, low, high, i)
        vm = _mul_shift(mm, low, high, i)
        if q <= 21:
            if mv % _U5 == _U0:
                vr_tz = _pow5_factor(mv) >= q
            elif accept:
                vm_tz = _pow5_factor(mm) >= q
            elif _pow5_factor(mv + _U2) >= q:
                vp = vp - _U1
    else:
        q = (((-e2) * 732923) >> 20) - (1 if -e2 > 1 else 0)
        e10 = q + e2
        i = -e2 - q
        j = q - (_pow5_bits(i) - _POW5_BITS)
        low, high = _POW5[i, 0], _POW5[i, 1]
        vr, vp = _mul_shift(mv, low, high, j), _mul_shift(mv + _U2, low, high, j)
        vm = _mul_shift(mm, low, high, j)
        if q <= 1:
            vr_tz = True
            if accept:
                vm_tz = mm_shift == 1
            else:
                vp = vp - _U1
        elif q < 63:
            vr_tz = (mv & ((_U1 << np.uint64(q)) - _U1)) == _U0
    return vr, vp, vm, e10, vm_tz, vr_tz, accept


@njit(cache=True)
def _ryu_digits(vr, vp, vm, vm_tz, vr_tz, accept):
    """Ryu's step 4: the shortest digits in ``(vm, vp)``, correctly rounded (half to even);
    returns (digits, the number of digits removed)."""
    removed = 0
    if vm_tz or vr_tz:  # the general case
        last = _U0
        while vp // _U10 > vm // _U10:
            vm_tz = vm_tz and vm % _U10 == _U0
            vr_tz = vr_tz and last == _U0
            last = vr % _U10
            vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
            removed += 1
        if vm_tz:
            while vm % _U10 == _U0:
                vr_tz = vr_tz and last == _U0
                last = vr % _U10
                vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
                removed += 1
        if vr_tz and last == _U5 and vr % _U2 == _U0:
            last = np.uint64(4)  # exactly half way: round to even
        up = (vr == vm and (not accept or not vm_tz)) or last >= _U5
        return vr + (_U1 if up else _U0), removed
    up = False  # the common case: no trailing zeros to track
    hundred = np.uint64(100)
    if vp // hundred > vm // hundred:
        up = vr % hundred >= np.uint64(50)
        vr, vp, vm = vr // hundred, vp // hundred, vm // hundred
        removed += 2
    while vp // _U10 > vm // _U10:
        up = vr % _U10 >= _U5
        vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
        removed += 1
    return vr + (_U1 if (vr == vm or up) else _U0), removed


@njit(cache=True)
def _shortest(bits):
    """(digits, e10): the shortest decimal ``digits 10^e10`` that reads back as the positive
    finite double of IEEE bits ``bits`` (Ryu's d2d)."""
    ieee_m = bits & 0xFFFFFFFFFFFFF
    ieee_e = (bits >> 52) & 0x7FF
    m2 = np.uint64(ieee_m)
    if ieee_e == 0:
        e2 = -1076
    else:
        e2 = ieee_e - 1077
        m2 = m2 | (_U1 << np.uint64(52))
    mm_shift = 1 if (ieee_m != 0 or ieee_e <= 1) else 0
    vr, vp, vm, e10, vm_tz, vr_tz, accept = _ryu_bounds(m2, e2, mm_shift)
    digits, removed = _ryu_digits(vr, vp, vm, vm_tz, vr_tz, accept)
    return digits, e10 + removed


@njit(cache=True)
def _n_digits(v):
    """How many decimal digits the uint64 ``v`` has (1 for 0)."""
    n = 1
    while v >= _U10:
        v = v // _U10
        n += 1
    return n


@njit(cache=True)
def _put_digits(out, pos, v):
    """The decimal digits of the uint64 ``v`` at ``out[pos:]``; returns the end."""
    n = _n_digits(v)
    for k in range(n - 1, -1, -1):
        out[pos + k] = 48 + np.uint8(v % _U10)
        v = v // _U10
    return pos + n


@njit(cache=True)
def _put_two(out, pos, a, b):
    """The two characters of codes ``a``, ``b`` at ``out[pos:]``; returns the end."""
    out[pos] = a
    out[pos + 1] = b
    return pos + 2


@njit(cache=True)
def _put_scientific(out, pos, digits, n, decpt):
    """``d.ddde-XX`` (repr's exponent form: at least two exponent digits)."""
    end = _put_digits(out, pos + 1, digits)
    out[pos] = out[pos + 1]
    if n > 1:
        out[pos + 1] = 46
        pos = end
    else:
        pos += 1
    ex = decpt - 1
    pos = _put_two(out, pos, 101, 45 if ex < 0 else 43)  # e- or e+
    ex = abs(ex)
    if ex < 10:
        out[pos] = 48
        pos += 1
    return _put_digits(out, pos, np.uint64(ex))


@njit(cache=True)
def _put_positional(out, pos, digits, n, decpt):
    """``ddd.ddd``, ``0.000ddd`` or ``ddd000.0``: the decimal point ``decpt`` digits in."""
    if decpt <= 0:
        pos = _put_two(out, pos, 48, 46)  # 0.
        for _ in range(-decpt):
            out[pos] = 48
            pos += 1
        return _put_digits(out, pos, digits)
    if decpt < n:
        end = _put_digits(out, pos + 1, digits)
        for k in range(decpt):
            out[pos + k] = out[pos + 1 + k]
        out[pos + decpt] = 46
        return end
    pos = _put_digits(out, pos, digits)
    for _ in range(decpt - n):
        out[pos] = 48
        pos += 1
    return _put_two(out, pos, 46, 48)  # .0


@njit(cache=True)
def put_repr(out, pos, bits):
    """``repr`` of the double of IEEE bits ``bits`` (an int64) at ``out[pos:]``, NaN written
    empty (a table's missing value); returns the end."""
    b = bits & 0x7FFFFFFFFFFFFFFF
    if (b >> 52) == 0x7FF and b & 0xFFFFFFFFFFFFF:
        return pos
    if bits < 0:
        out[pos] = 45
        pos += 1
    if (b >> 52) == 0x7FF:
        out[pos] = 105  # i
        return _put_two(out, pos + 1, 110, 102)  # nf
    if b == 0:
        out[pos] = 48  # 0
        return _put_two(out, pos + 1, 46, 48)  # .0
    digits, e10 = _shortest(b)
    n = _n_digits(digits)
    decpt = n + e10  # the value is 0.DIGITS 10^decpt
    if decpt <= -4 or decpt > 16:
        return _put_scientific(out, pos, digits, n, decpt)
    return _put_positional(out, pos, digits, n, decpt)


@njit(cache=True)
def csv_rows(bits, integer, out):
    """The CSV lines of a table of numbers: ``bits[r, c]`` the IEEE bits of a float (an
    int64 view) or, where ``integer[c]``, the integer itself; fields joined by commas, each
    line ended by a newline, into ``out`` (at least ``rows (26 columns + 1)`` bytes: a field
    is at most 24).  Returns the number of bytes written."""
    rows, cols = bits.shape
    pos = 0
    for r in range(rows):
        for c in range(cols):
            if c:
                out[pos] = 44
                pos += 1
            v = bits[r, c]
            if integer[c] == 0:
                pos = put_repr(out, pos, v)
            elif v < 0:
                out[pos] = 45
                pos = _put_digits(out, pos + 1, np.uint64(-v))
            else:
                pos = _put_digits(out, pos, np.uint64(v))
        out[pos] = 10
        pos += 1
    return pos
