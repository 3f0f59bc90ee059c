"""Native code at run time: the C toolchain, the library cache, ctypes loaders and backends."""

from nacgen import lazy

#: The public names and their modules (imported on first use: the command line reads
#: one module of it without CasADi and the loaders).
_EXPORTS = {"CompiledStep": "backends", "SymbolicStep": "backends",
            "load_compiled": "backends", "make_backend": "backends",
            "compile_library": "library", "STRICT_FLAGS": "toolchain", "compile_c": "toolchain"}
__all__ = sorted(_EXPORTS)
__getattr__ = lazy.exports(__name__, _EXPORTS)
