"""Validators of user input that name the parameter at fault.

Every public entry point of the package checks its arguments with these
functions before anything is assembled or solved. They refuse silent
coercions: a bool is not a number, the string ``"4"`` is not 4, ``2.5`` is
not the integer 2, ``"false"`` is not ``False``; numpy integer and float
scalars are numbers. NaN and infinities are refused where a finite number is
needed.

The errors are :class:`InputError` (a :class:`ValueError`, for a wrong
value), :class:`InputTypeError` (a :class:`TypeError` for a wrong type, and
also an :class:`InputError`, so that ``except ValueError`` catches every bad
input) and :class:`InputIndexError` (an index out of range, also an
:class:`IndexError`). The message starts with the name of the parameter.

Examples
--------
>>> real("EI2", 2)
2.0
>>> real("EI2", True, positive=True)
Traceback (most recent call last):
...
skfem_reissner._checks.InputTypeError: EI2 must be a positive finite number, got True (a bool)
>>> integer("node", 2.5)
Traceback (most recent call last):
...
skfem_reissner._checks.InputTypeError: node must be an integer, got 2.5
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "InputError",
    "InputIndexError",
    "InputTypeError",
    "boolean",
    "callable_or_none",
    "choice",
    "index",
    "integer",
    "name_or_none",
    "real",
    "real_array",
    "vector",
]


class InputError(ValueError):
    """A bad argument value; the message names the parameter."""


class InputTypeError(InputError, TypeError):
    """An argument of the wrong type (also a :class:`ValueError`)."""


class InputIndexError(InputError, IndexError):
    """An index out of range (also a :class:`ValueError`)."""


def _kind(value: object) -> str:
    if isinstance(value, (bool, np.bool_)):
        return " (a bool)"
    if isinstance(value, str):
        return " (a string)"
    return f" (a {type(value).__name__})"


def _show(value: object) -> str:
    """``repr`` of a value, numpy scalars shown as Python ones (``1.0``, not ``np.float64(1.0)``)."""
    if isinstance(value, np.generic):
        return repr(value.item())
    return repr(value)


def _requirement(positive: bool, nonnegative: bool, finite: bool) -> str:
    if positive:
        return "a positive finite number" if finite else "a positive number"
    if nonnegative:
        return "a non-negative finite number" if finite else "a non-negative number"
    return "a finite number" if finite else "a number"


def _scalar(value: object) -> object:
    """A 0-d numeric numpy array as its scalar, anything else unchanged."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        return value[()]
    return value


def is_real(value: object) -> bool:
    """Whether ``value`` is a real number (not a bool, not a string)."""
    value = _scalar(value)
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def real(
    name: str,
    value: object,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    finite: bool = True,
    minimum: float | None = None,
    maximum: float | None = None,
) -> float:
    """A real number as a float.

    Parameters
    ----------
    name : str
        Name of the parameter, used in the message.
    value : object
        The argument; an int, float or numpy scalar (not a bool or a string).
    positive, nonnegative : bool
        Require ``value > 0`` (``>= 0``).
    finite : bool
        Refuse infinities (NaN is always refused).
    minimum, maximum : float, optional
        Inclusive bounds.

    Returns
    -------
    float

    Raises
    ------
    InputTypeError
        If ``value`` is not a real number.
    InputError
        If it is NaN, infinite (with ``finite``) or out of bounds.

    Examples
    --------
    >>> real("cut", np.float32(0.5), minimum=0.0, maximum=1.0)
    0.5
    >>> real("w", float("nan"))
    Traceback (most recent call last):
    ...
    skfem_reissner._checks.InputError: w must be a finite number, got nan
    """
    need = _requirement(positive, nonnegative, finite)
    value = _scalar(value)
    if not is_real(value):
        raise InputTypeError(f"{name} must be {need}, got {_show(value)}{_kind(value)}")
    v = float(value)  # type: ignore[arg-type]
    if math.isnan(v) or (finite and math.isinf(v)):
        raise InputError(f"{name} must be {need}, got {v!r}")
    if (positive and not v > 0.0) or (nonnegative and not v >= 0.0):
        raise InputError(f"{name} must be {need}, got {v!r}")
    if minimum is not None and v < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {v!r}")
    if maximum is not None and v > maximum:
        raise InputError(f"{name} must be <= {maximum}, got {v!r}")
    return v


def integer(
    name: str, value: object, *, minimum: int | None = None, maximum: int | None = None
) -> int:
    """An integer (int or numpy integer; not a bool, a float or a string).

    Examples
    --------
    >>> integer("steps", np.int64(4), minimum=1)
    4
    >>> integer("steps", 0, minimum=1)
    Traceback (most recent call last):
    ...
    skfem_reissner._checks.InputError: steps must be an integer >= 1, got 0
    """
    value = _scalar(value)
    need = "an integer"
    if minimum is not None and maximum is not None:
        need = f"an integer in {minimum}..{maximum}"
    elif minimum is not None:
        need = f"an integer >= {minimum}"
    elif maximum is not None:
        need = f"an integer <= {maximum}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise InputTypeError(f"{name} must be {need}, got {_show(value)}"
                             + ("" if is_real(value) else _kind(value)))
    v = int(value)
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        raise InputError(f"{name} must be {need}, got {v}")
    return v


def index(name: str, value: object, size: int, what: str = "index") -> int:
    """An index into ``size`` items; negative values count from the end (as in Python).

    Examples
    --------
    >>> index("node", -1, 5)
    4
    >>> index("node", 5, 5)
    Traceback (most recent call last):
    ...
    skfem_reissner._checks.InputIndexError: node 5 out of range for 5 items (0..4, or -5..-1 from the end)
    """
    value = _scalar(value)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise InputTypeError(f"{name} {_show(value)} is not an integer"
                             + ("" if is_real(value) else _kind(value)))
    v = int(value)
    if not -size <= v < size:
        raise InputIndexError(
            f"{name} {v} out of range for {size} items (0..{size - 1}, or -{size}..-1 from the end)")
    return v % size


