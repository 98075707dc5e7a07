"""hfd_control.core — the control library (numpy/scipy only, no ROS).

One module per concept: :mod:`plant` (two-mass model), :mod:`ratio` (optimal control ratio and
proxy factorisation), :mod:`allocator_design` and :mod:`allocators`, :mod:`nullspace`,
:mod:`saturation` and its :mod:`forecast`, :mod:`nominal`, :mod:`trajectory`,
:mod:`disturbance`, :mod:`lti` (discrete-time blocks), :mod:`metrics`, :mod:`scenario`,
:mod:`simulation`.
"""
