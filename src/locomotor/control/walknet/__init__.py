"""Decentralized spiking Walknet (SPEC C1): sensor-driven Izhikevich leg controllers.

Modules: :mod:`.reference` (inverse kinematics of the tip path), :mod:`.tuning`
(thresholds, currents and gains derived from it), :mod:`.kernel` (the compiled per-step
logic) and :mod:`.controller` (the :class:`~.controller.WalknetController`).
"""
