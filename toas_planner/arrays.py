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


def readonly_view(values: ArrayLike) -> np.ndarray:
    """Return ``values`` as a C-contiguous float64 array that cannot be written to.

    A view where ``values`` already is one (a copy only where the dtype or
    the memory order needs it), unlike :func:`readonly`: for arguments of
    compiled loops, which get one signature whether the caller's array was
    writable or not.

    Parameters
    ----------
    values : array_like
        Any shape.

    Returns
    -------
    numpy.ndarray
        With ``writeable`` False; ``values`` itself stays as it was.
    """
    view = np.ascontiguousarray(values, dtype=float).view()
    view.setflags(write=False)
    return view
