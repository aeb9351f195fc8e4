"""File formats and run directories; no physics here."""
