"""The HTML report of an evaluation, and a viewer of motion files: one self-contained file each.

:func:`write_html_report` (``mocaptensor evaluate ... --report report.html``) and
:func:`write_motion_view` (``mocaptensor view FILE...``) write a page whose CSS and JS
(``report.css``, ``report.js``, in this folder) and data are inline: it opens from a file, with
no network access. :mod:`~mocaptensor.html_report.figures` holds the encoding of the stick
figures.
"""

from .figures import decode_points, encode_figure, figure_points
from .report import write_html_report, write_motion_view

__all__ = [
    "decode_points",
    "encode_figure",
    "figure_points",
    "write_html_report",
    "write_motion_view",
]
