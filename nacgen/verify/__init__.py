"""Verification of the generated C: hardened builds, sanitizers, source checks, MISRA record."""
