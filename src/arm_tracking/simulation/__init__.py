"""Simulated hardware and sessions: arm motion, IMU and OptiTrack models, and devices that speak
the real protocols (Xbus over a pseudo-terminal, NatNet over loopback UDP)."""
