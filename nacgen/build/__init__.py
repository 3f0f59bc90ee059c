"""Build and load: compile generated C, wrap it with ctypes, and the symbolic twin."""

from nacgen.build.backends import CompiledStep, SymbolicStep, load_compiled, make_backend
from nacgen.build.compile import STRICT_FLAGS, compile_library

__all__ = ["STRICT_FLAGS", "CompiledStep", "SymbolicStep", "compile_library", "load_compiled",
           "make_backend"]
