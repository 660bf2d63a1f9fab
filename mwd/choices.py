"""The names the command line offers as choices, in a module that imports nothing.

``python -m mwd --help`` and a usage error are answered before numpy, numba,
pandas, SciPy and the numerical modules are imported (:mod:`mwd.cli`); the
modules that use these names take them from here, so each is written once.
"""

#: the navigation filters of :func:`mwd.scenarios.run`: the full UKF, the EKF, the reduced-cost UKF
#: (:mod:`mwd.reduced`)
FILTERS = ("ukf", "ekf", "ukf-reduced")
#: the station-only MWD survey as a :func:`mwd.scenarios.run` choice: the draws of a run without any filter
STATIONS_ONLY = "mwd-stations"
#: the survey calculation methods of :meth:`mwd.survey.Survey.positions`
SURVEY_METHODS = ("mcm", "tangential", "balanced-tangential", "average-angle", "radius-of-curvature", "mercury")
