"""Code generation of the controller step and its design record."""

from nacgen.codegen.generate import check, file_names, render, write

__all__ = ["check", "file_names", "render", "write"]
