name: inertia_mismatch_lyapunov
description: Paper tracking task on a plant with +30 % inertia, Lyapunov law
vehicle: os4_inertia_plus30
controller_vehicle: os4
controller: lyapunov
duration: 63.0
trajectory: {preset: paper}
analysis: {kind: tracking, transient: 2.0}
