"""Software in the loop: the exported C as the drive's estimator.

:func:`build_c_filter` generates the C of :func:`~imekf.export.c_code.generate_c` for a
motor and an EKF configuration (exactly the files ``imekf export-c`` writes), compiles
``imekf_ekf.c`` with ``-DIMEKF_EKF_ACCELERATION=1`` (the step that raises the speed's
process noise for the commanded acceleration, as the kernel does in the loop) and the
glue ``imekf_sil.c`` into a host shared library with the system C compiler, and loads it
with ctypes: a :class:`~imekf.estimators.c_in_loop.CFilter`, which
:func:`~imekf.simulation.drive.simulate_drive` calls each period
(``c_estimator``, :func:`c_builder`).

The library is kept in ``<cache>/sil/<key>/`` (the cache of
:func:`imekf.precompiled.cache_base`), the key a digest of the sources, the flags and
the compiler's version: the same C is built once, and any change of it builds anew.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TextIO

from imekf.errors import ImekfError
from imekf.estimators.c_in_loop import C_IN_LOOP, CFilter
from imekf.estimators.ekf import EkfConfig
from imekf.export import c_code, toolchain
from imekf.motor.parameters import MotorParameters
from imekf.precompiled import cache_base

GLUE = "imekf_sil.c"
"""The glue file (package data, beside the templates): doubles in and out."""
LIBRARY = "libimekf_sil.so"
COMPILERS = (toolchain.HOST_CC, "cc")
"""The system C compilers tried, in order."""
SIL_FLAGS = (*toolchain.STRICT_FLAGS, "-DIMEKF_EKF_ACCELERATION=1")
"""The flags of the build: those the export is tested with, and the acceleration step."""
ANNOUNCE_AFTER = 1.0
"""A build still running after this long is said on the stream given, s."""

_LOADED: dict[Path, CFilter] = {}
_LOCK = threading.Lock()


def compiler() -> str:
    """The first system C compiler on PATH (:data:`COMPILERS`).

    Raises
    ------
    ToolMissing
        When there is none (``imekf`` exits 2 with its message).
    """
    for name in COMPILERS:
        if shutil.which(name):
            return name
    raise toolchain.ToolMissing(
        f"no C compiler found ({' or '.join(COMPILERS)} on PATH): the exported C runs in "
        "the loop only when built here; install gcc")


def _sources(motor: MotorParameters, config: EkfConfig, precision: str) -> dict[str, str]:
    files = c_code.generate_c(motor, config, precision)
    glue = (resources.files("imekf.export") / "templates" / GLUE).read_text(encoding="utf-8")
    return {c_code.HEADER: files[c_code.HEADER], c_code.SOURCE: files[c_code.SOURCE],
            GLUE: glue}


@functools.cache
def _version(cc: str) -> str:
    return toolchain.compiler_version(cc)


def _key(sources: dict[str, str], cc: str) -> str:
    digest = hashlib.sha256()
    for name, text in sorted(sources.items()):
        digest.update(name.encode() + b"\0" + text.encode() + b"\0")
    digest.update(" ".join((_version(cc), *SIL_FLAGS)).encode())
    return digest.hexdigest()[:20]


def _compile(sources: dict[str, str], cc: str, folder: Path) -> None:
    """Build the library into ``folder`` (atomically: a temporary folder renamed)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".build-", dir=folder.parent))
    try:
        for name, text in sources.items():
            (work / name).write_text(text, encoding="utf-8")
        toolchain.build_shared_library(work, work / LIBRARY, SIL_FLAGS, (work / GLUE,), cc)
        try:
            os.replace(work, folder)
        except OSError:  # another process built it meanwhile
            if not (folder / LIBRARY).exists():
                raise
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _load(path: Path, precision: str, motor: MotorParameters, config: EkfConfig) -> CFilter:
    lib = ctypes.CDLL(str(path))
    pointer, real = ctypes.c_void_p, ctypes.c_double
    lib.imekf_sil_state_bytes.argtypes = []
    lib.imekf_sil_state_bytes.restype = ctypes.c_int
    lib.imekf_sil_init.argtypes = [pointer, pointer]
    lib.imekf_sil_init.restype = None
    lib.imekf_sil_set_estimate.argtypes = [pointer, pointer, pointer]
    lib.imekf_sil_set_estimate.restype = None
    lib.imekf_sil_step.argtypes = [pointer, real, real, real, real, real, pointer]
    lib.imekf_sil_step.restype = ctypes.c_int
    state_bytes = int(lib.imekf_sil_state_bytes())
    if state_bytes != c_code.state_bytes(precision):
        raise ImekfError(f"{path}: its state has {state_bytes} bytes, the {precision} export "
                         f"{c_code.state_bytes(precision)}")
    return CFilter(precision=precision, library=path, state_bytes=state_bytes,
                   init=lib.imekf_sil_init, set_estimate=lib.imekf_sil_set_estimate,
                   step=lib.imekf_sil_step, motor=motor, config=config)


