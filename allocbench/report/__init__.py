"""The report: its sections rendered from the analysis' tables, its figures, and the output folder written."""
