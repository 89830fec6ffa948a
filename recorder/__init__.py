"""The simulated rig and the protocols recorded on it (SAPIEN physics and rendering → MCAP).

Shared by every protocol: ``scene`` (table, floor, lights, fixed time step, simulated clock, placement),
``objects`` (the object library of ``assets/objects.yaml``), ``sensors`` (cameras, range noise, ground-truth
masks and depth), ``arm`` (the Katana-like five-joint arm of ``assets/katana6m``, IK-driven Cartesian lines)
and ``session`` (trials as pure functions of protocol, config, session seed and index; resumable sessions).
A protocol is one module, e.g. ``ridge2009``, exposing ``add_arguments``, ``record_session`` and
``record_trial``; its docstring documents its topics, frames and rates.
"""
