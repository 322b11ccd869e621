"""ROS-free core of the shaker bridge: hold the bath's peak acceleration at a set point.

Modules: ``estimator`` (least-squares amplitude per channel), ``synthesis``
(phase-continuous drive), ``ramps`` and ``states`` (set-point ramps, state
machine), ``safety`` (Faraday ceiling), ``faults`` (detection), ``drive_map``
(feed-forward map and commissioning sweep), ``controller`` (:class:`ShakerController`),
``backends`` (``sim`` plant and ``nidaqmx`` hardware), ``cli`` (the ``shaker`` verb).
"""
