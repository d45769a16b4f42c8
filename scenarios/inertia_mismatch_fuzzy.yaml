# The paper's limited-knowledge claim: the plant's inertias are 30 % above what the
# controller assumes (the controller keeps the nominal os4).
name: inertia_mismatch_fuzzy
description: Paper tracking task on a plant with +30 % inertia, fuzzy-Lyapunov law
vehicle: os4_inertia_plus30
controller_vehicle: os4
controller: fuzzy
duration: 63.0
trajectory: {preset: paper}
analysis: {kind: tracking, transient: 2.0}
