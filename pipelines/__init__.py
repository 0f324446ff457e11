"""Orchestration: the project's single Dagster ``Definitions``."""
