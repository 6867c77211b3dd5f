# 3DR Solo quadrotor: closed-loop (control-augmented) linear models identified by
# Gonzalez-Rocha et al. (2019 preprint / Sensors 2020) at Kentland Farm, 2018.
#
# Parameter values and standard errors are copied from the paper's tables
# (plunge/yaw table; the roll table whose header is mislabelled "Pitch Model";
# the pitch table) and mapped by parameter NAME, never by table position.
# The paper prints the control derivatives in "1/kg" and "1/(kg m^2)"; with the input
# definitions below they are per unit input (per rad of commanded lean angle, per unit
# of normalised stick), so their units here are s-2 and m s-2.
# Units strings follow UDUNITS; "rad" is dimensionless, "deg" is converted to radians.
schema_version: 1
kind: aircraft
name: 3dr-solo-2018
make: 3DR
model: Solo
autopilot: Pixhawk 2.1 Green Cube (ProfiCNC)
firmware: ArduCopter
mass: {value: 1.5, units: kg, note: "with battery and 3-axis gimbal; payload capacity 0.5 kg"}
description: >-
  Off-the-shelf 3DR Solo quadrotor (25 cm tall, 46 cm motor-to-motor diagonal,
  Master Airscrew 10x4.5 propellers). Five closed-loop models for hover and steady
  ascent at 0.0, 0.5, 1.0, 1.5 and 2.0 m/s, each made of plunge, yaw, roll and pitch
  sub-models identified by stepwise regression and output error from pilot-induced
  sinusoidal stick inputs in calm air (three estimates averaged per condition).

conventions:
  state_order: [x, y, z, phi, theta, psi, u, v, w, p, q, r]
  input_order: [d_roll, d_pitch, d_plunge, d_yaw]
  frame: heading          # NED rotated by the heading; the published structure has xdot = u
  velocity: air_relative  # measured (GPS) velocity = air-relative velocity + wind
  axes: >-
    NED world, FRD body: phi > 0 right wing down, theta > 0 nose up, psi > 0 clockwise
    seen from above (true north = 0), z and w positive down (climb at V_zeq: w_eq = -V_zeq).
    Wind states (Wx, Wy, Wz) are the velocity of the air over ground ("moving towards").
  inputs:
    d_roll:
      definition: commanded roll (lean) angle, deviation from trim
      units: rad
      source: ATT.DesRoll (deg -> rad); RCIN ch1 * ANGLE_MAX only in STABILIZE/ALT_HOLD
    d_pitch:
      definition: commanded pitch (lean) angle, deviation from trim
      units: rad
      source: ATT.DesPitch (deg -> rad); RCIN ch2 * ANGLE_MAX only in STABILIZE/ALT_HOLD
    d_plunge:
      definition: normalised throttle stick deviation from trim (positive = climb)
      units: "1"
      source: RCIN ch3, (PWM - trim) / (max - trim) or / (trim - min); trim = segment median
      range: [-1.0, 1.0]
    d_yaw:
      definition: normalised yaw stick (positive = yaw right)
      units: "1"
      source: RCIN ch4
      range: [-1.0, 1.0]
  attitude_trim:          # calm-air level; never use the segment mean (it removes the wind)
    phi: {value: 0.0, units: rad}
    theta: {value: 0.0, units: rad}

shared:                   # plunge and yaw sub-models, assumed invariant with ascent rate
  parameters:
    Z_w: {value: -0.55, se: 0.28, units: s-1}
    Z_delta: {value: -1.71, se: 0.79, units: m s-2, note: "paper units 1/kg; per unit throttle"}
    N_psi: {value: -1.71, se: 0.41, units: s-2}
    N_r: {value: -0.84, se: 0.53, units: s-1}
    N_delta: {value: 2.41, se: 1.18, units: s-2, note: "paper units 1/(kg m^2); per unit stick"}
  validation_rmse:
    w: {value: 0.44, units: m s-1}
    r: {value: 2.59, units: rad s-1}

