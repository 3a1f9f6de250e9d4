"""Ahead-of-time compiled copies of the hot loops of short commands.

imekf's loops are Numba functions compiled on first use and cached on disk. A
process that loads them from that cache still pays for Numba's compiler: its
start-up (LLVM, the CPU target, and through Numba's linear algebra SciPy's
BLAS) and the loading of each function, about half a second, several times the
EKF's own time on a million-sample log. ``imekf estimate`` therefore runs the
paper's EKF and the CSV formatter from a *library* compiled ahead of time by
``numba.pycc``: an ordinary extension module built once from the same Numba
functions (the same source, the same compiler, the machine's own CPU), so its
results are bit for bit those of the just-in-time functions (held by
``tests/test_precompiled.py``).

- :func:`use` loads the library of a :class:`Library` if it was built for the
  present sources, Numba and CPU (the file name carries a hash of them), else
  builds it (a C compiler and linker are needed: ``cc`` on POSIX), then loads it.
  A build that fails is remembered for these sources (the reason is kept in a
  ``.failed`` file beside) and the just-in-time functions are used instead.
- :func:`fast` gives the compiled copy of a function when a loaded library has
  one, else the function itself: callers write ``fast(kernel.run_sequence)(...)``.

This module imports nothing of imekf and no Numba until a library is built or a
function is compiled, so that it can sit below every layer.

Numba imported when first needed
--------------------------------
Importing Numba takes about 0.2 s (LLVM, its typing tables). imekf's modules
therefore write :func:`njit` (this module's) where they would write ``numba.njit``: it
keeps the function as a :class:`Deferred` and makes the Numba dispatcher, for all of
them at once, when one is first called, compiled or asked for a dispatcher's
attribute (:func:`numba_ready`). A command that runs only the libraries' copies
(``imekf estimate`` of the paper's EKF) never imports Numba. Inside compiled code a
:class:`Deferred` is its dispatcher (Numba types it by ``_numba_type_``), and once
Numba is loaded the modules' names are given the dispatchers themselves. Code that
needs Numba at import (``prange``, ``@overload``) registers with :func:`on_numba`, or
imports Numba and calls :func:`numba_ready`.

One cache folder per version of the compiled code
-------------------------------------------------
Numba checks a cached function against its own source file only: a function whose
callee, or a constant it reads from another module, changed would be loaded stale.
imekf therefore keeps all its compiled code (Numba's cache and the libraries) in a
folder named by a hash of every source it can depend on (:func:`compiled_sources`:
each module that holds a Numba function and every imekf module those import, then
Numba's and llvmlite's versions, the Python and the CPU): any edit of any of them
gives a new, empty folder. :func:`numba_ready` points Numba there
(``NUMBA_CACHE_DIR``, for the whole process, before Numba is imported) and keeps the
:data:`KEEP_FOLDERS` most recently used folders, deleting older ones.

Settings (environment variables):

``IMEKF_CACHE_DIR``
    Where those folders are kept. Default: ``$NUMBA_CACHE_DIR`` when it is set, else
    ``$XDG_CACHE_HOME/imekf`` (``~/.cache/imekf``). imekf sets it for its own
    processes' children, so that they share the folders.
``IMEKF_PRECOMPILED``
    ``0`` turns the libraries off (every function just in time). They are off
    under ``NUMBA_DISABLE_JIT=1`` too.
``IMEKF_PRECOMPILED_DIR``
    The folder of the built libraries. Default: the version's cache folder
    (:func:`compiled_folder`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import platform
import re
import shutil
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

__all__ = ["Deferred", "Export", "Library", "build", "cache_base", "compiled_folder",
           "compiled_sources", "enabled", "failure_path", "fast", "folder", "library_path",
           "load", "njit", "numba_ready", "on_numba", "remove_stale", "use",
           "use_compiled_folder"]

SWITCH = "IMEKF_PRECOMPILED"
FOLDER = "IMEKF_PRECOMPILED_DIR"
CACHE = "IMEKF_CACHE_DIR"

KEEP_FOLDERS = 4
"""Cache folders kept (the present one and the most recently used others): a contributor
going back and forth between branches keeps theirs; each holds about 15 MB."""

_PACKAGE = Path(__file__).resolve().parent
_LOADED: dict[tuple[str, str], Callable] = {}
_LOCK = threading.Lock()


@dataclass(frozen=True)
class Export:
    """One function of a library.

    Parameters
    ----------
    function : numba dispatcher
        An ``@njit`` function (its Python function is what is compiled).
    signature : str
        Its Numba signature, e.g. ``"f8(f8[::1])"``: the only argument types the
        compiled copy takes (arrays C-contiguous as written).
    """

    function: object
    signature: str

    @property
    def key(self) -> tuple[str, str]:
        """(module, name) of the function."""
        python = getattr(self.function, "py_func", self.function)
        return python.__module__, python.__qualname__

    @property
    def symbol(self) -> str:
        """The function's name in the built module."""
        module, name = self.key
        return f"{module.replace('.', '_')}__{name}"


