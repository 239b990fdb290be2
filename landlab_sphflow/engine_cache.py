"""Whether the numba engine will compile on its first use in this process, and the notice
that says so once (a cold start compiles for about half a minute with nothing to show)."""
import sys

_NOTICE_GIVEN = False

COLD_NOTICE = ("SPHRunout: compiling the numba engine (numba's cache holds no build for "
               "this machine; about a minute, once: later runs load it)")
UNKNOWN_NOTICE = ("SPHRunout: the numba engine may compile on its first use (about a minute, "
                  "once: later runs load it from numba's cache)")


def engine_state():
    """``"loaded"`` (compiled in this process), ``"cached"`` (numba's cache holds a build of
    the stepping loop for this CPU and this source), ``"cold"`` (it holds none) or
    ``"unknown"`` (numba's cache could not be inspected).

    ``"cached"`` is for the stepping loop in the signatures compiled before; a rheology
    run for the first time can still compile its own variant.
    """
    from .sph.integrator import advance

    if advance.signatures:
        return "loaded"
    try:
        from numba.core.registry import cpu_target

        index = advance._cache._cache_file._load_index()  # {} if the source changed
        magic = cpu_target.target_context.codegen().magic_tuple()
        return "cached" if any(key[1] == magic for key in index) else "cold"
    except Exception:  # noqa: BLE001 - numba's internals differ: say we do not know
        return "unknown"


def compile_notice():
    """The notice to show before the engine's first use, or None: given once per process,
    and only where the engine will (or may) compile."""
    global _NOTICE_GIVEN
    if _NOTICE_GIVEN:
        return None
    state = engine_state()
    if state in ("loaded", "cached"):
        return None
    _NOTICE_GIVEN = True
    return COLD_NOTICE if state == "cold" else UNKNOWN_NOTICE


def announce_compilation(stream=None):
    """Print :func:`compile_notice` (if any) to ``stream`` (default stderr)."""
    notice = compile_notice()
    if notice is not None:
        print(notice, file=sys.stderr if stream is None else stream, flush=True)
    return notice
