"""The publishing setting every node of the topic contract shares (ROS-free)."""

from __future__ import annotations

DATA_QOS_DEPTH = 100
"""History depth of every data publisher of the topic contract (frames, states, shaker, clock) and
of the player: a few seconds of messages, so that a briefly starved subscriber (recorder, tracker)
catches up instead of losing messages, and the simulated and the real graph offer the same QoS.
(DDS discovery does not carry a writer's depth, so recordings cannot tell the player.)"""
