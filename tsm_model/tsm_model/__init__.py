"""The TSM model layer: the paper's equations, written once, run interpreted or compiled.

Modules, each owning its equations (numbers are Do et al.'s):
- :mod:`tsm_model.friction`    — dynamic friction of the tendon-sheath pair, eq. (1)
- :mod:`tsm_model.plant`       — plant state vector, right-hand side eq. (2)–(4), RK4
- :mod:`tsm_model.sensors`     — quantized encoders, sheath configuration s_c(t)
- :mod:`tsm_model.estimators`  — velocity estimators (Tilli–Montanari §V-B, baselines)
- :mod:`tsm_model.controllers` — adaptive backstepping eq. (6)–(14), PID
- :mod:`tsm_model.reference`   — reference trajectories y_r(t)
- :mod:`tsm_model.loop`        — one closed-loop trial, and batches of them
- :mod:`tsm_model.engine`      — interpreted / compiled (numba) twins of every kernel

Nothing here imports rclpy or another TSM package.
"""
