"""phase_state_machine."""
