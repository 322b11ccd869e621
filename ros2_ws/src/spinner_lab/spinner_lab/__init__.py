"""spinner_lab: the top floor, the lab's bring-up: runs, recording, replay, analysis.

The `spinner-lab` command lives here; every package contributes its own verbs
through the ``spinner_lab.verbs`` entry-point group (see :mod:`spinner_lab.cli`).
"""

__version__ = "0.1.0"
