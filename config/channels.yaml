# Channel catalog: every channel of the coach (thesis Appendix A + strain gauges), docs/architecture.md §2.
# The one place channels are listed; everything else reads coach_rig_ros.channels.
# Vehicle axes: x rearwards, y rightwards, z upwards; origin on the ground below the front-axle
# centre. location [m] is the nominal sensor position (snapped to the nearest body node).
# sign: +1 means a positive value along +direction (accelerations, forces) or, for damper
# strokes, rebound (extension) is positive. Accelerations are the dynamic part (gravity-free):
# a reading at rest is 0 g. Spindle forces are in wheel-fixed axes (force transducer).
# recorded: false for channels the proving-ground measurement lacks (ACBNHZ, ACBOHX, ACBOHY, ACBOHZ).
schema_version: 1
channels:
  - {name: ACFNHX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [0.3, 1.2, 0.8], recorded: true,
     description: "Longitudinal acc. at front axle, lower, right side"}
  - {name: ACFNHY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [0.3, 1.2, 0.8], recorded: true,
     description: "Lateral acc. at front axle, lower, right side"}
  - {name: ACFNHZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [0.3, 1.2, 0.8], recorded: true,
     description: "Vertical acc. at front axle, lower, right side"}
  - {name: ACFNVX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [0.3, -1.2, 0.8], recorded: true,
     description: "Longitudinal acc. at front axle, lower, left side"}
  - {name: ACFNVY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [0.3, -1.2, 0.8], recorded: true,
     description: "Lateral acc. at front axle, lower, left side"}
  - {name: ACFNVZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [0.3, -1.2, 0.8], recorded: true,
     description: "Vertical acc. at front axle, lower, left side"}
  - {name: ACFOHX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [0.3, 1.2, 3.3], recorded: true,
     description: "Longitudinal acc. at front axle, upper, right side"}
  - {name: ACFOHY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [0.3, 1.2, 3.3], recorded: true,
     description: "Lateral acc. at front axle, upper, right side"}
  - {name: ACFOHZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [0.3, 1.2, 3.3], recorded: true,
     description: "Vertical acc. at front axle, upper, right side"}
  - {name: ACFOVX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [0.3, -1.2, 3.3], recorded: true,
     description: "Longitudinal acc. at front axle, upper, left side"}
  - {name: ACFOVY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [0.3, -1.2, 3.3], recorded: true,
     description: "Lateral acc. at front axle, upper, left side"}
  - {name: ACFOVZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [0.3, -1.2, 3.3], recorded: true,
     description: "Vertical acc. at front axle, upper, left side"}
  - {name: ACDNHX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [6.1, 1.2, 0.8], recorded: true,
     description: "Longitudinal acc. at drive axle, lower, right side"}
  - {name: ACDNHY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [6.1, 1.2, 0.8], recorded: true,
     description: "Lateral acc. at drive axle, lower, right side"}
  - {name: ACDNHZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [6.1, 1.2, 0.8], recorded: true,
     description: "Vertical acc. at drive axle, lower, right side"}
  - {name: ACDNVX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [6.1, -1.2, 0.8], recorded: true,
     description: "Longitudinal acc. at drive axle, lower, left side"}
  - {name: ACDNVY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [6.1, -1.2, 0.8], recorded: true,
     description: "Lateral acc. at drive axle, lower, left side"}
  - {name: ACDNVZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [6.1, -1.2, 0.8], recorded: true,
     description: "Vertical acc. at drive axle, lower, left side"}
  - {name: ACDOHX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [6.1, 1.2, 3.3], recorded: true,
     description: "Longitudinal acc. at drive axle, upper, right side"}
  - {name: ACDOHY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [6.1, 1.2, 3.3], recorded: true,
     description: "Lateral acc. at drive axle, upper, right side"}
  - {name: ACDOHZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [6.1, 1.2, 3.3], recorded: true,
     description: "Vertical acc. at drive axle, upper, right side"}
  - {name: ACDOVX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [6.1, -1.2, 3.3], recorded: true,
     description: "Longitudinal acc. at drive axle, upper, left side"}
  - {name: ACDOVY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [6.1, -1.2, 3.3], recorded: true,
     description: "Lateral acc. at drive axle, upper, left side"}
  - {name: ACDOVZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [6.1, -1.2, 3.3], recorded: true,
     description: "Vertical acc. at drive axle, upper, left side"}
  - {name: ACBNHX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [8.9, 1.2, 0.8], recorded: true,
     description: "Longitudinal acc. at back section, lower, right side"}
  - {name: ACBNHY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [8.9, 1.2, 0.8], recorded: true,
     description: "Lateral acc. at back section, lower, right side"}
  - {name: ACBNHZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [8.9, 1.2, 0.8], recorded: false,
     description: "Vertical acc. at back section, lower, right side"}
  - {name: ACBNVX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [8.9, -1.2, 0.8], recorded: true,
     description: "Longitudinal acc. at back section, lower, left side"}
  - {name: ACBNVY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [8.9, -1.2, 0.8], recorded: true,
     description: "Lateral acc. at back section, lower, left side"}
  - {name: ACBNVZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [8.9, -1.2, 0.8], recorded: true,
     description: "Vertical acc. at back section, lower, left side"}
  - {name: ACBOHX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [8.9, 1.2, 3.3], recorded: false,
     description: "Longitudinal acc. at back section, upper, right side"}
  - {name: ACBOHY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [8.9, 1.2, 3.3], recorded: false,
     description: "Lateral acc. at back section, upper, right side"}
  - {name: ACBOHZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [8.9, 1.2, 3.3], recorded: false,
     description: "Vertical acc. at back section, upper, right side"}
  - {name: ACBOVX, quantity: acceleration, unit: g, direction: x, sign: 1,
     location: [8.9, -1.2, 3.3], recorded: true,
     description: "Longitudinal acc. at back section, upper, left side"}
  - {name: ACBOVY, quantity: acceleration, unit: g, direction: y, sign: 1,
     location: [8.9, -1.2, 3.3], recorded: true,
     description: "Lateral acc. at back section, upper, left side"}
  - {name: ACBOVZ, quantity: acceleration, unit: g, direction: z, sign: 1,
     location: [8.9, -1.2, 3.3], recorded: true,
     description: "Vertical acc. at back section, upper, left side"}
  - {name: DDAHBZ, quantity: stroke, unit: mm, direction: z, sign: 1, element: RA_R_damper_rear,
     location: [6.35, 0.95, 1.05], recorded: true, description: "Damper stroke (+ rebound), drive axle, rear, right side"}
  - {name: DDAVBZ, quantity: stroke, unit: mm, direction: z, sign: 1, element: RA_L_damper_rear,
     location: [6.35, -0.95, 1.05], recorded: true, description: "Damper stroke (+ rebound), drive axle, rear, left side"}
  - {name: DDAHFZ, quantity: stroke, unit: mm, direction: z, sign: 1, element: RA_R_damper_front,
     location: [5.85, 0.95, 1.05], recorded: true, description: "Damper stroke (+ rebound), drive axle, front, right side"}
  - {name: DDAVFZ, quantity: stroke, unit: mm, direction: z, sign: 1, element: RA_L_damper_front,
     location: [5.85, -0.95, 1.05], recorded: true, description: "Damper stroke (+ rebound), drive axle, front, left side"}
  - {name: DFAHZ, quantity: stroke, unit: mm, direction: z, sign: 1, element: FS_R_damper,
     location: [0.15, 0.7, 1.0], recorded: true, description: "Damper stroke (+ rebound), front axle, right side"}
  - {name: DFAVZ, quantity: stroke, unit: mm, direction: z, sign: 1, element: FS_L_damper,
     location: [0.15, -0.7, 1.0], recorded: true, description: "Damper stroke (+ rebound), front axle, left side"}
  - {name: FFAVX, quantity: force, unit: N, direction: x, sign: 1, frame: wheel,
     wheel: FL, location: [0.0, -1.025, 0.5], recorded: true,
     description: "Longitudinal force, front axle, left wheel (wheel-fixed, rearwards)"}
  - {name: FFAVY, quantity: force, unit: N, direction: y, sign: 1, frame: wheel,
     wheel: FL, location: [0.0, -1.025, 0.5], recorded: true,
     description: "Lateral force, front axle, left wheel (wheel-fixed, rightwards)"}
  - {name: FFAVZ, quantity: force, unit: N, direction: z, sign: 1, frame: wheel,
     wheel: FL, location: [0.0, -1.025, 0.5], recorded: true,
     description: "Vertical force, front axle, left wheel (wheel-fixed, upwards)"}
  - {name: FFAHX, quantity: force, unit: N, direction: x, sign: 1, frame: wheel,
     wheel: FR, location: [0.0, 1.025, 0.5], recorded: true,
     description: "Longitudinal force, front axle, right wheel (wheel-fixed, rearwards)"}
  - {name: FFAHY, quantity: force, unit: N, direction: y, sign: 1, frame: wheel,
     wheel: FR, location: [0.0, 1.025, 0.5], recorded: true,
     description: "Lateral force, front axle, right wheel (wheel-fixed, rightwards)"}
  - {name: FFAHZ, quantity: force, unit: N, direction: z, sign: 1, frame: wheel,
     wheel: FR, location: [0.0, 1.025, 0.5], recorded: true,
     description: "Vertical force, front axle, right wheel (wheel-fixed, upwards)"}
  - {name: FDAVX, quantity: force, unit: N, direction: x, sign: 1, frame: wheel,
     wheel: RL, location: [6.1, -1.025, 0.5], recorded: true,
     description: "Longitudinal force, drive axle, left wheel (wheel-fixed, rearwards)"}
  - {name: FDAVY, quantity: force, unit: N, direction: y, sign: 1, frame: wheel,
     wheel: RL, location: [6.1, -1.025, 0.5], recorded: true,
     description: "Lateral force, drive axle, left wheel (wheel-fixed, rightwards)"}
  - {name: FDAVZ, quantity: force, unit: N, direction: z, sign: 1, frame: wheel,
     wheel: RL, location: [6.1, -1.025, 0.5], recorded: true,
     description: "Vertical force, drive axle, left wheel (wheel-fixed, upwards)"}
  - {name: FDAHX, quantity: force, unit: N, direction: x, sign: 1, frame: wheel,
     wheel: RR, location: [6.1, 1.025, 0.5], recorded: true,
     description: "Longitudinal force, drive axle, right wheel (wheel-fixed, rearwards)"}
  - {name: FDAHY, quantity: force, unit: N, direction: y, sign: 1, frame: wheel,
     wheel: RR, location: [6.1, 1.025, 0.5], recorded: true,
     description: "Lateral force, drive axle, right wheel (wheel-fixed, rightwards)"}
  - {name: FDAHZ, quantity: force, unit: N, direction: z, sign: 1, frame: wheel,
     wheel: RR, location: [6.1, 1.025, 0.5], recorded: true,
     description: "Vertical force, drive axle, right wheel (wheel-fixed, upwards)"}
  - {name: TCX03_HB, quantity: strain, unit: um/m, direction: x, sign: 1,
     location: [3.5, 1.275, 1.6], recorded: true, description: "Axial strain at outer fibre, right side-wall member between axles"}
  - {name: TCX04_VB, quantity: strain, unit: um/m, direction: x, sign: 1,
     location: [4.5, -1.275, 1.6], recorded: true, description: "Axial strain at outer fibre, left side-wall member between axles, rear"}
  - {name: TCX04_VF, quantity: strain, unit: um/m, direction: x, sign: 1,
     location: [2.0, -1.275, 1.6], recorded: true, description: "Axial strain at outer fibre, left side-wall member between axles, front"}
  - {name: TCX09_BAK, quantity: strain, unit: um/m, direction: x, sign: 1,
     location: [8.5, 1.275, 1.3], recorded: true, description: "Axial strain at outer fibre, right rear overhang"}
