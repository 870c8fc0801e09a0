"""Planning: the step loop (tracking) and the actuator selection over a vessel tree."""
