"""The data model: what every stage of withme passes on. It imports nothing of withme above it.

* :mod:`~withme.data.timeline`: labels over time on a regular tick grid;
* :mod:`~withme.data.config`: a study's targets, labels, phases and expected targets;
* :mod:`~withme.data.phases`: task phases as a feed of changes in time order;
* :mod:`~withme.data.poses`: a table of head poses as arrays;
* :mod:`~withme.data.session`: a recorded session (each person's focus and coding, the
  phases) as the analysis takes it;
* :mod:`~withme.data.cells`: the spellings of the cells of every table withme writes.
"""
