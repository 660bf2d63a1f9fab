format: jb-book
root: book/intro
parts:
  - caption: Front matter
    chapters:
      - file: book/notation
  - caption: Chapters
    chapters:
      - file: book/ch01_mwd_surveying
      - file: book/ch02_1_frames_and_attitude
      - file: book/ch02_2_strapdown_mechanization
      - file: book/ch03_1_survey_calculations
      - file: book/ch03_2_trajectory_and_imu
      - file: book/ch04_sensor_errors
      - file: book/ch05_0_filters
      - file: book/ch05_1_ukf_cases
      - file: book/ch05_2_ekf_comparison
      - file: book/ch05_3_reduced_ukf
      - file: book/ch05_4_consistency
      - file: book/ch06_conclusions
      - file: book/ch07_1_survey_baseline
      - file: book/ch07_2_ins_survey
      - file: book/ch07_3_ins_vs_mwd
      - file: book/ch08_harsh_hole
      - file: book/ch08_2_shocks
      - file: book/ch08_3_heading_while_drilling
  - caption: Back matter
    chapters:
      - file: book/api
      - file: book/bibliography