@dataclass(frozen=True)
class Library:
    """A set of functions compiled into one extension module.

    Parameters
    ----------
    name : str
        A short name (letters, digits, ``_``), part of the module's file name.
    exports : tuple of Export
    """

    name: str
    exports: tuple[Export, ...]

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or not self.exports:
            raise ValueError(f"Library: bad name {self.name!r} or no exports")


def enabled() -> bool:
    """Whether libraries are used (``IMEKF_PRECOMPILED`` not 0, JIT not disabled)."""
    return (os.environ.get(SWITCH, "1").strip() != "0"
            and os.environ.get("NUMBA_DISABLE_JIT", "0").strip() in ("", "0"))


def folder() -> Path:
    """Where the built libraries are kept (see the module's settings)."""
    given = os.environ.get(FOLDER)
    return Path(given) if given else compiled_folder()


def cache_base() -> Path:
    """The folder of the versions' cache folders (``IMEKF_CACHE_DIR``, see the module)."""
    given = os.environ.get(CACHE) or os.environ.get("NUMBA_CACHE_DIR")
    if given:
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "imekf"


SEED = _PACKAGE / "compiled"
"""The compiled code a wheel ships (``imekf/compiled/compiled-<digest>``, filled by
``python -m imekf.cli.warm_up`` when the wheel is built on this machine)."""


def compiled_folder() -> Path:
    """The cache folder of the present compiled code (:func:`compiled_sources`); when it
    does not exist yet and the package ships one for the same digest (:data:`SEED`), a
    copy of that."""
    present = cache_base() / f"compiled-{_sources_digest()}"
    _seed(present)
    return present


@functools.cache
def _seed(present: Path) -> None:
    """Copy the shipped folder of ``present``'s digest to ``present`` if there is one and
    ``present`` does not exist (atomically: a concurrent process sees all or none). A
    folder that cannot be written is left: the code then compiles as it would."""
    shipped = SEED / present.name
    if present.exists() or not shipped.is_dir() or shipped == present:
        return
    try:
        present.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=present.parent, prefix=".seed-") as scratch:
            copy = Path(scratch) / present.name
            shutil.copytree(shipped, copy)
            os.replace(copy, present)
    except OSError:  # written meanwhile by another process, or not writable
        pass


_COMPILED = re.compile(r"^\s*@(?:numba\.)?(?:njit|overload|vectorize|guvectorize)\b", re.M)
_IMPORT = re.compile(r"^[ \t]*(?:from[ \t]+(imekf(?:\.\w+)*)[ \t]+import[ \t]+"
                     r"(?:\(([^)]*)\)|([\w \t,]*))|import[ \t]+(imekf(?:\.\w+)*))", re.M)