rates:
  - ascent_rate: {value: 0.0, units: m s-1}
    parameters:
      Y_phi: {value: 3.28, se: 0.37, units: m s-2}
      Y_v: {value: -0.49, se: 0.68, units: s-1}
      L_phi: {value: -4.54, se: 4.17, units: s-2}
      L_p: {value: -1.09, se: 2.62, units: s-1}
      L_delta: {value: 4.62, se: 3.55, units: s-2}
      X_theta: {value: -4.03, se: 0.10, units: m s-2}
      X_u: {value: -0.71, se: 0.56, units: s-1}
      M_theta: {value: -6.23, se: 1.67, units: s-2}
      M_q: {value: -1.46, se: 0.87, units: s-1}
      M_delta: {value: 6.61, se: 0.36, units: s-2}
    validation_rmse:
      v: {value: 0.23, units: m s-1}
      p: {value: 0.39, units: rad s-1}
      u: {value: 0.12, units: m s-1}
      q: {value: 0.19, units: rad s-1}
  - ascent_rate: {value: 0.5, units: m s-1}
    parameters:
      Y_phi: {value: 2.91, se: 0.34, units: m s-2}
      Y_v: {value: -0.31, se: 0.04, units: s-1}
      L_phi: {value: -3.95, se: 0.12, units: s-2}
      L_p: {value: -1.15, se: 0.22, units: s-1}
      L_delta: {value: 5.76, se: 0.32, units: s-2}
      X_theta: {value: -3.94, se: 0.12, units: m s-2}
      X_u: {value: -0.61, se: 0.08, units: s-1}
      M_theta: {value: -5.20, se: 0.11, units: s-2}
      M_q: {value: -1.42, se: 0.35, units: s-1}
      M_delta: {value: 6.32, se: 0.28, units: s-2}
    validation_rmse:
      v: {value: 0.31, units: m s-1}
      p: {value: 0.21, units: rad s-1}
      u: {value: 0.59, units: m s-1}
      q: {value: 0.31, units: rad s-1}
  - ascent_rate: {value: 1.0, units: m s-1}
    parameters:
      Y_phi: {value: 4.73, se: 0.87, units: m s-2}
      Y_v: {value: -0.70, se: 2.33, units: s-1}
      L_phi: {value: -5.87, se: 2.55, units: s-2}
      L_p: {value: -1.62, se: 1.99, units: s-1}
      L_delta: {value: 8.52, se: 2.28, units: s-2}
      X_theta: {value: -6.27, se: 0.78, units: m s-2}
      X_u: {value: -0.80, se: 0.19, units: s-1}
      M_theta: {value: -8.63, se: 2.64, units: s-2}
      M_q: {value: -2.63, se: 0.65, units: s-1}
      M_delta: {value: 10.80, se: 1.98, units: s-2}
    validation_rmse:
      v: {value: 0.73, units: m s-1}
      p: {value: 0.90, units: rad s-1}
      u: {value: 0.38, units: m s-1}
      q: {value: 0.37, units: rad s-1}
  - ascent_rate: {value: 1.5, units: m s-1}
    parameters:
      Y_phi: {value: 4.68, se: 0.21, units: m s-2}
      Y_v: {value: -0.62, se: 0.14, units: s-1}
      L_phi: {value: -4.07, se: 0.26, units: s-2}
      L_p: {value: -0.82, se: 0.23, units: s-1}
      L_delta: {value: 6.27, se: 0.31, units: s-2}
      X_theta: {value: -5.48, se: 0.14, units: m s-2}
      X_u: {value: -0.67, se: 0.08, units: s-1}
      M_theta: {value: -4.44, se: 0.23, units: s-2}
      M_q: {value: -1.27, se: 0.50, units: s-1}
      M_delta: {value: 6.81, se: 0.40, units: s-2}
    validation_rmse:
      v: {value: 0.38, units: m s-1}
      p: {value: 0.48, units: rad s-1}
      u: {value: 0.46, units: m s-1}
      q: {value: 0.51, units: rad s-1}
  - ascent_rate: {value: 2.0, units: m s-1}
    parameters:
      Y_phi: {value: 6.62, se: 0.63, units: m s-2}
      Y_v: {value: -1.06, se: 0.25, units: s-1}
      L_phi: {value: -5.92, se: 0.10, units: s-2}
      L_p: {value: -1.80, se: 1.17, units: s-1}
      L_delta: {value: 9.68, se: 0.65, units: s-2}
      X_theta: {value: -8.02, se: 0.68, units: m s-2}
      X_u: {value: -1.24, se: 0.28, units: s-1}
      M_theta: {value: -7.78, se: 2.69, units: s-2}
      M_q: {value: -2.09, se: 0.84, units: s-1}
      M_delta: {value: 10.70, se: 0.64, units: s-2}
    validation_rmse:
      v: {value: 0.48, units: m s-1}
      p: {value: 0.71, units: rad s-1}
      u: {value: 0.37, units: m s-1}
      q: {value: 0.28, units: rad s-1}

