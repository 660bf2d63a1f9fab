# Thesis Case 1, consistent, with the remedies of chapter 5, part 4: case1_consistent_md.yaml (the
# same draws for a seed) with four filter changes, justified by the NEES of the ablations there:
# - filter.heading_bias_state true: the error a stop's magnetometer headings share (the magnetometers'
#   and accelerometers' constant errors on one attitude) is a random-constant filter state, new at
#   each stop, of the stop's heading sigma from the sensors (mwd.updates.heading_bias_table); each
#   heading keeps only the white noise of its epoch's averaged readings
#   (mwd.consistency.heading_white_noise) instead of n sigma^2 each;
# - filter.consider_vibration true: the vibration velocity's slow remainder (a random walk with a
#   step at each end of each ramp of the vibration level, mwd.consistency.vibration_remainder_variance),
#   which the vibrating velocity truth carries and no aiding sees, is added to the reported velocity
#   covariance; the estimates are those of case1_consistent_md;
# - filter.q_att_rest: the attitude noise density at rest from the gyros' angle random walk at the
#   stationary vibration level, white_noise (1 + n_V V_stationary) (mwd.ablation.quiet_attitude_noise),
#   Table 5-1's q_att while drilling;
# - aiding.zupt_sigma_mps: the RMS velocity of the stationary vibration the vibration model implies
#   (mwd.aiding.vibration_velocity_rms of 0.05 m/s^2 over 2-20 Hz; mwd.ablation.quiet_zupt_sigma)
#   instead of 0.002 m/s: the remainder, the rest of the ZUPT's error, is considered above.
name: Case 1, consistent, remedies of chapter 5 part 4
description: 0.1 m/s, all external updates, the consistent filter with the MD error a state and the remedies of chapter 5 part 4
date: "2018-01-01"
seed: 1
velocity_truth: vibrating
plan: thesis_table_5_4.yaml
schedule:
  speed_mps: 0.1
  stop_s: 300
  rate_hz: 100
  toolface_rate_deg_s: 10
  initial_s: 600
sensors:
  preset: thesis_table_5_1
environment:
  vibration_drilling_mps2: 2.0
  vibration_stationary_mps2: 0.05
  surface_temperature_degc: 10
  gradient_degc_per_m: 0.03
  drilling_heating_degc_per_m: 0.05
  calibration_temperature_degc: 25
aiding:
  md_sigma_m: 0.2
  zupt_sigma_mps: 0.001258230302612176   # the stationary vibration's RMS velocity (mwd.ablation.quiet_zupt_sigma)
  heading_sigma_deg: 1.0
  update_rate_hz: 1
  velocity_form: vector
  heading_mode: epoch   # a magnetometer heading every second of a stop (station: one survey per stop)
  cupt_while_drilling: true
  heading_per_stop: true
  heading_sigma_from_sensors: true
initial:
  position_error_m: [0.2, 0.2, 0.2]
  velocity_error_mps: [0, 0, 0]
  alignment_s: 60
filter:
  md_error_state: true
  heading_bias_state: true
  consider_vibration: true
  q_att_rest: 0.0004385139745635752   # rad/sqrt(s): 1.5 deg/sqrt(h) x (1 + 0.1 x 0.05)