def build_c_filter(motor: MotorParameters, config: EkfConfig, precision: str = "float64",
                   stream: TextIO | None = None) -> CFilter:
    """The exported C of ``motor`` and ``config``, built (once per content) and loaded.

    Parameters
    ----------
    motor : MotorParameters
        The filter's model of the motor.
    config : EkfConfig
        Its settings (Q, R, P0, x0, filter model, sample period in s, the speed-noise
        rule); an unset sample period is the default one, as in ``imekf export-c``.
    precision : str
        ``"float64"`` or ``"float32"``.
    stream : file, optional
        Where a build that lasts over :data:`ANNOUNCE_AFTER` is said (nothing if None).

    Returns
    -------
    CFilter

    Raises
    ------
    ToolMissing
        No C compiler (:func:`compiler`).
    """
    c_code.check_precision(precision)
    cc = compiler()
    sources = _sources(motor, config, precision)
    folder = cache_base() / "sil" / _key(sources, cc)
    path = folder / LIBRARY
    with _LOCK:
        if path in _LOADED:
            return _LOADED[path]
        if not path.exists():
            _announced_build(lambda: _compile(sources, cc, folder), precision, cc, stream)
        loaded = _load(path, precision, motor, config.with_changes(
            sample_period=config.resolved_sample_period))
        _LOADED[path] = loaded
        return loaded


def _announced_build(build, precision: str, cc: str, stream: TextIO | None) -> None:
    said = threading.Event()

    def say() -> None:
        said.set()
        stream.write(f"note: compiling the exported C ({precision}, {cc} -O2) for the "
                     "loop, about 1 s; once for this motor and configuration (kept in "
                     f"{cache_base() / 'sil'})\n")
        stream.flush()

    timer = threading.Timer(ANNOUNCE_AFTER, say) if stream is not None else None
    start = time.perf_counter()
    if timer is not None:
        timer.daemon = True
        timer.start()
    try:
        build()
    finally:
        if timer is not None:
            timer.cancel()
    if said.is_set():
        stream.write(f"note: compiled in {time.perf_counter() - start:.1f} s\n")
        stream.flush()


@dataclass(frozen=True)
class CBuilder:
    """``c_estimator`` of :func:`~imekf.simulation.drive.simulate_drive`: builds the C of
    the run's model motor and EKF configuration in one precision
    (:func:`build_c_filter`).

    Attributes
    ----------
    precision : str
        ``"float64"`` or ``"float32"``.
    announce : bool
        Say a build over :data:`ANNOUNCE_AFTER` s on stderr.
    """

    precision: str = "float64"
    announce: bool = False

    def __call__(self, motor: MotorParameters, config: EkfConfig) -> CFilter:
        return build_c_filter(motor, config, self.precision,
                              sys.stderr if self.announce else None)


def c_builder(name: str, announce: bool = False) -> CBuilder:
    """The :class:`CBuilder` of an estimator name of
    :data:`~imekf.estimators.c_in_loop.C_IN_LOOP` (``ekf-c``, ``ekf-c32``)."""
    return CBuilder(C_IN_LOOP[name], announce)
