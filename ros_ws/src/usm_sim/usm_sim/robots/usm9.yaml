# Default USM description, resembling the robot of the thesis (sections 2.1 and
# 5.1): 9 cylindrical links (0 = tail .. 8 = head), 8 revolute joints that
# alternate pitch (y) and yaw (z), 7 thrusters with +-40 N saturation.
# Lengths in m, angles in rad, positions in the frame of the named link
# (origin at the link's centre of mass, x towards the head).
radius: 0.085
link_lengths: [0.40, 0.30, 0.30, 0.30, 0.40, 0.30, 0.30, 0.30, 0.40]
base_link: 4                 # index of the centre link, where base_link sits
fluid_density: 1000.0        # kg/m^3; links are neutrally buoyant in it
hydrodynamics:               # drag of the water (usm_sim/strip_theory.py; docs/simulator.md)
  drag: strip                # strip: slender-body strip theory; ellipsoid: MuJoCo's per-geom model
  # At 0.5 m/s in water (nu = 1.0e-6 m^2/s): Re_D = 8.5e4 across, Re_L = 1.5e6 along.
  normal_drag: 1.1           # C_D,n: circular cylinder in cross flow, 1.2 for 1e4 < Re_D < 2e5,
                             # times 0.9 for L/D = 18 (White, Fluid Mechanics, Fig. 7.16, Table 7.2)
  skin_friction: 0.0043      # C_f: ITTC-1957 line 0.075 / (log10 Re_L - 2)^2 at Re_L = 1.5e6
  end_drag: 0.8              # C_D,end: flat-faced cylinder end-on, 0.85-0.87 for L/D = 2-4 with
                             # friction (White, Table 7.3); its pressure part
  stations: 4                # Gauss-Legendre stations per link
joints:                      # joint i connects link i-1 and link i
  - {axis: y, lower: -1.0472, upper: 1.0472, velocity: 1.5, effort: 100.0}
  - {axis: z, lower: -1.0472, upper: 1.0472, velocity: 1.5, effort: 100.0}
  - {axis: y, lower: -1.0472, upper: 1.0472, velocity: 1.5, effort: 100.0}
  - {axis: z, lower: -1.0472, upper: 1.0472, velocity: 1.5, effort: 100.0}
  - {axis: y, lower: -1.0472, upper: 1.0472, velocity: 1.5, effort: 100.0}
  - {axis: z, lower: -1.0472, upper: 1.0472, velocity: 1.5, effort: 100.0}
  - {axis: y, lower: -1.0472, upper: 1.0472, velocity: 1.5, effort: 100.0}
  - {axis: z, lower: -1.0472, upper: 1.0472, velocity: 1.5, effort: 100.0}
thrusters:                   # thrust acts along the thruster frame's x axis
  # two longitudinal thrusters in pods on the tail link: surge and yaw moment
  - {name: thruster_surge_left,  link: 0, position: [0.0,  0.11, 0.0], rpy: [0.0, 0.0, 0.0], max_thrust: 40.0}
  - {name: thruster_surge_right, link: 0, position: [0.0, -0.11, 0.0], rpy: [0.0, 0.0, 0.0], max_thrust: 40.0}
  # transverse tunnel thrusters through the links: sway, heave, yaw, pitch
  - {name: thruster_rear_sway,   link: 1, position: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 1.5707963267948966], max_thrust: 40.0}
  - {name: thruster_rear_heave,  link: 2, position: [0.0, 0.0, 0.0], rpy: [0.0, -1.5707963267948966, 0.0], max_thrust: 40.0}
  - {name: thruster_front_heave, link: 6, position: [0.0, 0.0, 0.0], rpy: [0.0, -1.5707963267948966, 0.0], max_thrust: 40.0}
  - {name: thruster_front_sway,  link: 7, position: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 1.5707963267948966], max_thrust: 40.0}
  # a lateral tunnel 5 cm above the centre line of the base link: roll moment
  - {name: thruster_roll,        link: 4, position: [0.0, 0.0, 0.05], rpy: [0.0, 0.0, 1.5707963267948966], max_thrust: 40.0}
caps:                        # collision-avoidance points (section 5.4)
  - {name: cap_head, link: 8, position: [0.20, 0.0, 0.0]}
  - {name: cap_base, link: 4, position: [0.0, 0.0, 0.0]}
  - {name: cap_tail, link: 0, position: [-0.20, 0.0, 0.0]}
