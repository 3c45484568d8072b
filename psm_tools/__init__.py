"""psm_tools."""
