"""Workflows: what a command does, between the thin CLI and the domain modules."""