def compiled_sources() -> list[Path]:
    """imekf's source files that compiled code can depend on: every module with a Numba
    function (a line ``@njit``, ``@numba.njit``, ``@overload``...) and every imekf module
    those import, directly or not, at their top or inside a function. Sorted."""
    files = {}
    for path in _PACKAGE.rglob("*.py"):
        parts = ("imekf", *path.relative_to(_PACKAGE).with_suffix("").parts)
        files[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    texts = {name: path.read_text(encoding="utf-8") for name, path in files.items()}

    def imported(text: str) -> set[str]:
        found = set()
        for source, bracketed, names, plain in _IMPORT.findall(text):
            module = source or plain
            found.add(module)
            found.update(f"{module}.{name.split()[0]}" for name in
                         (bracketed or names).split(",")
                         if name.strip() and f"{module}.{name.split()[0]}" in files)
        parts = {tuple(module.split(".")) for module in found}
        return {".".join(p[:i]) for p in parts for i in range(1, len(p) + 1)
                if ".".join(p[:i]) in files}

    todo = [name for name, text in texts.items() if _COMPILED.search(text)]
    seen = set(todo)
    while todo:
        for module in imported(texts[todo.pop()]) - seen:
            seen.add(module)
            todo.append(module)
    return sorted(files[name] for name in seen)


@functools.cache
def _sources_digest() -> str:
    """A hash of what the compiled code depends on: the :func:`compiled_sources`, Numba's
    and llvmlite's versions, the Python, the machine and its CPU's features (once per
    process)."""
    digest = hashlib.sha256()
    for path in compiled_sources():
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(path.read_bytes())
    for dependency in ("numba", "llvmlite"):
        spec = importlib.util.find_spec(dependency)
        version = Path(spec.origin).with_name("_version.py") if spec and spec.origin else None
        digest.update(version.read_bytes() if version and version.exists() else b"?")
    digest.update(f"{sys.version}|{platform.machine()}|{_cpu_features()}".encode())
    return digest.hexdigest()[:16]


class PackageCacheLocator:
    """Where Numba caches a function of imekf: in :func:`compiled_folder` (Numba's
    ``CACHE_DIR``), under the function's folder *inside the package* (``estimators``,
    ``simulation/drive``...), not under a hash of its absolute path as Numba's own
    locators do. The folder's name already changes with any source the code depends on
    (:func:`compiled_sources`), so a cache filled from one copy of the package (a build
    tree at install time, say) serves every other copy of the same sources; the stamp
    is the source file's content hash besides.

    :func:`numba_ready` puts it first in Numba's list of locators, in this process
    only (Numba's own serve code outside the package); it has the methods of Numba's
    ``_CacheLocator``.
    """

    def __init__(self, py_file: Path, lineno: int, cache_path: Path) -> None:
        self._py_file = str(py_file)  # Numba names it in its warnings
        self._lineno = lineno
        self._cache_path = cache_path

    @classmethod
    def from_function(cls, py_func, py_file: str):
        """The locator of ``py_func`` defined in ``py_file``; None outside the package
        or when no cache folder is set or writable (Numba then asks its own)."""
        from numba.core import config

        base = config.CACHE_DIR
        path = Path(py_file).resolve()
        if not base or not path.is_relative_to(_PACKAGE) or not path.is_file():
            return None
        inside = path.parent.relative_to(_PACKAGE).parts
        locator = cls(path, py_func.__code__.co_firstlineno,
                      Path(base).joinpath("imekf", *inside))
        try:
            locator.ensure_cache_path()
        except OSError:
            return None
        return locator

    def ensure_cache_path(self) -> None:
        """Make the function's cache folder; raises OSError when it cannot be written."""
        self._cache_path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=self._cache_path).close()

    def get_cache_path(self) -> str:
        return str(self._cache_path)

    def get_source_stamp(self) -> str:
        return _content_hash(Path(self._py_file))

    def get_disambiguator(self) -> str:
        return str(self._lineno)


@functools.cache
def _content_hash(path: Path) -> str:
    """The SHA-256 of a source file (once per process: the folder is per sources)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def use_compiled_folder() -> Path:
    """Point Numba's cache at :func:`compiled_folder` for this process and its children
    (``NUMBA_CACHE_DIR``; Numba's setting too when Numba is imported already), mark the
    folder used and delete all but the :data:`KEEP_FOLDERS` most recently used ones.
    Returns the folder."""
    base, present = cache_base(), compiled_folder()
    os.environ[CACHE] = str(base)
    os.environ["NUMBA_CACHE_DIR"] = str(present)
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = str(present)
    try:
        present.mkdir(parents=True, exist_ok=True)
        os.utime(present)
        others = sorted((p for p in base.glob("compiled-*") if p != present and p.is_dir()),
                        key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:  # a read-only home: Numba says it cannot cache, the code still runs
        return present
    for old in others[KEEP_FOLDERS - 1:]:
        shutil.rmtree(old, ignore_errors=True)
    return present


def _cpu_features() -> str:
    """The CPU's model and feature flags where the system tells them (Linux), else ''."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as info:
            lines = [line for line in info if line.startswith(("model name", "flags"))]
    except OSError:
        return platform.processor()
    return "".join(sorted(set(lines)))


def module_name(library: Library) -> str:
    """The extension module's name for the present sources (a new one after any change)."""
    return f"imekf_precompiled_{library.name}_{_sources_digest()}"


def library_path(library: Library) -> Path:
    """The built module's file in :func:`folder` (it may not exist)."""
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    return folder() / f"{module_name(library)}{suffix}"


def failure_path(library: Library) -> Path:
    """Where a failed build's reason is kept (delete it to try again)."""
    return library_path(library).with_suffix(".failed")


def load(library: Library) -> ModuleType | None:
    """Load the library built for the present sources, if there is one (never builds);
    its functions are then what :func:`fast` gives. None when not built or off."""
    if not enabled():
        return None
    path = library_path(library)
    if not path.exists():
        return None
    name = path.name.split(".")[0]
    with _LOCK:
        module = sys.modules.get(name)
        if module is None:
            spec = importlib.util.spec_from_file_location(name, path)
            if spec is None or spec.loader is None:
                return None
            module = importlib.util.module_from_spec(spec)
            try:
                spec.loader.exec_module(module)
            except ImportError:  # a damaged file: built again next time
                return None
            sys.modules[name] = module
        for export in library.exports:
            _LOADED[export.key] = getattr(module, export.symbol)
    return module


def build(library: Library) -> Path:
    """Compile the library into :func:`folder` (atomically: a concurrent build or run sees
    the whole file or none) and return its path.

    Raises
    ------
    Exception
        Whatever the compiler or the linker raises (no C compiler, say).
    """
    import warnings

    with warnings.catch_warnings():  # pycc is "pending deprecation" with no replacement yet
        warnings.simplefilter("ignore")
        from numba.pycc import CC

    target = library_path(library)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=".build-") as temporary:
        compiler = CC(target.name.split(".")[0])
        compiler.output_dir = temporary
        compiler.target_cpu = "host"  # as the JIT compiles: the same instructions, bits
        compiler.verbose = False
        for export in library.exports:
            python = getattr(export.function, "py_func", export.function)
            compiler.export(export.symbol, export.signature)(python)
        compiler.compile()
        built = Path(temporary) / target.name
        os.replace(built, target)
    remove_stale(library)
    return target


