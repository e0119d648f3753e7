"""The fatigue-adaptive game (pure): rules, both versions, overshoot, the progress watch, simulated players,
campaigns."""
