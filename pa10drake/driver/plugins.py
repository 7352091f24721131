"""Finding and constructing a driver backend named on the command line.

A backend is named ``MODULE:CLASS`` (the class imported from the Python
path; ``CLASS`` may be a dotted attribute path) or ``NAME``, an entry point
of the group ``pa10drake.backends`` that an installed package registers::

    [project.entry-points."pa10drake.backends"]
    my_pa10 = "my_package.backend:MyPa10"

It is constructed with the ``--backend-option KEY=VALUE`` pairs as keyword
arguments, every value a string (no options: no arguments).

Two kinds of error: ``BackendSpecError`` for a name or option that is wrong
(no such module, class or entry point, not a ``Pa10Backend``, an option the
constructor does not take: a usage error, exit 2), ``BackendStartError``
for a backend that was found but failed (its module raised on import, its
constructor raised: exit 1, with its words).
"""

import importlib
import importlib.metadata
import inspect

from pa10drake.driver.backend import Pa10Backend

ENTRY_POINT_GROUP = "pa10drake.backends"


class BackendSpecError(ValueError):
    """The backend's name or options are wrong (a usage error)."""


class BackendStartError(RuntimeError):
    """The backend was found but its module or constructor failed."""


def RegisteredBackends() -> dict:
    """{name: "module:attr"} of the entry points in ``pa10drake.backends``,
    sorted by name (the first of a name seen on the path wins, as Python's
    import does)."""
    found = {}
    for entry in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(entry.name, entry.value)
    return dict(sorted(found.items()))


def _import_module(module_name, what):
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        # Only the module itself (or a package on its way) missing is a
        # wrong name; a module that imports something missing is broken.
        if e.name is not None and (module_name == e.name
                                   or module_name.startswith(e.name + ".")):
            raise BackendSpecError(
                f"{what}: no module named {e.name!r} on the Python path (the "
                f"pa10drake command does not look in the current directory: "
                f"install the module or put its directory in PYTHONPATH)"
            ) from None
        raise BackendStartError(f"{what}: importing {module_name} failed: "
                                f"{type(e).__name__}: {e}") from e
    except Exception as e:  # Whatever the backend's module raises.
        raise BackendStartError(f"{what}: importing {module_name} failed: "
                                f"{type(e).__name__}: {e}") from e


def _resolve(target, what):
    module_name, colon, attr_path = target.partition(":")
    if not colon or not module_name or not attr_path:
        raise BackendSpecError(
            f"{what}: expected MODULE:CLASS (e.g. "
            f"pa10drake.driver.emulator:EmulatedPa10) or a registered name")
    obj = _import_module(module_name, what)
    for attr in attr_path.split("."):
        if not hasattr(obj, attr):
            raise BackendSpecError(
                f"{what}: module {module_name} has no attribute "
                f"{attr_path!r}")
        obj = getattr(obj, attr)
    return obj


def LoadBackendClass(spec: str) -> type:
    """The ``Pa10Backend`` subclass that ``spec`` (``MODULE:CLASS`` or a
    registered ``NAME``) names; raises BackendSpecError or
    BackendStartError."""
    if ":" in spec:
        what = f"backend {spec}"
        cls = _resolve(spec, what)
    else:
        registered = RegisteredBackends()
        if spec not in registered:
            names = ", ".join(registered) or "none"
            raise BackendSpecError(
                f"backend {spec!r}: no such registered backend (registered "
                f"under {ENTRY_POINT_GROUP}: {names}); name a class as "
                f"MODULE:CLASS")
        what = f"backend {spec} ({registered[spec]})"
        cls = _resolve(registered[spec], what)
    if not (inspect.isclass(cls) and issubclass(cls, Pa10Backend)):
        raise BackendSpecError(
            f"{what}: {cls!r} is not a subclass of "
            f"pa10drake.driver.backend.Pa10Backend")
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(cls.__abstractmethods__))
        raise BackendSpecError(
            f"{what}: {cls.__name__} does not implement {missing}")
    return cls


def ParseBackendOptions(pairs) -> dict:
    """{key: value} from ``KEY=VALUE`` strings (values stay strings); a
    pair without '=', a key that is not a Python identifier, or a key given
    twice raises BackendSpecError."""
    options = {}
    for pair in pairs or ():
        key, equals, value = pair.partition("=")
        if not equals or not key.isidentifier():
            raise BackendSpecError(
                f"--backend-option {pair!r}: expected KEY=VALUE with KEY a "
                f"keyword argument name")
        if key in options:
            raise BackendSpecError(f"--backend-option {key} given twice")
        options[key] = value
    return options


def MakeBackend(cls: type, options: dict, *, spec: str) -> Pa10Backend:
    """``cls(**options)``. Options its constructor does not take raise
    BackendSpecError (checked against its signature before it runs), as
    does a TypeError from the constructor (Python's word for a wrong call:
    an option it refuses); anything else it raises BackendStartError, with
    its words."""
    what = f"backend {spec}"
    try:
        signature = inspect.signature(cls)
    except (TypeError, ValueError):  # No signature to check: just call it.
        signature = None
    if signature is not None:
        try:
            signature.bind(**options)
        except TypeError as e:
            takes = ", ".join(
                name for name, p in signature.parameters.items()
                if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))
            raise BackendSpecError(
                f"{what}: {cls.__name__}({_call_text(options)}): {e} "
                f"(it takes: {takes or 'no options'})") from None
    try:
        return cls(**options)
    except TypeError as e:
        raise BackendSpecError(
            f"{what}: {cls.__name__}({_call_text(options)}) refused its "
            f"options: {e}") from e
    except Exception as e:  # Whatever the backend's constructor raises.
        raise BackendStartError(
            f"{what}: {cls.__name__}({_call_text(options)}) failed: "
            f"{type(e).__name__}: {e}") from e


def _call_text(options):
    return ", ".join(f"{k}={v!r}" for k, v in options.items())