def boolean(name: str, value: object) -> bool:
    """``True`` or ``False`` (or a numpy bool); not 0, 1 or ``"false"``.

    Examples
    --------
    >>> boolean("follower", np.bool_(True))
    True
    >>> boolean("follower", "false")
    Traceback (most recent call last):
    ...
    skfem_reissner._checks.InputTypeError: follower must be True or False, got 'false' (a string)
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InputTypeError(f"{name} must be True or False, got {value!r}{_kind(value)}")


def choice(name: str, value: object, options: Sequence[str]) -> str:
    """One of the strings ``options``.

    Examples
    --------
    >>> choice("kernel", "numba", ("auto", "numpy", "numba"))
    'numba'
    """
    if not isinstance(value, str):
        raise InputTypeError(f"{name} must be one of {list(options)}, got {value!r}{_kind(value)}")
    if value not in options:
        raise InputError(f"{name} must be one of {list(options)}, got {value!r}")
    return value


def name_or_none(name: str, value: object) -> str | None:
    """A string or None (labels of beams and interfaces)."""
    if value is None or isinstance(value, str):
        return value
    raise InputTypeError(f"{name} must be a string or None, got {value!r}{_kind(value)}")


def callable_or_none(name: str, value: object) -> Callable[..., Any] | None:
    """A callable or None (progress callbacks)."""
    if value is None or callable(value):
        return value  # type: ignore[return-value]
    raise InputTypeError(f"{name} must be callable or None, got {value!r}{_kind(value)}")


def real_array(name: str, value: object, *, finite: bool = True,
               allow_nan: bool = False) -> NDArray[np.float64]:
    """An array of real numbers as floats (any shape; no bools, strings or None).

    With ``allow_nan`` NaN entries are kept (they mark free components).

    Examples
    --------
    >>> real_array("reference", [[0, 1], [1, 0]]).shape
    (2, 2)
    >>> real_array("twist", ["0.1"])
    Traceback (most recent call last):
    ...
    skfem_reissner._checks.InputTypeError: twist must contain numbers only, got '0.1' (a string)
    """
    if isinstance(value, (str, bytes)):
        raise InputTypeError(f"{name} must be numbers, got {value!r}{_kind(value)}")
    try:
        arr = np.asarray(value)
        if isinstance(value, (list, tuple)) and arr.dtype.kind in "iuf":
            # numpy turns [0.0, True] into floats: look at the items themselves
            for v in np.array(value, dtype=object).ravel():
                if not is_real(v):
                    raise InputTypeError(
                        f"{name} must contain numbers only, got {_show(v)}{_kind(v)}")
    except InputError:
        raise
    except (TypeError, ValueError) as err:  # ragged nesting
        raise InputTypeError(f"{name} must be an array of numbers, got {value!r}") from err
    kind = arr.dtype.kind
    if kind == "O" or kind in "US":
        for v in arr.ravel():
            if kind in "US":
                v = v.item()
            if not is_real(v):
                raise InputTypeError(
                    f"{name} must contain numbers only, got {_show(v)}{_kind(v)}")
        arr = arr.astype(np.float64)
    elif kind == "b":
        raise InputTypeError(f"{name} must contain numbers, not bools, got {value!r}")
    elif kind not in "iuf":
        raise InputTypeError(f"{name} must contain real numbers, got dtype {arr.dtype}")
    arr = np.asarray(arr, dtype=np.float64)
    bad = np.zeros(arr.shape, dtype=bool)
    if finite:
        bad |= np.isinf(arr)
    if not allow_nan:
        bad |= np.isnan(arr)
    if np.any(bad):
        where = np.argwhere(bad)[0]
        at = f" at {tuple(int(i) for i in where)}" if arr.ndim > 1 else (
            f" (component {int(where[0])})" if arr.ndim == 1 else "")
        raise InputError(f"{name} must be finite, got {arr[tuple(where)]!r}{at}")
    return arr


def vector(name: str, value: object, length: int = 3, *, allow_nan: bool = False,
           allow_none: bool = False) -> NDArray[np.float64]:
    """A vector of ``length`` finite real numbers.

    With ``allow_none`` a ``None`` component becomes NaN (a free component);
    with ``allow_nan`` NaN components are kept.

    Examples
    --------
    >>> vector("force", (0, 1, np.float32(2))).tolist()
    [0.0, 1.0, 2.0]
    >>> vector("force", [0, 1])
    Traceback (most recent call last):
    ...
    skfem_reissner._checks.InputError: force must have 3 components, got 2: [0, 1]
    """
    if value is None or isinstance(value, (str, bytes)) or is_real(value) or isinstance(
            value, (bool, np.bool_)):
        raise InputTypeError(
            f"{name} must be a sequence of {length} numbers, got {value!r}{_kind(value)}")
    if allow_none:
        try:
            items = list(value)  # type: ignore[call-overload]
        except TypeError:
            raise InputTypeError(
                f"{name} must be a sequence of {length} numbers, got {value!r}") from None
        value = [np.nan if v is None else v for v in items]
        allow_nan = True
    arr = real_array(name, value, allow_nan=allow_nan)
    if arr.ndim != 1 or arr.size != length:
        got = f"shape {arr.shape}" if arr.ndim != 1 else f"{arr.size}"
        shown = value.tolist() if isinstance(value, np.ndarray) else value
        raise InputError(f"{name} must have {length} components, got {got}: {shown!r}")
    return arr
