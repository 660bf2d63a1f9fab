# Case 1, consistent (case1_consistent.yaml: the same draws for a seed), with both remedies of
# chapter 8 (mwd.heading): magnetometer headings while drilling from whole turns of the string
# (as case1_hwd.yaml) and the gyros' g-sensitivity compensated with 10 % of the coefficient
# left after calibration (as case1_gcomp.yaml).
name: Case 1, headings while drilling and g-compensation
description: 0.1 m/s, all external updates, the consistent filter, headings while drilling, g-sensitivity compensated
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
  g_compensation: true
  g_residual: 0.1        # the fraction of the coefficient left after calibration
environment:
  vibration_drilling_mps2: 2.0
  vibration_stationary_mps2: 0.05
  surface_temperature_degc: 10
  gradient_degc_per_m: 0.03
  drilling_heating_degc_per_m: 0.05
  calibration_temperature_degc: 25
aiding:
  md_sigma_m: 0.2
  zupt_sigma_mps: 0.002   # Table 5-3: 0.01; the tool at rest moves by its stationary vibration only
  heading_sigma_deg: 1.0
  update_rate_hz: 1
  velocity_form: vector
  heading_mode: epoch   # a magnetometer heading every second of a stop (station: one survey per stop)
  cupt_while_drilling: true
  heading_per_stop: true
  heading_sigma_from_sensors: true
  heading_while_drilling: true
  hwd_window_s: 36        # one turn at 10 deg/s
  hwd_correlation: stand  # the headings of a stand share one systematic error
  hwd_calibrate_stations: true  # the stop's readings less the cross-axial biases the turns measured
initial:
  position_error_m: [0.2, 0.2, 0.2]
  velocity_error_mps: [0, 0, 0]
  alignment_s: 60
filter:
  consider_md_error: floor
  rotation_noise: true    # gyro-bias noise where the string starts or stops turning
