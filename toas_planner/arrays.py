"""Read-only NumPy arrays: how stage results keep their arrays immutable."""

import numpy as np
from numpy.typing import ArrayLike, DTypeLike


def readonly(values: ArrayLike, dtype: DTypeLike = float) -> np.ndarray:
    """Return a copy of ``values`` as an array that cannot be written to.

    Parameters
    ----------
    values : array_like
        Any shape.
    dtype : numpy dtype, optional
        Default float.

    Returns
    -------
    numpy.ndarray
        A new array (never a view of ``values``) with ``writeable`` False.
    """
    array = np.array(values, dtype=dtype, copy=True)
    array.setflags(write=False)
    return array
