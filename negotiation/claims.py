"""Claims as arrays: the one shape every task method and the search agree on.

    >>> as_claims([0.1, 0.2], 2).shape
    (1, 2)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from negotiation.errors import NegotiationInputError

FloatArray = np.ndarray


def as_claims(claims: Any, param_count: int) -> FloatArray:
    """Claims as a float array of shape ``(n, param_count)``; one claim may be 1-D.

    >>> as_claims([[0.0, 1.0], [0.2, 0.3]], 2).tolist()
    [[0.0, 1.0], [0.2, 0.3]]
    """
    array = np.asarray(claims, dtype=float)
    if array.ndim == 1:
        array = array.reshape(1, -1)
    if array.ndim != 2 or array.shape[1] != param_count:
        raise NegotiationInputError(
            f"claims of shape {array.shape} do not have {param_count} parameters each; "
            f"pass an (n, {param_count}) array"
        )
    return array
