"""Where SUMO comes from: the PyPI wheels (``eclipse-sumo``, ``libsumo``, ``traci``), nothing else."""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path
from types import ModuleType

from chicken_traffic.errors import ChickenInputError


def sumo_home() -> Path:
    """The ``eclipse-sumo`` wheel's SUMO_HOME (binaries in ``bin/``, data in ``data/``)."""
    try:
        import sumo
    except ImportError:
        raise ChickenInputError("SUMO is not installed; install the [sumo] extra: pip install 'chicken-traffic[sumo]'") from None
    return Path(sumo.SUMO_HOME)


def binary(name: str) -> str:
    """Absolute path of the wheel's binary ``name`` (``netconvert``, ``sumo``, ``sumo-gui``...)."""
    path = sumo_home() / "bin" / name
    if not path.exists():
        raise ChickenInputError(f"SUMO binary {name!r} not found in {path.parent}")
    return str(path)


def environment() -> dict[str, str]:
    """The process environment with SUMO_HOME pointing at the wheel (quiets netconvert's warnings)."""
    return {**os.environ, "SUMO_HOME": str(sumo_home())}


def simulator(traci: bool = False) -> ModuleType:
    """libsumo (in-process, the fast default) or TraCI (a socket to a sumo process; sumo-gui needs it)."""
    os.environ.setdefault("SUMO_HOME", str(sumo_home()))
    # libsumo prints a pyarrow version warning on stdout at import; keep stdout for our table.
    with contextlib.redirect_stdout(io.StringIO()):
        if traci:
            import traci as module
        else:
            import libsumo as module
    return module


@contextlib.contextmanager
def native_stderr(sink: Path):
    """Send file descriptor 2 (where SUMO's C++ code prints its errors) to ``sink`` meanwhile."""
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    with sink.open("w") as handle:
        os.dup2(handle.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)


def version() -> str:
    """The SUMO version of the installed wheel."""
    from importlib.metadata import version as package_version

    return package_version("eclipse-sumo")
