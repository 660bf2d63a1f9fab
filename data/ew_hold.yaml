# An east-west (magnetic) build and hold from the thesis' surface location:
# vertical for 30 m, a build at 8.4 deg/30 m (the thesis well's rate) to
# 70 deg at a true azimuth of 104.21 deg, then a straight hold of 500 m.
# At this site on 2018-01-01 the IGRF-14 declination is 14.21 deg east, so
# the hold points to magnetic east: the azimuth where an axial drill-string
# field does the most harm (its error goes with sin I sin A_m).
name: East-west hold (magnetic azimuth 90 deg, 70 deg inclination)
type: segments
units: m
surface_lat: 51.2123
surface_lon: -114.0248
surface_elevation: 1119.0
segments:
  - hold: 30.0
  - arc: {dls: 8.4, azimuth: 104.21, to_inclination: 70.0}
  - hold: 500.0
