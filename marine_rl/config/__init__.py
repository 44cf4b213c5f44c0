"""Configs in one place, importable without torch: schemas, the registries, run validation."""
