"""Speed of the sensor error models on the thesis' Case 1 run.

All six IMU axes plus the magnetometer, every term on (thesis Table 5-1
preset, drilling vibration, Case 5's shocks), for the whole Case 1 run
(about 1.7 million samples). Target: at most 2 s.
"""

import time

import mwd
from mwd import imu, kinematics, plan_file, sensors
from mwd.units import G0


def main():
    well = plan_file.load_plan(mwd.data_path("thesis_table_5_4.yaml"))
    ref = kinematics.reference_trajectory(well.survey_m(), kinematics.DrillingSchedule(speed=0.1), well.surface)
    ideal = imu.ideal_imu(ref)
    mag = imu.ideal_magnetometer(ref, "2018-01-01")
    model = sensors.load_preset("thesis_table_5_1")
    shocks = tuple(sensors.Shock(6000.0 + 20 * i, peak * G0, axis, 0.1, count=10, interval=6.0)
                   for i, (peak, axis) in enumerate(((1000, 0), (800, 1), (600, 2))))
    env = sensors.Environment(shocks=shocks)
    times = []
    for seed in range(3):
        t0 = time.perf_counter()
        sensors.corrupt(ideal, ref, model, env, seed=seed, mag_ideal=mag)
        times.append(time.perf_counter() - t0)
    print(f"Case 1: {len(ideal):,} samples; all {len(sensors.TERMS)} terms, gyro + accel + magnetometer")
    print(f"sensor errors   {min(times):6.3f} s   (target <= 2 s; best of 3)")


if __name__ == "__main__":
    main()
