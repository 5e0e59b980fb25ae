"""Expression templates: a component's pure expression code built once per structure.

Building an expression in Python costs about 20-30 us per CasADi operation (SWIG's
argument conversion, not the arithmetic), so a wedge gear's ~300 operations cost ~7 ms
and a 212-vehicle train seconds, although its couplings are a handful of structures.
Calling a CasADi Function on symbols costs ~30 us whatever its size, and gives the same
expression graph operation for operation (each operation is re-created, with CasADi's
construction-time simplifications, in the function's order).  So a component's pure
expression helper is decorated::

    @expression_template
    def wedge_bounds(s, v, theta, h1, ..., *, stroke, force, interp):
        ...                       # ordinary CasADi code, no declarations
        return upper, lower

and called as before.  Positional arguments are the inputs (SX scalars or numbers:
symbols, expressions, constants); keyword arguments are the structure (tables as arrays,
options, functions) and form, with the function, the key of the template.  The first
call with a key builds the function on fresh symbols; every later call instantiates it.
The helper must be a function of its arguments only: no declarations (parameters,
states, outputs), no branch on an input's value, no free symbol (the model time is
passed as an input).  docs/architecture.md, "Templates", has the measurements.
"""

from collections import OrderedDict
from contextlib import contextmanager
from functools import wraps

import casadi as ca
import numpy as np

from ltdmodel.config import TEMPLATE_CACHE_SIZE
from ltdmodel.errors import ModelError

_TEMPLATES = OrderedDict()  # (function, static key) -> (Function, single output?)
_DIRECT = [False]  # inside direct_building(): every helper runs as plain Python


def static_key(value):
    """A hashable, exact key of a structural argument: arrays by dtype, shape and bytes,
    functions by identity, tuples and dicts element by element; None for a value
    that cannot be part of a key."""
    if isinstance(value, np.ndarray):
        return ("array", value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, (tuple, list)):
        keys = tuple(static_key(v) for v in value)
        return None if None in keys else (type(value).__name__,) + keys
    if isinstance(value, dict):
        keys = tuple(sorted((k, static_key(v)) for k, v in value.items()))
        return None if any(k is None for _, k in keys) else ("dict",) + keys
    if callable(value):  # by identity: two closures of one name may differ
        return ("function", value)
    if isinstance(value, float):  # exactly: 0.0 and -0.0 are equal keys, not equal tables
        return ("float", float(value).hex())
    if isinstance(value, (bool, int, str, type(None))):
        return (type(value).__name__, value)
    return None


def _key(fn, n, static):
    """The template's key: the function, its number of inputs, its structure."""
    keys = []
    for name, value in sorted(static.items()):
        k = static_key(value)
        if k is None:
            raise ModelError(f"expression template {fn.__qualname__}: structural argument "
                             f"'{name}' ({type(value).__name__}) cannot be part of its key "
                             "(arrays, numbers, strings, functions and tuples or dicts of "
                             "them can)")
        keys.append((name, k))
    return (fn.__module__, fn.__qualname__, n, tuple(keys))


def _build(fn, n, static):
    """The Function of ``fn`` on ``n`` fresh scalar inputs."""
    inputs = [ca.SX.sym(f"in{i}") for i in range(n)]
    out = fn(*inputs, **static)
    single = not isinstance(out, (tuple, list))
    outs = [ca.SX(o) for o in ([out] if single else out)]
    try:
        f = ca.Function(fn.__name__, inputs, outs)
    except RuntimeError as err:
        raise ModelError(f"expression template {fn.__qualname__}: its expressions use a "
                         f"symbol that is not one of its inputs ({str(err).splitlines()[-1]}); "
                         "pass every symbol (the model time too) as a positional "
                         "argument") from None
    return f, single


def expression_template(fn):
    """Decorator: ``fn``'s expressions built once per structure (module docstring)."""
    @wraps(fn)
    def instantiate(*inputs, **static):
        if _DIRECT[0]:
            return fn(*inputs, **static)
        key = _key(fn, len(inputs), static)
        entry = _TEMPLATES.get(key)
        if entry is None:
            entry = _TEMPLATES[key] = _build(fn, len(inputs), static)
            while len(_TEMPLATES) > TEMPLATE_CACHE_SIZE:
                _TEMPLATES.popitem(last=False)
        else:
            _TEMPLATES.move_to_end(key)
        f, single = entry
        # converting an SX to SX costs as much as an operation: only numbers are converted
        out = f.call([x if isinstance(x, ca.SX) else ca.SX(float(x)) for x in inputs])
        return out[0] if single else tuple(out)

    instantiate.template_of = fn
    return instantiate


def building_directly():
    """Whether inside :func:`direct_building` (then no instance is bound to a prototype
    either: ltdmodel.modelling.instances)."""
    return _DIRECT[0]


def templates_built():
    """How many expression templates are cached (for tests and benchmarks)."""
    return len(_TEMPLATES)


@contextmanager
def direct_building():
    """Within it, every template helper runs its Python code on its arguments, as without
    the decorator, and every component is built by its constructor, none bound to a
    prototype (what the templates and instances are checked against:
    tests/modelling/test_templates.py, test_instances.py)."""
    before, _DIRECT[0] = _DIRECT[0], True
    try:
        yield
    finally:
        _DIRECT[0] = before
