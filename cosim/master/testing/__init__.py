"""Test artefacts of the master: C test FMUs built on demand."""
