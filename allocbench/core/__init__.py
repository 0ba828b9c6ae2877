"""The core: the abstractions every other module builds on (Family, Problem, the run record, the shared measures)."""
