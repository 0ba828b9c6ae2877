"""Checks that trust no solver: dual certificates, the families' evidence, and the audit of stored runs."""
