"""Simulated KUKA LBR iiwa holding a virtual patient's elbow brace (pure, deterministic with a seed).

``iiwa`` (robot model), ``impedance`` (controller), ``patient`` (virtual arm), ``simulator``
(1 kHz fixed-step plant + commands + heartbeat watchdog), ``bot`` and ``script`` (intent sources),
``reach`` (which poses a set-up can hold) and ``reach_grid`` (that over the balancer's pose grid).
The Zenoh side lives in :mod:`cuffguard.adapters.kuka_sim`.
"""
