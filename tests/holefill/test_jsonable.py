"""to_jsonable turns numpy-laden results into values json.dumps(allow_nan=False) accepts."""

from __future__ import annotations

import json

import numpy as np
from holefill.jsonable import to_jsonable


def test_arrays_scalars_and_non_finite_values_become_plain() -> None:
    value = {1: np.arange(3, dtype=np.int32), "t": (np.float32(0.5), float("inf")), "n": [np.nan, np.bool_(True)]}
    plain = to_jsonable(value)
    assert plain == {"1": [0, 1, 2], "t": [0.5, None], "n": [None, True]}
    json.dumps(plain, allow_nan=False)
