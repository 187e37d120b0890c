"""Every number unchanged (issue 11): the hashes of ``tests/golden.py``'s cases, recorded
before the architecture change, still match to the bit."""

from __future__ import annotations

import json

import pytest

import golden

STORED = json.loads(golden.GOLDEN.read_text())


def test_every_case_is_recorded():
    assert sorted(STORED) == sorted(golden.cases())


@pytest.mark.parametrize("name", sorted(golden.cases()))
def test_case_is_bit_identical(name):
    got = golden.compute(name)
    want = STORED[name]
    differ = sorted(k for k in set(got) | set(want) if got.get(k) != want.get(k))
    assert not differ, f"{name}: these results changed: {', '.join(differ)}"


def test_digest_tells_arrays_apart():
    import numpy as np

    a = np.arange(4.0)
    assert golden.digest(a) == golden.digest(a.copy())
    assert golden.digest(a) != golden.digest(a.astype(np.float32))
    assert golden.digest(a) != golden.digest(a.reshape(2, 2))
    b = a.copy()
    b[3] = np.nextafter(3.0, 4.0)  # one ulp
    assert golden.digest(a) != golden.digest(b)
