"""Native code at run time: the C toolchain, the library cache, ctypes loaders and backends."""

from nacgen.native.backends import CompiledStep, SymbolicStep, load_compiled, make_backend
from nacgen.native.library import compile_library
from nacgen.native.toolchain import STRICT_FLAGS, compile_c

__all__ = ["STRICT_FLAGS", "CompiledStep", "SymbolicStep", "compile_c", "compile_library",
           "load_compiled", "make_backend"]
