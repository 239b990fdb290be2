"""The resumable store of an ensemble: one NetCDF file per finished member.

Each file is written as a temporary file renamed into place, so it is either complete or
absent; it carries the key of its run (everything that shapes it: the parameters, settings,
output fields, terrain, member function and package version), and a later call with the
same store reuses only the members whose key matches.
"""
import functools
import hashlib
import json
import numbers
import os
import types

import numpy as np

from .. import __version__
from ..results import dataset_to_netcdf, netcdf_to_dataset


def _jsonable(value):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    return str(value)


def member_key(row, settings, fields, fingerprint, member_function):
    """The text that identifies a member's run in the store: its parameters, the settings,
    the fields kept, the terrain's fingerprint, the member function
    (:func:`function_identity`) and the package version."""
    return json.dumps(
        {"parameters": {k: _jsonable(v) for k, v in row.items()},
         "settings": {k: _jsonable(v) for k, v in settings.items()},
         "fields": list(fields), "terrain": fingerprint,
         "member_function": function_identity(member_function), "version": __version__},
        sort_keys=True,
    )


def function_identity(function):
    """What identifies a member function: its qualified name and a digest of its code.

    The digest covers the bytecode, names and constants (nested functions included), the
    defaults and the closure's values; a :func:`functools.partial` adds its arguments, a
    callable object its class's ``__call__`` and its attributes, by their ``repr`` (so
    arguments without a stable ``repr`` make a key that never matches: the member reruns).

    Examples
    --------
    >>> def f(x):
    ...     return x + 1
    >>> def g(x):
    ...     return x + 2
    >>> f.__qualname__ = g.__qualname__ = "same"
    >>> function_identity(f)["name"] == function_identity(g)["name"]
    True
    >>> function_identity(f)["code"] == function_identity(g)["code"]
    False
    """
    if isinstance(function, functools.partial):
        return {"partial": function_identity(function.func), "args": repr(function.args),
                "keywords": repr(sorted(function.keywords.items()))}
    if not isinstance(function, types.FunctionType | types.MethodType):
        kind = type(function)
        call = getattr(kind, "__call__", None)  # noqa: B004 - the method itself, not a test
        return {"object": f"{kind.__module__}.{kind.__qualname__}",
                "call": function_identity(call) if isinstance(call, types.FunctionType)
                else repr(call),
                "state": repr(sorted(vars(function).items())) if hasattr(function, "__dict__")
                else repr(function)}
    if isinstance(function, types.MethodType):
        return {"method": function_identity(function.__func__),
                "self": function_identity(function.__self__)}
    digest = hashlib.sha1()
    _digest_code(function.__code__, digest)
    cells = tuple(_contents(cell) for cell in function.__closure__ or ())
    for extra in (function.__defaults__, function.__kwdefaults__, cells):
        digest.update(repr(extra).encode())
    return {"name": f"{function.__module__}.{function.__qualname__}",
            "code": digest.hexdigest()}


def _contents(cell):
    try:
        return cell.cell_contents
    except ValueError:  # a closure variable not assigned yet
        return None


def _digest_code(code, digest):
    digest.update(code.co_code)
    digest.update(repr((code.co_names, code.co_varnames)).encode())
    for constant in code.co_consts:
        if isinstance(constant, types.CodeType):
            _digest_code(constant, digest)
        else:
            digest.update(repr(constant).encode())


class MemberStore:
    """A directory of one NetCDF file per finished member (``member_00012.nc``).

    A failed member leaves ``member_00012.failed.json`` (its error) instead; it is rerun
    on resume.
    """

    def __init__(self, directory):
        self.directory = os.fspath(directory)
        os.makedirs(self.directory, exist_ok=True)

    def path(self, member, suffix=".nc"):
        return os.path.join(self.directory, f"member_{member:05d}{suffix}")

    def load(self, member, key):
        """The stored member's dataset if its file exists and matches ``key``, else None."""
        path = self.path(member)
        if not os.path.exists(path):
            return None
        ds = netcdf_to_dataset(path)
        return ds if ds.attrs.get("member_key") == key else None

    def save(self, member, ds):
        path = self.path(member)
        temporary = f"{path}.tmp-{os.getpid()}"
        dataset_to_netcdf(ds, temporary)
        os.replace(temporary, path)
        failed = self.path(member, ".failed.json")
        if os.path.exists(failed):
            os.remove(failed)

    def save_failure(self, member, key, error):
        path = self.path(member, ".failed.json")
        temporary = f"{path}.tmp-{os.getpid()}"
        with open(temporary, "w") as stream:
            json.dump({"member": member, "member_key": key, "error": error}, stream, indent=1)
        os.replace(temporary, path)
