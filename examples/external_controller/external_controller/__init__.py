"""A controller node of one's own for the active_suspension testbed (template)."""
