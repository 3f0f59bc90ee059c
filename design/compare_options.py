"""Moved to design/studies/compare_options.py: this old path warns and runs it (removed in
nacgen 0.3)."""
import runpy
from pathlib import Path

runpy.run_path(str(Path(__file__).parent / "studies" / "moved.py"), {"OLD_PATH": __file__},
               "__main__")
