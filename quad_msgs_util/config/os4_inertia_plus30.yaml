# OS4 with every inertia 30 % above nominal: the plant of the limited-knowledge scenario
# (the controllers keep the nominal os4.yaml).
# Every value carries its source. "[B05]" = Bouabdallah & Siegwart, "Backstepping and
# sliding-mode techniques applied to an indoor micro quadrotor", ICRA 2005, as widely
# reproduced (primary PDF not checked by us). "[BB]" = Becker & Bouabdallah OS4 simulator
# blade data. "[ours]" = an assumption of this project, stated in docs/PHYSICS.md.
name: os4_inertia_plus30
mass: 0.65                 # kg [B05]
arm_length: 0.23           # m, rotor axis to centre of mass [B05]
gravity: 9.81              # m/s^2 [ours: standard value]
inertia:
  xx: 9.75e-3              # kg m^2, 1.3 x [B05]
  yy: 9.75e-3              # kg m^2, 1.3 x [B05]
  zz: 1.69e-2              # kg m^2, 1.3 x [B05]
rotor_inertia: 6.0e-5      # kg m^2, Jr of the gyroscopic and reaction terms [B05]
# Which thrust/drag model the plant and the controller use:
#   bemt      - coefficients from the blade geometry below by blade element momentum theory
#               (seed Eq. 3, hover inflow from momentum theory; in free flight the inflow
#               follows the vehicle's velocity)
#   tabulated - the constant b and d below
thrust_model: bemt
tabulated:
  thrust_coefficient: 3.13e-5   # b, N s^2 [B05]
  drag_coefficient: 7.5e-7      # d, N m s^2 [B05]
rotor:
  blades: 2                # [BB]
  radius: 0.15             # m [BB]
  chord: 0.0394            # m [BB]
  pitch_root: 0.2618       # rad, theta_0 [BB]
  twist: 0.045             # rad, theta_tw [BB]
  lift_slope: 5.7          # 1/rad, a [BB]
  profile_drag: 0.052      # C_D [BB]
  air_density: 1.293       # kg/m^3 [BB]
motor:
  torque_constant: 5.2e-3      # N m/A, k_t [B05, less certain]
  back_emf_constant: 5.2e-3    # V s/rad, k_omega = k_t for an ideal DC motor in SI units
  resistance: 0.6              # ohm, R_mot [B05, less certain]
  inertia: 4.0e-7              # kg m^2, J_m [B05, less certain]
  propeller_inertia: 6.0e-5    # kg m^2, J_p [B05, less certain]
  gear_ratio: 4.0              # r, motor speed / propeller speed [B05, less certain]
  gearbox_efficiency: 0.9      # eta [B05, less certain]
  voltage_min: 0.0             # V [ours: no reverse drive]
  voltage_max: 11.1            # V [ours: 3-cell LiPo nominal]