def remove_stale(library: Library) -> list[Path]:
    """Delete the builds (and remembered failures) of ``library`` for other sources from
    :func:`folder`; return what was deleted. A file that cannot be deleted (in use on
    Windows, say) is left."""
    keep = library_path(library)
    prefix = f"imekf_precompiled_{library.name}_"
    removed = []
    for path in keep.parent.glob(prefix + "*"):
        if path.name.split(".")[0] != keep.name.split(".")[0]:
            try:
                path.unlink()
            except OSError:
                continue
            removed.append(path)
    return removed


def use(library: Library, on_build: Callable[[], object] | None = None) -> str:
    """Load the library, building it first when needed and possible.

    Parameters
    ----------
    library : Library
    on_build : callable, optional
        Called once before a build starts (to tell the user it takes a while).

    Returns
    -------
    str
        ``"loaded"``, ``"built"`` (built now and loaded), ``"off"`` (switched off),
        or ``"failed: <reason>"`` (this build, or an earlier one for the same sources,
        failed: the just-in-time functions are used).
    """
    if not enabled():
        return "off"
    if load(library) is not None:
        return "loaded"
    failure = failure_path(library)
    if failure.exists():
        return f"failed: {failure.read_text(encoding='utf-8', errors='replace').strip()}"
    if on_build is not None:
        on_build()
    try:
        build(library)
    except Exception as exc:  # noqa: BLE001 -- any failure: the JIT functions instead
        reason = f"{type(exc).__name__}: {exc}".splitlines()[0][:500]
        try:
            failure.parent.mkdir(parents=True, exist_ok=True)
            failure.write_text(reason + "\n", encoding="utf-8")
        except OSError:
            pass
        return f"failed: {reason}"
    return "built" if load(library) is not None else "failed: the built module did not load"


def fast(function: Callable) -> Callable:
    """The compiled copy of ``function`` from a loaded library, else ``function``."""
    python = getattr(function, "py_func", function)
    return _LOADED.get((python.__module__, python.__qualname__), function)


def forget() -> None:
    """Use the just-in-time functions again (the loaded modules stay in memory); for tests."""
    with _LOCK:
        _LOADED.clear()


_DEFERRED: list[Deferred] = []
_ON_NUMBA: list[Callable[[], object]] = []
_NUMBA_LOCK = threading.RLock()
_numba_loaded = False


class Deferred:
    """A function of :func:`njit` whose Numba dispatcher is made when first needed.

    Calling it calls the dispatcher; any attribute it does not have itself
    (``signatures``, ``compile``, ``_numba_type_``...) is the dispatcher's; ``py_func``,
    ``__name__``, ``__qualname__`` and ``__module__`` are the Python function's and load
    nothing.
    """

    def __init__(self, function: Callable, options: dict) -> None:
        self._dispatcher = None
        self.py_func = function
        self.options = options
        functools.update_wrapper(self, function)

    @property
    def dispatcher(self):
        """The Numba dispatcher (Numba imported and every dispatcher made, the first time)."""
        if self._dispatcher is None:
            numba_ready()
        return self._dispatcher

    def __call__(self, *args, **kwargs):
        return self.dispatcher(*args, **kwargs)

    def __getattr__(self, name: str):
        if name.startswith("__") or name == "_dispatcher":
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __reduce__(self):  # by name, as a module's function (pickled for other processes)
        return _by_name, (self.__module__, self.__qualname__)

    def __repr__(self) -> str:
        return f"<imekf.precompiled.Deferred {self.__module__}.{self.__qualname__}>"


