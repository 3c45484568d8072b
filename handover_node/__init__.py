"""handover_node."""
