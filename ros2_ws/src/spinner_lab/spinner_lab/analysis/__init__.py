"""The analysis of spinner pairs: recordings, tables and the authors' data (top floor, ROS-free).

Modules, from the maths up (a module imports only those above it in this list):

- :mod:`.pair`: a pair series, its phase analysis and the tracker-vs-truth error
  (conventions and classification from :mod:`spinner_common.phase`, shared with the
  model's analyses);
- :mod:`.states`: per-frame spinner states (sessions, long tables) as a pair series;
- :mod:`.session`, :mod:`.tables`, :mod:`.authors_data`: the inputs (a recorded
  session, the trajectory / track / ground-truth CSVs, the authors' DataCollection);
- :mod:`.plots`: the figures (matplotlib; nothing above imports it);
- :mod:`.outputs`: ``phase.csv``, ``tracking_error.csv``, the PNGs, ``summary.yaml``;
- :mod:`.analyze`: the entry points (``spinner-lab analyze``, ``spinner-lab run``).

A new quantity goes into :mod:`.pair` (computed) and :mod:`.outputs` (written); a new
input into its own reader module, dispatched from :func:`.analyze.analyze_session`.
"""
