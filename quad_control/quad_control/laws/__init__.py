"""The attitude laws: the paper's Lyapunov and fuzzy-Lyapunov laws, PID, LQR, geometric SO(3)."""
