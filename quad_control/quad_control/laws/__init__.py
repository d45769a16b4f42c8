"""Laws beyond the paper's two: cascaded PID, LQR, geometric SO(3), with parameter tables."""
