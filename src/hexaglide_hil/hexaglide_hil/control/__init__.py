"""Real-time control: controller cycle, supervisor, trajectory, adapter node."""
