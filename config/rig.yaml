# Spindle-coupled virtual test rig: actuator layouts (thesis 3.2, Figure 19; docs/architecture.md §4).
# Schema: coach_rig_ros.rig.layout.RigFile (unknown keys are rejected).
# Actuator names: <spindle>_<axis>; spindle FL/FR (front axle left/right), RL/RR (rear = drive
# axle left/right); axis Z up, X rearwards, Y rightwards (vehicle coordinates).
# Units SI: stroke m, velocity m/s, acceleration m/s^2, rod stiffness N/m, bandwidth Hz.

axis_defaults:
  Z:                                  # vertical actuators (wheel-pan replacement)
    limits: {stroke: [-0.125, 0.125], max_velocity: 1.5, max_acceleration: 200.0}
    servo: {bandwidth_hz: 60.0, damping: 0.7, order: 2}
    rod_stiffness: 5.0e+7
  X:                                  # longitudinal actuators
    limits: {stroke: [-0.075, 0.075], max_velocity: 1.0, max_acceleration: 150.0}
    servo: {bandwidth_hz: 50.0, damping: 0.7, order: 2}
    rod_stiffness: 5.0e+7
  Y:                                  # lateral actuators
    limits: {stroke: [-0.075, 0.075], max_velocity: 1.0, max_acceleration: 150.0}
    servo: {bandwidth_hz: 50.0, damping: 0.7, order: 2}
    rod_stiffness: 5.0e+7

layouts:
  10ch:
    description: >-
      Thesis rig: vertical and longitudinal at all four spindles, lateral only at the right
      front and right rear spindle.
    actuators: [FL_Z, FL_X, FR_Z, FR_X, FR_Y, RL_Z, RL_X, RR_Z, RR_X, RR_Y]
    overrides: {}
    control_modes:
      displacement: []
      # Opposing pairs: the front actuator commands the motion, its partner on the same line
      # holds the force (longitudinal: front/rear on each side). The force drive [N] acts at the
      # spindle through the force actuator's servo (simulator); kp/ki are the outer PI loop of
      # rig.control for displacement-servo force actuators. The two lateral actuators (FR_Y,
      # RR_Y) stay in displacement: they do not oppose each other (same side, two axles), and a
      # force-held RR_Y leaves the coach's yaw about FR_Y to a force drive -- measured with
      # benchmarks/iteration.py (known drive, 60 s): with that pair the iteration stalled at a
      # mean TDDI of 0.085 with spindle forces to 0.56; without it 0.045, forces <= 0.23.
      pairwise:
        - {motion: FL_X, force: RL_X, kp: 0.5, ki: 100.0, integrator_limit: 0.02}
        - {motion: FR_X, force: RR_X, kp: 0.5, ki: 100.0, integrator_limit: 0.02}
  11ch:
    description: >-
      10-channel rig plus lateral at the left front spindle (independent front suspension).
    actuators: [FL_Z, FL_X, FL_Y, FR_Z, FR_X, FR_Y, RL_Z, RL_X, RR_Z, RR_X, RR_Y]
    overrides: {}
    control_modes:
      displacement: []
      # Front lateral actuators oppose each other across the axle: FR_Y moves, FL_Y holds the
      # axle's lateral force. RR_Y stays displacement controlled.
      pairwise:
        - {motion: FL_X, force: RL_X, kp: 0.5, ki: 100.0, integrator_limit: 0.02}
        - {motion: FR_X, force: RR_X, kp: 0.5, ki: 100.0, integrator_limit: 0.02}
        - {motion: FR_Y, force: FL_Y, kp: 0.5, ki: 100.0, integrator_limit: 0.02}
