"""The analysis: every table of a report computed from the run records (metrics, anytime profiles, tests)."""
