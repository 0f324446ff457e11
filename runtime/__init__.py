"""Nutri-ATLAS runtime: everything the agent needs at serving time. Never imports Dagster."""
