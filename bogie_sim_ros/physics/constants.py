"""Physical constants and grid defaults shared by the numeric core (one place each).

SI units. Values that a scenario may change are parameters (see ``params.py``); these are the
fixed material and grid choices the core is built on.
"""

#: Standard gravity, m/s^2 (the paper's figures use 9.81: 0.3 * 11 200 kg * 9.81 / 2 = 16.48 kN).
GRAVITY = 9.81

#: Young's modulus of wheel and rail steel, Pa (Kalker 1990 and the CONTACT benchmarks: 210 GPa).
YOUNG_MODULUS = 2.1e11

#: Poisson's ratio of steel.
POISSON = 0.3

#: Shear modulus of steel, Pa: G = E / (2 (1 + nu)).
SHEAR_MODULUS = YOUNG_MODULUS / (2.0 * (1.0 + POISSON))

#: Contact table grid: lateral displacement half range (m) and node count, yaw half range (rad)
#: and node count. +-80 mrad of yaw because a sliding wheelset yaws freely; 0.1 mm and 2.5 mrad
#: cells (why 2.5 mrad: ``contact_geometry.DEFAULT_N_YAW``).
TABLE_Y_MAX = 0.015
TABLE_N_Y = 301
TABLE_YAW_MAX = 0.080
TABLE_N_YAW = 65

#: Largest brake shoe force a command may ask for, N (Simulation.set_brake_shoe_force and the
#: node's ``wheelset_<i>/brake_shoe_force``). No parameter carries a shoe force, so the schema
#: has no entry to take it from: the shoe force that gives the brake torque limit at the lowest
#: shoe friction and the largest wheel radius would be far above any brake; 1 MN bounds a brake
#: cylinder's output.
MAX_BRAKE_SHOE_FORCE = 1e6
