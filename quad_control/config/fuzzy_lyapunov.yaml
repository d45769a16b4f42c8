# Fuzzy-Lyapunov attitude controller of the seed paper ("Fuzzy-Lyapunov based controller for a
# quadropter", section 3.2, rules R1-R18, Table 1), as data for quad_control.fuzzy.
#
# Engine semantics (quad_control/fuzzy/engine.py): Mamdani, AND = min, implication = min,
# aggregation = max, centroid ("centre of gravity") defuzzification computed exactly over the
# output universe. Crisp inputs are clipped to their universe.
#
# Readings taken where the printed paper is wrong or silent (ERRATA_AND_PARAMETERS.md):
# - Eq. (11) Gaussian: exp(-(x - mu)^2 / (2 sigma^2)); the printed numerator lost the square.
# - Eq. (13) S-shaped function: 1 (not 0) for x >= b, the standard smf; Eq. (12) Z-shaped is
#   the standard zmf as printed.
# - Table 1, 'zero' sets of e and of U1/U2: printed sigma = 0, mu = 0.025 (resp. 0.005). sigma = 0
#   is degenerate and a zero set centred off zero breaks the odd symmetry of the rule base; the
#   sigma and mu columns are swapped: sigma = 0.025 (resp. 0.005), mu = 0. The U3 rows already
#   read sigma first (zero: sigma 0.025, mu 0; small sets: sigma 0.01, mu -/+0.03125), which
#   confirms the column order sigma, mu.
# - Table 1 lists gaussmf parameters as (sigma, mu) (MATLAB order); here they are named
#   (mean, sigma) as in scikit-fuzzy, so the order in the file does not matter.
# - e_dot has only 'negative' and 'positive', both trapezoids that are 0 at e_dot = 0: there no
#   rule fires. The engine then returns the middle of the output universe (0 here, MATLAB's
#   behaviour) and evaluate_detailed() reports fired=False. scikit-fuzzy gives no answer there.
#   Note the jump: for e_dot slightly positive the output tends to a clearly non-zero value.
# - Universes: the paper does not print them. Inputs e, e_dot use [-1, 1], the span of Table 1's
#   trapezoids (the engine clips inputs outside it to the bound); outputs use the span of the
#   Z/S sets: U1, U2 in [-0.1, 0.1] N (force difference, torque = l U), U3 in [-0.08, 0.08] N m.
# - Signs: V = (e^2 + e_dot^2)/2 and V' = e_dot (e + e''). Roll/pitch accelerate with +U1/+U2,
#   so R1 (e_dot > 0, e > 0) asks for U negative; yaw accelerates with -U3 (paper 3.2 c), so R13
#   asks for U3 positive (big). Both make V' <= 0 under the paper's partial model.
# - Rule symbols: e_2/e_4/e_6 of the paper are the roll/pitch/yaw tracking errors, all named `e`
#   here; U_1/U_2/U_3 are all named `u`. R7-R12 (pitch) repeat R1-R6 (roll) with the same sets
#   (paper section 4: "the membership functions and rules are the same for roll and pitch"), so
#   pitch is the YAML alias of roll.
version: 1
description: Seed paper section 3.2 / Table 1 fuzzy-Lyapunov attitude controller.

systems:
  roll: &roll_pitch
    description: R1-R6 (roll, U1); pitch reuses this definition for R7-R12 (U2).
    inputs:
      e: &error_input
        universe: [-1.0, 1.0]
        unit: rad
        sets:
          negative: {type: trapmf, a: -1.0, b: -1.0, c: -0.75, d: 0.0}
          zero: {type: gaussmf, mean: 0.0, sigma: 0.025}      # Table 1 erratum: sigma/mu swapped
          positive: {type: trapmf, a: 0.0, b: 0.75, c: 1.0, d: 1.0}
      e_dot: &rate_input
        universe: [-1.0, 1.0]
        unit: rad/s
        sets:
          negative: {type: trapmf, a: -1.0, b: -1.0, c: -0.75, d: 0.0}
          positive: {type: trapmf, a: 0.0, b: 0.75, c: 1.0, d: 1.0}
    output:
      name: u
      universe: [-0.1, 0.1]
      unit: N
      sets:
        negative: {type: zmf, a: -0.1, b: 0.0}
        zero: {type: gaussmf, mean: 0.0, sigma: 0.005}        # Table 1 erratum: sigma/mu swapped
        positive: {type: smf, a: 0.0, b: 0.1}                 # Eq. (13) erratum: 1 for x >= b
    rules:
      - if e_dot is positive and e is positive then u is negative   # R1 (R7)
      - if e_dot is positive and e is zero then u is negative       # R2 (R8)
      - if e_dot is positive and e is negative then u is zero       # R3 (R9)
      - if e_dot is negative and e is positive then u is zero       # R4 (R10)
      - if e_dot is negative and e is zero then u is positive       # R5 (R11)
      - if e_dot is negative and e is negative then u is positive   # R6 (R12)

  pitch: *roll_pitch

  yaw:
    description: R13-R18 (yaw, U3; yaw acceleration is proportional to -U3).
    inputs:
      e: *error_input
      e_dot: *rate_input
    output:
      name: u
      universe: [-0.08, 0.08]
      unit: N m
      sets:
        negative_big: {type: zmf, a: -0.08, b: -0.05}
        negative_small: {type: gaussmf, mean: -0.03125, sigma: 0.01}
        zero: {type: gaussmf, mean: 0.0, sigma: 0.025}
        positive_small: {type: gaussmf, mean: 0.03125, sigma: 0.01}
        positive_big: {type: smf, a: 0.05, b: 0.08}           # Eq. (13) erratum: 1 for x >= b
    rules:
      - if e_dot is positive and e is positive then u is positive_big     # R13
      - if e_dot is positive and e is zero then u is positive_small       # R14
      - if e_dot is positive and e is negative then u is zero             # R15
      - if e_dot is negative and e is positive then u is zero             # R16
      - if e_dot is negative and e is zero then u is negative_small       # R17
      - if e_dot is negative and e is negative then u is negative_big     # R18
