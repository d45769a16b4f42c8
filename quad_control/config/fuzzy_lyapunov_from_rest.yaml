# Fuzzy-Lyapunov attitude controller that also moves from rest. OURS, NOT THE PAPER'S: the
# paper's rule base is quad_control/config/fuzzy_lyapunov.yaml (the default; it reproduces the
# paper). Which file to use for what: docs/CONTROLLERS.md, "Fuzzy rule bases: the paper's and
# ours from rest".
#
# Why: with the paper's rules no rule fires at e_dot = 0, so U(e, 0) = 0 and every (e, 0) is an
# equilibrium of the partial model e'' = c U: a vehicle at rest never turns toward a new
# setpoint (erratum 6 in docs/PHYSICS.md).
#
# Design, on the paper's partial model (c = l/Ixx = 30.67 roll and pitch, -1/Izz = -76.92 yaw on
# the OS4) and the paper's V = (e^2 + e_dot^2)/2, dV/dt = e_dot (e + c U):
# - At rest or moving toward the setpoint (e e_dot <= 0), dV/dt <= 0 allows any push toward
#   it with |c U| <= |e|. P1-P4 push with c U = -0.5 e exactly (half the stiffness V tolerates,
#   so the inertia may halve): U = -U0 e, U0 = 0.5/|c| = 0.0163 N (roll, pitch), 0.0065 N m (yaw).
# - Moving away from it (e e_dot > 0), dV/dt <= 0 needs |c U| >= |e| against the motion. B1-B4
#   brake with U = -Ub min(|e| / 0.02, 1) sign(e), Ub = 0.05 N (about the paper's braking,
#   the centroid of its clipped Z/S sets) and 0.065 N m: a stiff spring within 0.02 rad (no
#   bang-bang chatter at the setpoint, unlike the paper's rules), the paper's strength beyond.
# - The gates `negative_or_zero` / `positive_or_zero` on e_dot are exact steps (vertical edges,
#   membership 1 at e_dot = 0 itself): at rest both act, so U(e, 0) != 0 for every e != 0, and
#   for e_dot != 0 exactly one side's rules fire. `near_*`/`far_*` and `close_*`/`beyond_*` are
#   complementary pairs (memberships sum to 1), and every output set is a rectangle of the same
#   width, so the exact centroid is exactly the linear interpolation written above.
# - None of the paper's sets or rules is used; the universes are the paper's.
# Result (certify, 120 cells): dV/dt <= 0 at every evaluated point inside and outside the
# universes; U(e, 0) != 0 for e != 0, so by LaSalle only the origin is invariant
# (asymptotically stable on the partial model); dV/dt <= 0 for c in [20, 61.35] roll and pitch
# (inertia 0.5 to 1.53 times the OS4's) and [-153.8, -15.38] yaw (0.5 to 5 times).
# Full plant (OS4, 500 Hz, in-process): 20 deg roll step from rest in the 2 % band from 4.36 s
# (overshoot 12.9 %); paper's tracking task RMS error roll/pitch/yaw 0.087/0.081/0.049 deg
# (paper's rule base 0.396/0.491/0.0003) with far less torque chatter. docs/CONTROLLERS.md.
#
# Engine semantics: those of fuzzy_lyapunov.yaml (Mamdani, min/max, exact centroid, clipping).
version: 1
description: Ours (not the paper's) - exact push toward the setpoint when moving toward it or at rest, braking when moving away.

systems:
  roll: &roll_pitch
    description: P1-P4 push (c U = -0.5 e toward the setpoint), B1-B4 brake (away from it).
    inputs:
      e: &error_input
        universe: [-1.0, 1.0]
        unit: rad
        sets:
          near_negative: {type: trimf, a: -1.0, b: 0.0, c: 0.0}          # 1 + e on [-1, 0]
          far_negative: {type: trimf, a: -1.0, b: -1.0, c: 0.0}          # -e on [-1, 0]
          near_positive: {type: trimf, a: 0.0, b: 0.0, c: 1.0}           # 1 - e on [0, 1]
          far_positive: {type: trimf, a: 0.0, b: 1.0, c: 1.0}            # e on [0, 1]
          close_negative: {type: trimf, a: -0.02, b: 0.0, c: 0.0}        # 1 + e/0.02 on [-0.02, 0]
          beyond_negative: {type: trapmf, a: -1.0, b: -1.0, c: -0.02, d: 0.0}
          close_positive: {type: trimf, a: 0.0, b: 0.0, c: 0.02}         # 1 - e/0.02 on [0, 0.02]
          beyond_positive: {type: trapmf, a: 0.0, b: 0.02, c: 1.0, d: 1.0}
      e_dot: &rate_input
        universe: [-1.0, 1.0]
        unit: rad/s
        sets:
          negative_or_zero: {type: trapmf, a: -1.0, b: -1.0, c: 0.0, d: 0.0}   # 1 for e_dot <= 0
          positive_or_zero: {type: trapmf, a: 0.0, b: 0.0, c: 1.0, d: 1.0}     # 1 for e_dot >= 0
    output:
      name: u
      universe: [-0.1, 0.1]
      unit: N
      sets:                          # rectangles of one width (0.008 N), not overlapping
        hold: {type: trapmf, a: -0.004, b: -0.004, c: 0.004, d: 0.004}
        push_negative: {type: trapmf, a: -0.0203, b: -0.0203, c: -0.0123, d: -0.0123}
        push_positive: {type: trapmf, a: 0.0123, b: 0.0123, c: 0.0203, d: 0.0203}
        brake_negative: {type: trapmf, a: -0.054, b: -0.054, c: -0.046, d: -0.046}
        brake_positive: {type: trapmf, a: 0.046, b: 0.046, c: 0.054, d: 0.054}
    rules:
      - if e_dot is negative_or_zero and e is near_positive then u is hold              # P1
      - if e_dot is negative_or_zero and e is far_positive then u is push_negative      # P2
      - if e_dot is positive_or_zero and e is near_negative then u is hold              # P3
      - if e_dot is positive_or_zero and e is far_negative then u is push_positive      # P4
      - if e_dot is positive_or_zero and e is close_positive then u is hold             # B1
      - if e_dot is positive_or_zero and e is beyond_positive then u is brake_negative  # B2
      - if e_dot is negative_or_zero and e is close_negative then u is hold             # B3
      - if e_dot is negative_or_zero and e is beyond_negative then u is brake_positive  # B4

  pitch: *roll_pitch

  yaw:
    description: As roll with yaw's signs (yaw acceleration is -U3/Izz); U0 0.0065, brake 0.065 N m.
    inputs:
      e: *error_input
      e_dot: *rate_input
    output:
      name: u
      universe: [-0.08, 0.08]
      unit: N m
      sets:                          # rectangles of one width (0.004 N m), not overlapping
        hold: {type: trapmf, a: -0.002, b: -0.002, c: 0.002, d: 0.002}
        push_negative: {type: trapmf, a: -0.0085, b: -0.0085, c: -0.0045, d: -0.0045}
        push_positive: {type: trapmf, a: 0.0045, b: 0.0045, c: 0.0085, d: 0.0085}
        brake_negative: {type: trapmf, a: -0.067, b: -0.067, c: -0.063, d: -0.063}
        brake_positive: {type: trapmf, a: 0.063, b: 0.063, c: 0.067, d: 0.067}
    rules:
      - if e_dot is negative_or_zero and e is near_positive then u is hold              # P1
      - if e_dot is negative_or_zero and e is far_positive then u is push_positive      # P2
      - if e_dot is positive_or_zero and e is near_negative then u is hold              # P3
      - if e_dot is positive_or_zero and e is far_negative then u is push_negative      # P4
      - if e_dot is positive_or_zero and e is close_positive then u is hold             # B1
      - if e_dot is positive_or_zero and e is beyond_positive then u is brake_positive  # B2
      - if e_dot is negative_or_zero and e is close_negative then u is hold             # B3
      - if e_dot is negative_or_zero and e is beyond_negative then u is brake_negative  # B4
