"""Python's ``repr`` of many float64 at once, compiled (:mod:`hybrid_sim.jit`): the shortest decimal
that reads back as the same float, the nearest of those to it (Ryū: U. Adams, "Ryū: fast
float-to-string conversion", PLDI 2018, section 3: the digits of the interval of the float's
neighbours' midpoints, exact 128-bit products with 5^±q), in ``repr``'s layout (``float_repr``:
positional for a decimal point position -4 < p <= 16, else ``d.ddde±XX``; ``nan``, ``inf``, ``-0.0``).
tests/interface/test_float_text.py compares it with ``repr``. ROS-free.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from hybrid_sim import jit

__all__ = ["float_texts"]

_POW5_INV_BITS = 125  # bits of the table values (Ryū's DOUBLE_POW5_INV_BITCOUNT, DOUBLE_POW5_BITCOUNT)
_POW5_BITS = 125
_MAX_TEXT = 24  # the longest repr of a float64: "-2.2250738585072014e-308"


def _pow5_tables() -> tuple[np.ndarray, np.ndarray]:
    """Ryū's tables as four 32-bit limbs each (least significant first): ``2^(bits(5^q) - 1 + 125) //
    5^q + 1`` for q in 0..341 (for e2 >= 0) and ``5^i`` scaled to 125 bits (truncated) for i in 0..325."""
    def limbs(values: list[int]) -> np.ndarray:
        return np.array([[(v >> (32 * k)) & 0xFFFFFFFF for k in range(4)] for v in values], dtype=np.uint64)

    def scaled(p: int) -> int:
        shift = p.bit_length() - _POW5_BITS
        return p >> shift if shift >= 0 else p << -shift

    return (limbs([(1 << ((5**q).bit_length() - 1 + _POW5_INV_BITS)) // 5**q + 1 for q in range(342)]),
            limbs([scaled(5**i) for i in range(326)]))


_POW5_INV, _POW5 = _pow5_tables()
_U32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_S64 = np.uint64(64)


@jit.compile_inline
def _mul_shift(m, table, row, j):
    """``(m * table[row]) >> j`` (0 <= m < 2^56, 64 <= j < 192) as int64: 32-bit limbs in uint64, no overflow."""
    m = np.uint64(m)
    m0, m1 = m & _U32, m >> _S32
    a0, a1, a2, a3 = table[row, 0], table[row, 1], table[row, 2], table[row, 3]
    p00, p01, p02, p03 = m0 * a0, m0 * a1, m0 * a2, m0 * a3
    p10, p11, p12, p13 = m1 * a0, m1 * a1, m1 * a2, m1 * a3
    c0 = p00 & _U32
    c1 = (p00 >> _S32) + (p01 & _U32) + (p10 & _U32) + (c0 >> _S32)
    c2 = (p01 >> _S32) + (p02 & _U32) + (p10 >> _S32) + (p11 & _U32) + (c1 >> _S32)
    c3 = (p02 >> _S32) + (p03 & _U32) + (p11 >> _S32) + (p12 & _U32) + (c2 >> _S32)
    c4 = (p03 >> _S32) + (p12 >> _S32) + (p13 & _U32) + (c3 >> _S32)
    c5 = (p13 >> _S32) + (c4 >> _S32)
    middle = (c2 & _U32) | ((c3 & _U32) << _S32)  # bits 64..127 of the product
    top = (c4 & _U32) | ((c5 & _U32) << _S32)  # bits 128..191
    low, high = (middle, top) if j < 128 else (top, np.uint64(0))
    bit = np.uint64(j % 64)
    if bit == np.uint64(0):
        return np.int64(low)
    return np.int64((low >> bit) | ((high << (_S64 - bit)) & np.uint64(0x7FFFFFFFFFFFFFFF)))


@jit.compile_inline
def _pow5_bits(e):
    """ceil(log2(5^e)) for 1 <= e <= 3528 (1 for e = 0)."""
    return ((e * 1217359) >> 19) + 1


@jit.compile_inline
def _pow5_multiple(value, q):
    """True when 5^q divides ``value`` (> 0)."""
    count = 0
    while value % 5 == 0:
        value //= 5
        count += 1
    return count >= q


@jit.compile
def _shortest(bits):
    """(digits, decimal exponent) of the finite, nonzero, positive float64 with these bits (int64)."""
    mantissa, exponent = bits & ((1 << 52) - 1), bits >> 52
    e2 = (1 if exponent == 0 else exponent) - 1023 - 52 - 2
    m2 = mantissa if exponent == 0 else (1 << 52) | mantissa
    accept_bounds = (m2 & 1) == 0  # round half to even reads the midpoints back as this float
    mv = 4 * m2
    mm_shift = 1 if (mantissa != 0 or exponent <= 1) else 0
    vm_trailing, vr_trailing = False, False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)  # floor(log10(2^e2)), less one above 2^3
        e10 = q
        j = -e2 + q + _POW5_INV_BITS + _pow5_bits(q) - 1
        vr = _mul_shift(mv, _POW5_INV, q, j)
        vp = _mul_shift(mv + 2, _POW5_INV, q, j)
        vm = _mul_shift(mv - 1 - mm_shift, _POW5_INV, q, j)
        if q <= 21:
            if mv % 5 == 0:
                vr_trailing = _pow5_multiple(mv, q)
            elif accept_bounds:
                vm_trailing = _pow5_multiple(mv - 1 - mm_shift, q)
            elif _pow5_multiple(mv + 2, q):
                vp -= 1
    else:
        q = ((-e2 * 732923) >> 20) - (1 if -e2 > 1 else 0)  # floor(log10(5^-e2)), less one above 5^1
        e10 = q + e2
        i = -e2 - q
        j = q - (_pow5_bits(i) - _POW5_BITS)
        vr = _mul_shift(mv, _POW5, i, j)
        vp = _mul_shift(mv + 2, _POW5, i, j)
        vm = _mul_shift(mv - 1 - mm_shift, _POW5, i, j)
        if q <= 1:
            vr_trailing = True
            if accept_bounds:
                vm_trailing = mm_shift == 1
            else:
                vp -= 1
        elif q < 63:
            vr_trailing = (mv & ((1 << q) - 1)) == 0
    removed, last = 0, 0
    if vm_trailing or vr_trailing:
        while vp // 10 > vm // 10:
            vm_trailing = vm_trailing and vm % 10 == 0
            vr_trailing = vr_trailing and last == 0
            last = vr % 10
            vr, vp, vm, removed = vr // 10, vp // 10, vm // 10, removed + 1
        if vm_trailing:
            while vm % 10 == 0:
                vr_trailing = vr_trailing and last == 0
                last = vr % 10
                vr, vp, vm, removed = vr // 10, vp // 10, vm // 10, removed + 1
        if vr_trailing and last == 5 and vr % 2 == 0:
            last = 4  # exactly half way: to even
        up = (vr == vm and (not accept_bounds or not vm_trailing)) or last >= 5
    else:
        up = False
        while vp // 10 > vm // 10:
            up = vr % 10 >= 5
            vr, vp, vm, removed = vr // 10, vp // 10, vm // 10, removed + 1
        up = vr == vm or up
    return vr + (1 if up else 0), e10 + removed


@jit.compile_inline
def _put_digits(out, at, value, count):
    """The ``count`` decimal digits of ``value`` (ASCII) at out[at:at + count]."""
    for k in range(count - 1, -1, -1):
        out[at + k] = 48 + value % 10
        value //= 10


@jit.compile_inline
def _put(out, at, text):
    """ASCII codes ``text`` at out[at:]; returns the end."""
    for k in range(len(text)):
        out[at + k] = text[k]
    return at + len(text)


_NAN, _INF, _ZERO = (np.frombuffer(text, dtype=np.uint8).copy() for text in (b"nan", b"inf", b"0.0"))


@functools.partial(jit.compile, nogil=True)  # a headless run's loop goes on meanwhile (sim.headless)
def _write_texts(values, out):
    """``repr`` of each of ``values`` (float64) into ``out`` (uint8, ``_MAX_TEXT + 1`` per value), each
    followed by a NUL; returns the bytes written."""
    bits_of = values.view(np.int64)
    at = 0
    for k in range(values.size):
        bits = bits_of[k]
        if values[k] != values[k]:
            at = _put(out, at, _NAN)
        else:
            if bits < 0:
                out[at] = 45  # "-"
                at += 1
                bits &= 0x7FFFFFFFFFFFFFFF
            if bits == 0x7FF0000000000000:
                at = _put(out, at, _INF)
            elif bits == 0:
                at = _put(out, at, _ZERO)
            else:
                digits, e10 = _shortest(bits)
                n, rest = 1, digits
                while rest >= 10:
                    rest //= 10
                    n += 1
                point = e10 + n  # the decimal point after this many digits
                if point <= -4 or point > 16:  # d.ddde±XX
                    _put_digits(out, at + 1, digits, n)
                    out[at] = out[at + 1]
                    if n > 1:
                        out[at + 1] = 46  # "."
                        at += 1
                    at += n
                    e = point - 1
                    out[at] = 101  # "e"
                    out[at + 1] = 45 if e < 0 else 43
                    e = -e if e < 0 else e
                    width = 2 if e < 100 else 3
                    _put_digits(out, at + 2, e, width)
                    at += 2 + width
                elif point <= 0:  # 0.000ddd
                    out[at] = 48
                    out[at + 1] = 46
                    at += 2
                    for _ in range(-point):
                        out[at] = 48
                        at += 1
                    _put_digits(out, at, digits, n)
                    at += n
                elif point >= n:  # ddd000.0
                    _put_digits(out, at, digits, n)
                    at += n
                    for _ in range(point - n):
                        out[at] = 48
                        at += 1
                    out[at] = 46
                    out[at + 1] = 48
                    at += 2
                else:  # dd.ddd
                    _put_digits(out, at + 1, digits, n)
                    for d in range(point):
                        out[at + d] = out[at + d + 1]
                    out[at + point] = 46
                    at += n + 1
        out[at] = 0
        at += 1
    return at


def float_texts(values: Any) -> list[str]:
    """``repr`` of each float of ``values`` (anything ``np.asarray`` reads as float64), in order."""
    floats = np.ascontiguousarray(values, dtype=np.float64).ravel()
    out = np.empty(floats.size * (_MAX_TEXT + 1), dtype=np.uint8)
    end = _write_texts(floats, out)
    return out[:end].tobytes().decode("ascii").split("\0")[:-1]