def _by_name(module: str, qualname: str):
    """The object ``qualname`` of ``module`` (how a :class:`Deferred` is unpickled)."""
    found = importlib.import_module(module)
    for part in qualname.split("."):
        found = getattr(found, part)
    return found


def njit(function: Callable | None = None, /, **options):
    """``numba.njit`` with the same options, Numba imported only when first needed.

    Used as ``@njit(cache=True)`` (or bare ``@njit``). Before Numba is loaded it returns
    a :class:`Deferred`; after, the dispatcher itself.
    """
    def decorate(python: Callable):
        with _NUMBA_LOCK:
            if not _numba_loaded:
                deferred = Deferred(python, options)
                _DEFERRED.append(deferred)
                return deferred
        import numba

        return numba.njit(**options)(python)

    return decorate if function is None else decorate(function)


def on_numba(callback: Callable[[], object]) -> None:
    """Run ``callback`` once Numba is loaded (now, if it is): for registrations with
    Numba (``numba.extending.overload``) that must come before anything compiles."""
    with _NUMBA_LOCK:
        if not _numba_loaded:
            _ON_NUMBA.append(callback)
            return
    callback()


class _CompileClock:
    """Seconds spent in Numba's compiler (compiling, or loading from its cache) in this
    process, from Numba's event API (``numba.core.event``, the ``numba:compile``
    event); the outermost compile of a nest is given to the observers."""

    def __init__(self) -> None:
        self.lock = threading.RLock()
        self.depth = 0
        self.started = 0.0
        self.total = 0.0
        self.observers: list = []

    def begin(self, data: dict) -> None:
        with self.lock:
            self.depth += 1
            if self.depth == 1:
                self.started = time.perf_counter()
                for observer in self.observers:
                    observer.begin(data)

    def end(self) -> None:
        with self.lock:
            self.depth -= 1
            if self.depth == 0:
                took = time.perf_counter() - self.started
                self.total += took
                for observer in self.observers:
                    observer.end(took)

    def seconds(self) -> float:
        with self.lock:
            return self.total + (time.perf_counter() - self.started if self.depth else 0.0)


_COMPILES = _CompileClock()


def compile_seconds() -> float:
    """Seconds this process has spent in Numba's compiler so far (compiling, or loading
    compiled code from the cache), a compile under way counted up to now; 0 before
    Numba is loaded. For leaving the compiler's time out of a run's measured time."""
    return _COMPILES.seconds()


def observe_compiles(observer) -> None:
    """Give ``observer`` every outermost compile: ``observer.begin(data)`` as it starts
    (``data``: the event's, with ``dispatcher`` and ``args``) and
    ``observer.end(seconds)`` as it ends, in the compiling thread."""
    with _COMPILES.lock:
        if observer not in _COMPILES.observers:
            _COMPILES.observers.append(observer)


def _listen_to_compiles() -> None:
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, event_) -> None:
            _COMPILES.begin(event_.data or {})

        def on_end(self, event_) -> None:
            _COMPILES.end()

    event.register("numba:compile", Listener())


def numba_ready() -> None:
    """Import Numba, make the dispatcher of every :class:`Deferred` so far, run the
    :func:`on_numba` callbacks and give imekf's modules the dispatchers in place of
    their :class:`Deferred` names. Once; safe from several threads."""
    global _numba_loaded
    with _NUMBA_LOCK:
        if _numba_loaded:
            return
        use_compiled_folder()
        import numba
        from numba.core import caching

        implementation = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # < 0.61
        locators = implementation._locator_classes  # shared by every kind of cache
        if PackageCacheLocator not in locators:
            locators.insert(0, PackageCacheLocator)
        _listen_to_compiles()
        for deferred in _DEFERRED:
            deferred._dispatcher = numba.njit(**deferred.options)(deferred.py_func)
        _numba_loaded = True
        for callback in _ON_NUMBA:
            callback()
        _ON_NUMBA.clear()
        for name, module in list(sys.modules.items()):
            if name.split(".")[0] != "imekf" or module is None:
                continue
            names = vars(module)
            for key, value in list(names.items()):
                if type(value) is Deferred and value._dispatcher is not None:
                    names[key] = value._dispatcher
