"""Quadrotor attitude control: Lyapunov, fuzzy and fuzzy-Lyapunov laws and mixer."""
