# A 3,000 m class J well (Type 1, build and hold) for the survey-error chapter:
# the thesis' surface location (thesis Table 5-4), a kick-off at 600 m TVD, a
# build at 2.5 deg/30 m (a common MWD-steered rate) to the inclination the
# target requires, then a straight hold into a target at 2,200 m TVD and
# about 1,650 m reach toward 60 deg (east-north-east, so that the azimuth
# terms whose weight grows with sin(azimuth), the axial interference among
# them, are not hidden). Surveyed every 30 m like the thesis well, it is
# long enough that the growth of the survey's position error with depth shows.
name: J well, 3,000 m class (Type 1)
type: build-hold
units: m
surface_lat: 51.2123
surface_lon: -114.0248
surface_elevation: 1119.0
kop_tvd: 600.0
build_rate: 2.5          # deg/30 m
target_tvd: 2200.0
target_north: 825.0      # m from the wellhead
target_east: 1429.0
