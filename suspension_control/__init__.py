"""
Controllers for the active suspension: plain Python, no ROS.

Each controller is one module with one class derived from :class:`~suspension_control.base.
Controller`; :mod:`suspension_control.registry` maps names to classes.
"""
