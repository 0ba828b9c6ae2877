"""Instances: instance files read and validated, OR-Library converted, seeded ones generated, cost matrices built."""
