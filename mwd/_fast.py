"""Transitional re-export of the kernels that moved to :mod:`mwd._kernels`, for the two modules
that still import them from here (:mod:`mwd.filters`, :mod:`mwd._ekf`). Delete this file once
they import from :mod:`mwd._kernels` directly."""

from ._kernels.earth import gravity, local_nev, nav_rates, radii  # noqa: F401
from ._kernels.attitude import dcm  # noqa: F401
from ._kernels.filters import (boxminus_kernel, boxplus_kernel, dcm_batch, local_nev_batch,  # noqa: F401
                               tool_angles, tool_angles_batch)
from ._kernels.strapdown import _propagate_state, mech_step  # noqa: F401
from ._kernels.survey import ratio_factor as _ratio_factor  # noqa: F401
