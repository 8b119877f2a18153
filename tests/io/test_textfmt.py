"""The vectorised table formatter writes what printf writes."""

import numpy as np
import pytest

from eyeviewer.io.textfmt import Codes, Fixed, Nanos, format_rows, row_lengths


def _printf(values, d, na):
    return [na if np.isnan(v) else f"{v:.{d}f}" for v in values]


@pytest.mark.parametrize("d", [1, 3, 5, 6, 9])
def test_fixed_matches_printf(d):
    rng = np.random.default_rng(d)
    x = np.concatenate([
        rng.normal(0, 10, 4000), rng.normal(0, 1e-4, 500), rng.uniform(-2000, 2000, 500),
        [0.0, -0.0, 1e-12, -1e-12, 999.9999999, -999.99999999, 1234567.25, np.nan, 5.0, -5.0],
    ])
    got = format_rows([Fixed(x, d, b"n/a")], b"\t").decode().split("\n")[:-1]
    exp = _printf(x, d, "n/a")
    diff = [(g, e) for g, e in zip(got, exp) if g != e]
    # printf rounds the binary value, the formatter the scaled one: they can
    # differ only where the scaled value is a tie, by one unit in the last place
    assert len(diff) <= 2, diff[:5]
    for g, e in diff:
        assert abs(float(g) - float(e)) <= 1.01 * 10.0 ** -d


def test_nanos_are_exact_seconds():
    t = np.array([0, 1, 999_999_999, 1_000_000_000, 3_600_000_000_123, 604_800 * 10**9 - 1])
    got = format_rows([Nanos(t)], b",").decode().split("\n")[:-1]
    assert got == [f"{v // 10**9}.{v % 10**9:09d}" for v in t]


def test_rows_columns_codes_and_constants():
    x = np.array([1.5, np.nan, -0.25])
    labels = np.array([0, 2, 1], dtype=np.int8)
    text = format_rows([Nanos(np.array([0, 5, 10**9])), Fixed(x, 2, b""),
                        Codes(labels, ("fixation", "saccade", "blink")), b"..."], b",")
    assert text == (b"0.000000000,1.50,fixation,...\n"
                    b"0.000000005,,blink,...\n"
                    b"1.000000000,-0.25,saccade,...\n")
    assert list(row_lengths(text)) == [0, 30, 53, 83]


def test_empty_and_too_large():
    assert format_rows([Fixed(np.zeros(0), 6)], b"\t") == b""
    with pytest.raises(ValueError, match="too large"):
        format_rows([Fixed(np.array([1e20]), 6)], b"\t")
