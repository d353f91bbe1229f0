"""Reports: the paper's figures and tables, as PNG (or SVG, PDF), CSV and markdown, from runs.

``write_report(paths, out)`` finds every run under ``paths`` (run or sweep folders) and
writes everything to ``out``, linked from ``out/summary.md``; ``apl report`` calls it.
"""

from apl.report.write import Report, ReportError, write_report

__all__ = ["Report", "ReportError", "write_report"]
