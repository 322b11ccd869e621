"""Experiment plans: campaigns of steps (set drive, settle, hold, record a result) run with bluesky.

``plan_file`` validates a plan (ROS-free), ``step_analysis`` turns a step's samples into its
result (ROS-free), ``ros_link`` is the plan's one ROS node, ``devices`` the ophyd-async devices
over it, ``plan_steps`` the bluesky plans, ``outputs`` the document callbacks (results table,
event stream, progress) and ``plan_cli`` the ``spinner-lab plan`` verb.
"""
