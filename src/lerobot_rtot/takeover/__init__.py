"""Real-time operator takeover: trigger, pre-takeover context buffer, episode assembly, control loop."""
