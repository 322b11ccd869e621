"""The live view of the lab: the synchronisation monitor, the Foxglove bridge and ``spinner-lab view``."""
