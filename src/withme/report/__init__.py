"""What a person reads: the HTML report of an analysis and the figures of a session.

* :mod:`~withme.report.html`: the self-contained HTML report;
* :mod:`~withme.report.sessionfigure`: the session figure (the paper's Fig. 7 and 8);
* :mod:`~withme.report.plots`: the figures of ``withme analyze`` and their files;
* :mod:`~withme.report.labels`: text labels placed inside a figure and apart.
"""

from withme._moved import forward

# withme 0.1's ``withme.report`` was the module of the HTML report: its names are handed on
__getattr__ = forward(__name__, "withme.report", "withme.report.html")