observer:
  # Noise levels of a Pixhawk-class autopilot (research notes, section 3).
  measurement_sigma:
    x: {value: 0.5, units: m}
    y: {value: 0.5, units: m}
    z: {value: 0.3, units: m, note: barometer}
    phi: {value: 0.5, units: deg}
    theta: {value: 0.5, units: deg}
    psi: {value: 1.0, units: deg}
    Vx: {value: 0.10, units: m s-1}
    Vy: {value: 0.10, units: m s-1}
    Vz: {value: 0.15, units: m s-1}
    p: {value: 1.0, units: deg s-1, note: vibration dominated}
    q: {value: 1.0, units: deg s-1}
    r: {value: 1.0, units: deg s-1}
  process_psd:
    position: {value: 1.0e-6, units: m2 s-1}
    attitude: {value: 1.0e-6, units: rad2 s-1}
    velocity: {value: 0.05, units: m2 s-3}
    rates: {value: 0.05, units: rad2 s-3, note: "keep >= 0.05 so that an unknown input does not leak into the wind"}
  # The tuning knob: 63 % time of the wind estimate's step response (hover model,
  # longitudinal axis).  1.2 s corresponds to q_W ~ 0.1 (m/s)^2/s at 10 Hz, the value the
  # research notes recommend for 1-s and 10-m products; use ~3.3 s (q_W ~ 0.01) for a
  # smooth instantaneous trace.  q_W is computed from it, not looked up.
  wind_time_constant: {value: 1.2, units: s}
  wind_vertical_ratio: 0.1
  climb_rate_smoothing: {value: 3.0, units: s}
  schedule_hysteresis: {value: 0.1, units: m s-1}
  switch_transient: 3.0

envelope:
  climb_rate_min: {value: -0.25, units: m s-1, note: "no descent models were identified"}
  climb_rate_max: {value: 2.25, units: m s-1}
  max_tilt: {value: 30.0, units: deg, note: "linear range; typical ArduCopter ANGLE_MAX"}

source:
  reference: >-
    Gonzalez-Rocha, J.; De Wekker, S.F.J.; Ross, S.D.; Woolsey, C.A. Wind Profiling in
    the Lower Atmosphere from Wind-Induced Perturbations to Multirotor UAS.
    Sensors 2020, 20(5), 1341 (preprint 2019).
  doi: 10.3390/s20051341
  url: https://www.mdpi.com/1424-8220/20/5/1341
  notes: >-
    Values from the preprint's tables: plunge and yaw parameters (all rates), roll
    parameters (table captioned "Nominal roll model parameter estimates" whose header
    says "Pitch Model"), pitch parameters, and the model-validation RMSE table.
    SE read as one-sigma standard errors of the averaged estimates.

warning: >-
  Physical plausibility: these models need 7-10 degrees of steady tilt per m/s of wind
  (k_x = X_theta/X_u = 5.7-8.2 m/s/rad, k_y = Y_phi/Y_v = -6.2 to -9.4 m/s/rad), i.e.
  35-50 degrees at 5 m/s, several times what a 1.5 kg quadrotor needs physically (order
  2 degrees per m/s) and beyond a typical 30-degree ANGLE_MAX. Either the tables are not
  in the units their headers claim or the identified drag terms absorbed the position
  controller. Absolute wind speeds from these parameters are therefore suspect: calibrate
  (tilt against a reference wind) or identify your own aircraft before trusting
  magnitudes. The hover and 1.0 m/s lateral models (Y_v SE larger than |Y_v|) cannot
  support any claim tighter than a factor of two in the lateral axis.
