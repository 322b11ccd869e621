"""spinner_common: the ground floor every package of the lab may import.

Numeric validation (:mod:`.validate`), phase and angle conventions (:mod:`.phase`),
the ``spinner-lab`` verb base (:mod:`.verbs`), declared parameters and the checking of
run-description sections against them (:mod:`.params`), the parameters several node
packages share (:mod:`.shared_params`), plug-ins by entry-point group (:mod:`.registry`),
node helpers (:mod:`.node_utils`), image-message helpers (:mod:`.image_msgs`), the
data QoS (:mod:`.qos`) and the named status codes (:mod:`.status`). It imports
nothing else of the project except the message contract (``spinner_interfaces``),
and only in the node helpers.
"""

__version__ = "0.1.0"
